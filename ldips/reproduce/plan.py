"""What the reproduction runs on: the bundled tasks, and how large a run is.

Stage: reproduction, configuration (pure data).
Takes: nothing (the bundled files under the repository root).
Returns: :data:`TASKS` — per task its simulator, demonstrations, reference
program and sketches — and the :class:`Scale` presets :data:`FULL`,
:data:`QUICK` and :data:`TINY` (episode counts, depths, budgets, baseline
training settings).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import TypeVar

from ldips.baselines.lstm import LSTMConfig
from ldips.baselines.tree import TreeConfig


@dataclass(frozen=True)
class TaskSetup:
    """One task of the paper's evaluation and its bundled files (paths from the root)."""

    key: str  # short name used in tables: "attacker"
    env: str  # ldips.envs name: "soccer-attacker"
    title: str
    demos: str  # the training demonstrations: the reference played by the human-like demonstrator
    trajectories: int  # episodes in ``demos`` (checked when read)
    reference: str  # the hand-written reference program
    l1: str  # the reference's structure, every threshold a ?x hole
    l2: str | None  # the user sketch with ?e and ?x holes (None: none bundled)
    header: str  # the file whose header (actions, inputs, ops) is the L3 sketch
    exact_demos: str = ""  # the same training problems recorded from the reference itself
    #: the demonstrator of ``demos`` and of the LSTM's recorded sets (``--demonstrator``)
    demonstrator: str = "human"

    def demos_of(self, setting: str) -> str:
        """The bundled demonstrations of a setting: ``human`` (the main one) or ``exact``."""
        return {"human": self.demos, "exact": self.exact_demos}[setting]


#: The demonstration settings: the human-like demonstrator (the main tables) and the
#: reference's exact recordings.
SETTINGS = {"human": "human-like demonstrator", "exact": "exact recordings of the reference"}


TASKS: tuple[TaskSetup, ...] = (
    TaskSetup("attacker", "soccer-attacker", "Attacker", "demos/attacker.csv", 10, "sketches/attacker_ref.asp",
              "sketches/attacker_sketch.asp", "sketches/attacker.asp", "sketches/attacker.asp",
              "demos/attacker_exact.csv"),
    TaskSetup("deflector", "soccer-deflector", "Deflector", "demos/deflector.csv", 20, "sketches/deflector_ref.asp",
              "sketches/deflector_sketch.asp", "sketches/deflector.asp", "sketches/deflector.asp",
              "demos/deflector_exact.csv"),
    TaskSetup("passer", "highway", "Passer", "demos/passer.csv", 20, "sketches/passer_ref.asp",
              "sketches/passer_sketch.asp", None, "sketches/passer.asp", "demos/passer_exact.csv"),
)


def task_setup(key: str) -> TaskSetup:
    for t in TASKS:
        if t.key == key:
            return t
    raise KeyError(key)


T = TypeVar("T")


def _per_task(**values: T) -> dict[str, T]:
    return dict(values)


