"""Human-like demonstrators: any task policy, demonstrated the way a person would.

Stage: demonstrator. Takes a task policy (an ``.asp`` program's
``ProgramPolicy``, a Python rule, any :data:`~ldips.envs.base.BatchPolicy` or
:class:`~ldips.envs.base.StatefulPolicy`: the rule the person means to
follow) and :class:`Human` parameters; returns a
:class:`~ldips.envs.base.SeededPolicy` (:class:`Demonstrator`) that any task
runs and records like a program (``ldips demos --demonstrator``, ``ldips run
--demonstrator``). Recordings log the state the robot logs and the action the
person chose, never what the person perceived.

What a person adds to the rule, each a parameter that is off at 0 (then the
demonstrator *is* the rule, row for row):

* perception noise (``noise``): the rule decides on each input plus a
  Gaussian error of the given standard deviation (in the input's unit, per
  component of a vector), correlated over ``noise_tau_s`` (AR(1); 0: a fresh
  error at every decision);
* hesitation (``hesitation_s``): once the rule says switch, the person
  commits to the switch with a hazard of ``1 - exp(-dt / hesitation_s)`` per
  decision, as long as the rule keeps saying switch (mean wait
  ``hesitation_s`` when the boundary is clear, longer near it, where noisy
  perception flickers across it);
* reaction delay (``delay_s``): a committed switch takes effect this long
  later, drawn per switch uniformly from ``[lo, hi]`` and rounded to whole
  decisions; in between the person keeps the current action, and a
  committed switch is carried out even if the rule has changed its mind;
* slips (``slip_per_s``): at a rate per second of demonstration, while no
  switch is pending, the person switches at once to a wrong action (uniform
  among the others); the rule then corrects it like any other state.

Every draw is a counter-based hash (:mod:`ldips.envs.noise`) of the
episode's seed (which the simulator derives from the problem set's seed and
the problem's index: :meth:`~ldips.envs.base.SeededPolicy.seed_episodes`),
the demonstrator's own ``seed``, the episode's decision index and the
quantity drawn, so a recording is the same alone, in any batch and on any
number of workers.

Named profiles (:data:`PROFILES`, ``docs/demonstrators.md``) give each task
family's parameters; :func:`parse` reads ``NAME[:key=value,...]``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields

import numpy as np

from ldips.envs import noise
from ldips.envs.base import BatchPolicy, PolicyStep, SeededPolicy, StatefulPolicy, Task, begin_batch


@dataclass(frozen=True)
class Human:
    """How a person departs from the rule they mean to follow (see the module doc).

    Times in seconds of simulated time (converted with the task's
    ``decision_s``); ``noise`` maps an input name to its error's standard
    deviation in that input's unit.
    """

    delay_s: tuple[float, float] = (0.0, 0.0)  # reaction delay, uniform in [lo, hi] per switch [s]
    hesitation_s: float = 0.0  # mean wait to commit to a switch the rule asks for [s]
    noise: tuple[tuple[str, float], ...] = ()  # perception error sd per input, (name, sd) sorted by name
    noise_tau_s: float = 0.0  # correlation time of the perception errors [s]
    slip_per_s: float = 0.0  # wrong switches per second of demonstration
    seed: int = 0  # the demonstrator's own seed, mixed into every episode's

    def __post_init__(self) -> None:
        lo, hi = self.delay_s
        if not (0 <= lo <= hi) or not math.isfinite(hi):
            raise ValueError(f"delay: need 0 <= lo <= hi, not {lo:g}-{hi:g}")
        for name, value in (("hesitation", self.hesitation_s), ("tau", self.noise_tau_s),
                            ("slip", self.slip_per_s)):
            if not (value >= 0 and math.isfinite(value)):
                raise ValueError(f"{name}: need a finite value >= 0, not {value:g}")
        for name, sd in self.noise:
            if not (sd >= 0 and math.isfinite(sd)):
                raise ValueError(f"noise.{name}: need a finite standard deviation >= 0, not {sd:g}")
        object.__setattr__(self, "noise", tuple(sorted(dict(self.noise).items())))

    @property
    def exact(self) -> bool:
        """Every effect off: the demonstrator is the rule itself."""
        return (self.delay_s[1] == 0 and self.hesitation_s == 0 and self.slip_per_s == 0
                and all(sd == 0 for _, sd in self.noise))

    def describe(self) -> str:
        """The parameters as :func:`parse` reads them (``exact:...``)."""
        lo, hi = self.delay_s
        parts = [f"delay={lo:g}" if lo == hi else f"delay={lo:g}-{hi:g}", f"hesitation={self.hesitation_s:g}",
                 f"tau={self.noise_tau_s:g}", f"slip={self.slip_per_s:g}", f"seed={self.seed}"]
        parts += [f"noise.{name}={sd:g}" for name, sd in self.noise]
        return "exact:" + ",".join(parts)


#: Named profiles: name -> task family (``Task.name`` up to the first ``-``) -> parameters.
#: ``exact`` is the rule itself. ``human``: a person's reaction delay of
#: 0.15-0.3 s (choice reaction times to a visual cue), a perception error of
#: a few centimetres in positions and a tenth of a metre per second in
#: velocities (soccer; on the road a few metres and ~1 m/s), correlated
#: over 0.3 s, a short hesitation, and about one wrong switch per minute.
PROFILES: dict[str, dict[str, Human]] = {
    "exact": {"soccer": Human(), "highway": Human(), "highway-merge": Human(), "braking": Human()},
    "human": {
        "soccer": Human(delay_s=(0.15, 0.3), hesitation_s=0.05, noise_tau_s=0.3, slip_per_s=1 / 60,
                        noise=(("p_b", 0.03), ("p_r", 0.03), ("v_b", 0.1), ("v_r", 0.1))),
        "highway": Human(delay_s=(0.2, 0.4), hesitation_s=0.2, noise_tau_s=1.0, slip_per_s=1 / 120,
                         noise=(("gap_front", 2.0), ("gap_rear", 2.0), ("gap_adj_front", 3.0),
                                ("gap_adj_rear", 3.0), ("v_front", 1.0), ("v_rear", 1.0),
                                ("v_adj_front", 1.0), ("v_adj_rear", 1.0), ("v_ego", 0.5))),
        # the merge task sees the other cars' positions and velocities along the road, not gaps
        "highway-merge": Human(delay_s=(0.2, 0.4), hesitation_s=0.2, noise_tau_s=1.0, slip_per_s=1 / 120,
                               noise=tuple((f"{car}{q}", sd) for car in ("f_", "b_", "rf_", "rr_")
                                           for q, sd in (("x", 2.0), ("vx", 1.0))) + (("vx", 0.5),)),
        # a driver judging the distance to the line and the own speed
        "braking": Human(delay_s=(0.2, 0.4), hesitation_s=0.1, noise_tau_s=1.0, slip_per_s=1 / 120,
                         noise=(("pos", 1.0), ("vel", 0.3))),
    },
}

def family(task: Task) -> str:
    """The profile key a task's demonstrator reads: the task's own name where a profile is
    written for it (``highway-merge``: other inputs than its family's), else its family
    (``soccer-attacker`` -> ``soccer``)."""
    if any(task.name in profiles for profiles in PROFILES.values()):
        return task.name
    return task.name.split("-")[0]


def parse(spec: str, task: Task) -> Human:
    """``NAME[:key=value,...]``: a named profile for ``task``'s family, with parameters replaced.

    Keys: ``delay`` (seconds, ``lo-hi`` or one value), ``hesitation``, ``tau``,
    ``slip`` (per second), ``seed``, ``noise.INPUT`` (the input's unit).
    ValueError with a message naming what is wrong."""
    name, _, rest = spec.partition(":")
    name = name.strip()
    if name not in PROFILES:
        raise ValueError(f"unknown demonstrator {name!r}; known: {', '.join(PROFILES)}")
    fam = family(task)
    if fam not in PROFILES[name]:
        raise ValueError(f"demonstrator {name!r} has no profile for {task.name}")
    human = PROFILES[name][fam]
    delay, seed = human.delay_s, human.seed
    times = {"hesitation": human.hesitation_s, "tau": human.noise_tau_s, "slip": human.slip_per_s}
    noise_sd = dict(human.noise)
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = (p.strip() for p in item.partition("="))
        if not eq:
            raise ValueError(f"demonstrator parameter {item!r}: expected key=value")
        if not (key.startswith("noise.") or key in ("delay", "seed", *times)):
            known = ", ".join(["delay", "seed", *times, "noise.INPUT"])
            raise ValueError(f"unknown demonstrator parameter {key!r}; known: {known}")
        try:
            if key.startswith("noise."):
                noise_sd[key[len("noise."):]] = float(value)
            elif key == "delay":
                lo, dash, hi = value.partition("-")
                delay = (float(lo), float(hi if dash else lo))
            elif key == "seed":
                seed = int(value)
            else:
                times[key] = float(value)
        except ValueError as e:
            raise ValueError(f"demonstrator parameter {item!r}: {e}") from None
    return Human(delay_s=delay, hesitation_s=times["hesitation"], noise=tuple(noise_sd.items()),
                 noise_tau_s=times["tau"], slip_per_s=times["slip"], seed=seed)


@dataclass
class Demonstrator:
    """``rule`` demonstrated by a :class:`Human` on a task (a :class:`~ldips.envs.base.SeededPolicy`).

    Picklable; each worker gets its own copy, reset per batch.
    """

    rule: BatchPolicy | StatefulPolicy
    human: Human
    n_actions: int
    decision_s: float
    inputs: Mapping[str, str]  # input name -> kind ("num", "vec", "bool")
    _state: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    _errors: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    _step: PolicyStep | None = field(default=None, repr=False)
    _episodes: int = field(default=0, repr=False)
    # Per-decision probabilities and delays in decisions, from ``human`` and ``decision_s``.
    _delay: tuple[int, int] = field(default=(0, 0), repr=False)
    _commit_p: float = field(default=1.0, repr=False)
    _slip_p: float = field(default=0.0, repr=False)
    _rho: float = field(default=0.0, repr=False)
    _noisy: tuple[tuple[str, float], ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        for name, sd in self.human.noise:
            if name not in self.inputs:
                raise ValueError(f"noise.{name}: no such input (the task's: {', '.join(self.inputs)})")
            if self.inputs[name] == "bool" and sd:
                raise ValueError(f"noise.{name}: a bool input has no perception error")
        if self.decision_s <= 0:
            raise ValueError("the task's decision period must be positive")
        dt = self.decision_s
        self._delay = (int(round(self.human.delay_s[0] / dt)), int(round(self.human.delay_s[1] / dt)))
        self._commit_p = 1.0 if self.human.hesitation_s == 0 else -math.expm1(-dt / self.human.hesitation_s)
        self._slip_p = -math.expm1(-self.human.slip_per_s * dt)
        self._rho = 0.0 if self.human.noise_tau_s == 0 else math.exp(-dt / self.human.noise_tau_s)
        self._noisy = tuple((name, sd) for name, sd in self.human.noise if sd > 0)

    def __getstate__(self) -> dict[str, object]:
        return {f.name: getattr(self, f.name) for f in fields(self) if not f.name.startswith("_")}

    def __setstate__(self, state: dict[str, object]) -> None:
        for k, v in state.items():
            object.__setattr__(self, k, v)
        self._state, self._errors, self._step, self._episodes = {}, {}, None, 0
        self.__post_init__()

    # -- the StatefulPolicy protocol --------------------------------------------------------

    def reset(self, episodes: int) -> None:
        self._state = {
            "seed": noise.episode_seeds(self.human.seed, episodes),  # replaced by seed_episodes
            "k": np.zeros(episodes, dtype=np.int64),  # decisions made so far
            "pending": np.full(episodes, -1, dtype=np.int64),  # committed switch not yet made (-1: none)
            "due": np.zeros(episodes, dtype=np.int64),  # the decision at which it is made
        }
        self._errors = {}
        self._episodes = episodes
        # A rule with memory is reset with the batch (a seeded one once its seeds are known).
        self._step = None if isinstance(self.rule, SeededPolicy) else begin_batch(self.rule, episodes)

    def seed_episodes(self, seeds: np.ndarray) -> None:
        own = np.uint64(noise.episode_seeds(self.human.seed, 1)[0])
        self._state["seed"] = noise.mix(np.asarray(seeds, dtype=np.uint64) ^ own)
        if isinstance(self.rule, SeededPolicy):
            self._step = begin_batch(self.rule, self._episodes, seeds)

    def __call__(self, start: np.ndarray, inputs: Mapping[str, np.ndarray], alive: np.ndarray) -> np.ndarray:
        assert self._step is not None, "reset() before the first decision"
        st = self._state
        start = np.asarray(start, dtype=np.int64)
        k = st["k"][alive]
        seeds = noise.per_row(st["seed"][alive], k)
        seen = self._perceive(inputs, alive, k, seeds)
        intent = np.asarray(self._step(start, seen, alive), dtype=np.int64)
        out = start.copy()
        pending, due = st["pending"][alive], st["due"][alive]
        waiting = pending >= 0
        ripe = waiting & (k >= due)
        out[ripe] = pending[ripe]
        pending[ripe] = -1
        free = ~waiting
        want = free & (intent != start)
        commit = want & (self._draw(seeds, noise.DEMO_COMMIT) < self._commit_p)
        lo, hi = self._delay
        delay = lo + np.floor(self._draw(seeds, noise.DEMO_DELAY) * (hi - lo + 1)).astype(np.int64)
        now = commit & (delay == 0)
        out[now] = intent[now]
        later = commit & (delay > 0)
        pending[later], due[later] = intent[later], k[later] + delay[later]
        if self._slip_p > 0 and self.n_actions > 1:
            slip = free & ~commit & (self._draw(seeds, noise.DEMO_SLIP) < self._slip_p)
            other = np.floor(self._draw(seeds, noise.DEMO_SLIP_ACTION) * (self.n_actions - 1)).astype(np.int64)
            out[slip] = (start[slip] + 1 + other[slip]) % self.n_actions
        st["pending"][alive], st["due"][alive] = pending, due
        st["k"][alive] = k + 1
        return out

    # -- pieces -------------------------------------------------------------------------------

    @staticmethod
    def _draw(seeds: np.ndarray, stream: int) -> np.ndarray:
        return noise.uniform(seeds, 0, stream)[:, 0]

    def _perceive(self, inputs: Mapping[str, np.ndarray], alive: np.ndarray, k: np.ndarray,
                  seeds: np.ndarray) -> Mapping[str, np.ndarray]:
        """The inputs as the person sees them: each noisy one plus its (AR(1)) error."""
        if not self._noisy:
            return inputs
        seen = dict(inputs)
        for j, (name, sd) in enumerate(self._noisy):
            x = np.asarray(inputs[name], dtype=np.float64)
            width = 1 if x.ndim == 1 else x.shape[1]
            z = noise.normal(seeds, j, noise.DEMO_SEEN, width) * sd
            err = self._errors.setdefault(name, np.zeros((self._episodes, width)))
            prev = err[alive]
            fresh = (k == 0)[:, None]
            e = np.where(fresh, z, self._rho * prev + math.sqrt(1.0 - self._rho**2) * z)
            err[alive] = e
            seen[name] = x + (e[:, 0] if x.ndim == 1 else e)
        return seen


def demonstrator(task: Task, rule: BatchPolicy | StatefulPolicy, human: Human | str) -> Demonstrator:
    """``rule`` demonstrated on ``task`` by ``human`` (parameters, or a :func:`parse` spec).

    ValueError when the parameters do not fit the task (an unknown input, noise on a bool)."""
    if isinstance(human, str):
        human = parse(human, task)
    return Demonstrator(rule, human, len(task.actions), float(task.decision_s),
                        {spec.name: spec.kind for spec in task.inputs})


__all__ = ["Demonstrator", "Human", "PROFILES", "demonstrator", "family", "parse"]