@dataclass(frozen=True)
class Scale:
    """How large a reproduction run is. ``None`` episodes: the task's standard test set."""

    name: str
    tasks: tuple[str, ...] = ("attacker", "deflector", "passer")
    test_episodes: Mapping[str, int | None] = field(default_factory=lambda: _per_task(
        attacker=None, deflector=None, passer=None))
    workers: int = 2
    #: feature depth of L2/L3 synthesis and of the tree's feature bank (the paper: 3)
    depth: Mapping[str, int] = field(default_factory=lambda: _per_task(attacker=3, deflector=3, passer=3))
    #: every synthesis runs in a child process with this wall time and address-space limit
    synth_seconds: float = 1800.0
    synth_memory_mb: int = 8_000
    lstm: LSTMConfig = LSTMConfig(search=((32, 3e-3), (64, 1e-3)))
    tree: TreeConfig = TreeConfig(max_depths=(2, 3, 4, 6, 8, 12, None), min_leaves=(1, 5, 20))
    #: training seeds of every baseline of Tables 1 and 3 (mean and spread reported)
    seeds: tuple[int, ...] = (0, 1, 2)
    #: LSTM-Full's examples per task (the paper's Table 3 for the soccer tasks; the paper gives
    #: none for the passer: the deflector's); LSTM-Half has half
    lstm_full_examples: Mapping[str, int] = field(default_factory=lambda: _per_task(
        attacker=778_408, deflector=440_385, passer=440_385))
    #: Table 3: recorded training sets (trajectories of the reference) per task
    efficiency_tasks: tuple[str, ...] = ("attacker", "deflector", "passer")
    efficiency_episodes: Mapping[str, tuple[int, ...]] = field(default_factory=lambda: _per_task(
        attacker=(10, 30, 100, 300, 1000, 5000), deflector=(20, 60, 200, 600, 2000, 5000),
        passer=(20, 60, 200, 600, 2000, 6500)))
    efficiency_test_episodes: Mapping[str, int | None] = field(default_factory=lambda: _per_task(
        attacker=None, deflector=None, passer=1000))
    #: the generalisation heatmap (attacker); None: the standard set (10 problems per cell)
    heatmap_episodes: int | None = None
    #: Table 4: corrected trajectories recorded by the oracle in ``real`` (the paper: ten), and
    #: the oracle's settings (``ldips.envs.soccer.oracle.Oracle`` fields; empty: its defaults)
    corrections_episodes: int = 10
    oracle: Mapping[str, object] = field(default_factory=dict)
    #: Table 4: training problems each repair candidate is played on in ``real`` to choose among them
    validate_episodes: int = 1000
    #: ... and the --max-change levels among the candidates (ldips.repair.validate.MAX_CHANGES)
    validate_max_changes: tuple[float, ...] = (0.1, 0.25, 0.5)
    #: Table 2: the feature search's memory budget [MB] (every depth enumerated whole within it)
    bank_memory_mb: int = 4_000

    def episodes_for(self, task: str, standard: int) -> int:
        n = self.test_episodes.get(task)
        return standard if n is None else int(n)

    def as_json(self) -> dict[str, object]:
        from dataclasses import asdict

        out = asdict(self)
        return {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in out.items()}


#: The paper's evaluation as far as this machine allows (hours on 2 cores).
FULL = Scale("full")

#: A few minutes on 2 cores: every table and plot, at small sizes.
QUICK = Scale(
    "quick",
    test_episodes=_per_task(attacker=600, deflector=600, passer=40),
    depth=_per_task(attacker=3, deflector=3, passer=2),
    synth_seconds=120.0,
    synth_memory_mb=4_000,
    lstm=LSTMConfig(max_epochs=40, patience=8),
    tree=TreeConfig(max_depths=(2, 4, 8, None), min_leaves=(1, 10), folds=3),
    lstm_full_examples=_per_task(attacker=20_000, deflector=20_000, passer=5_000),
    efficiency_tasks=("attacker",),
    efficiency_episodes=_per_task(attacker=(10, 30, 90)),
    efficiency_test_episodes=_per_task(attacker=200),
    heatmap_episodes=1200,
    validate_episodes=200,
    bank_memory_mb=1_500,
)

#: Seconds: what the test suite runs to check that everything is produced and well-formed.
TINY = replace(
    QUICK,
    name="tiny",
    workers=1,
    test_episodes=_per_task(attacker=8, deflector=8, passer=2),
    depth=_per_task(attacker=2, deflector=2, passer=1),
    lstm=LSTMConfig(max_epochs=2, patience=1, hidden=8),
    tree=TreeConfig(max_depths=(2, None), min_leaves=(5,), folds=2),
    efficiency_episodes=_per_task(attacker=(10, 11)),
    efficiency_test_episodes=_per_task(attacker=4),
    heatmap_episodes=8,
    corrections_episodes=1,
    # a half-second look-ahead: the L3 rows' corrections were 150 of the fixture's 815 s with 1 s
    oracle={"futures": 2, "horizon_s": 0.5, "margin": 1},
    seeds=(0,),
    lstm_full_examples=_per_task(attacker=400, deflector=400, passer=200),
    validate_episodes=4,
    validate_max_changes=(),
    bank_memory_mb=500,
    # tiny checks the tables' making, not the programs: 12 of its 15 L3 syntheses ran into
    # a 20 s budget (240 s of the test fixture), so they get 8 s
    synth_seconds=8.0,
)

SCALES: dict[str, Scale] = {s.name: s for s in (FULL, QUICK, TINY)}
