"""The paper's numbers (Holtz, Guha, Biswas, CoRL 2020), printed beside ours.

Stage: reproduction, reference data. The only numbers in the reproduction
that are typed by hand: every figure of the paper's evaluation as
``../shared/PAPER_TABLES.md`` transcribes it (Tables 1-4; a test checks that
each number there is here). A number has an id naming where the paper
prints it (``"Table 1 · LDIPS-L3 · attacker"``); the tables attach it to the
one cell of ours it is compared with (``paper`` and ``paper_id`` in the
cell), and ``ldips.reproduce.readme`` compares every one of them.

``None`` is the paper's dash: a cell the paper could not fill ("no
pruning" could not be synthesized; the LSTM has no thresholds to repair).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

#: Where the numbers were read.
SOURCE = ("Holtz, Guha and Biswas, Robot Action Selection Learning via Layered Dimension Informed Program "
          "Synthesis, CoRL 2020, Tables 1-4 (as transcribed in ../shared/PAPER_TABLES.md)")

#: The paper's tasks, in our keys.
TASKS = ("attacker", "deflector", "passer")


@dataclass(frozen=True)
class Number:
    """One number of the paper: its id, value (``None``: the paper's dash) and kind."""

    id: str
    value: float | int | None
    kind: str  # "rate" (a fraction) or "count"


# -- Table 1: success rates -----------------------------------------------------------------------
#: our method key -> the paper's row name
T1_ROWS = {"reference": "Ref", "lstm": "LSTM", "nodim": "NoDim", "L1": "LDIPS-L1", "L2": "LDIPS-L2",
           "L3": "LDIPS-L3"}
T1: dict[str, dict[str, float]] = {
    "reference": {"attacker": 0.89, "deflector": 0.86, "passer": 0.81},
    "lstm": {"attacker": 0.78, "deflector": 0.70, "passer": 0.55},
    "nodim": {"attacker": 0.78, "deflector": 0.76, "passer": 0.60},
    "L1": {"attacker": 0.75, "deflector": 0.85, "passer": 0.70},
    "L2": {"attacker": 0.89, "deflector": 0.80, "passer": 0.65},
    "L3": {"attacker": 0.87, "deflector": 0.81, "passer": 0.74},
}

# -- Table 2: features enumerated at depth 3, and success ----------------------------------------
#: our pruning key -> the paper's row name
T2_ROWS = {"both": "LDIPS-L3 (dimension and signature pruning)", "dimension": "dimension pruning only",
           "signature": "signature pruning only", "none": "no pruning"}
T2_FEATURES: dict[str, dict[str, int]] = {
    "both": {"attacker": 175, "deflector": 174, "passer": 345},
    "dimension": {"attacker": 696, "deflector": 696, "passer": 1230},
    "signature": {"attacker": 4971, "deflector": 5013, "passer": 366},
    "none": {"attacker": 14184, "deflector": 14232, "passer": 7528},
}
T2_SUCCESS: dict[str, dict[str, float | None]] = {
    "both": {"attacker": 0.87, "deflector": 0.81, "passer": 0.74},
    "dimension": {"attacker": 0.87, "deflector": 0.81, "passer": 0.74},
    "signature": {"attacker": 0.78, "deflector": 0.76, "passer": 0.60},
    "none": {"attacker": None, "deflector": None, "passer": None},  # could not be synthesized
}

# -- Table 3: data efficiency ------------------------------------------------------------------------
#: our key -> the paper's row name
T3_ROWS = {"lstm_full": "LSTM-Full", "lstm_half": "LSTM-Half", "lstm_synth": "LSTM-Synth", "ldips": "LDIPS"}
T3: dict[str, dict[str, tuple[float, int]]] = {  # (success, examples N)
    "lstm_full": {"attacker": (0.78, 778_408), "deflector": (0.70, 440_385)},
    "lstm_half": {"attacker": (0.32, 389_204), "deflector": (0.61, 220_192)},
    "lstm_synth": {"attacker": (0.25, 750), "deflector": (0.38, 750)},
    "ldips": {"attacker": (0.87, 750), "deflector": (0.81, 750)},
}

# -- Table 4: sim to real ------------------------------------------------------------------------------
T4_PROGRAMS = {"reference": "Ref", "lstm": "LSTM", "L3": "L3"}
T4_SCENARIOS = {"sim": "Sim", "real": "Real", "repaired": "Repaired"}
T4: dict[str, dict[str, dict[str, float | None]]] = {  # task -> program -> scenario -> success
    "attacker": {"reference": {"sim": 0.89, "real": 0.42, "repaired": 0.70},
                 "lstm": {"sim": 0.78, "real": 0.48, "repaired": None},
                 "L3": {"sim": 0.87, "real": 0.50, "repaired": 0.64}},
    "deflector": {"reference": {"sim": 0.86, "real": 0.70, "repaired": 0.78},
                  "lstm": {"sim": 0.70, "real": 0.16, "repaired": None},
                  "L3": {"sim": 0.81, "real": 0.52, "repaired": 0.72}},
}


def success(method: str, task: str) -> Number | None:
    """Table 1: the success rate of ``method`` (our key) on ``task``; None where the paper has no row."""
    if method not in T1 or task not in T1[method]:
        return None
    return Number(f"Table 1 · {T1_ROWS[method]} · {task}", T1[method][task], "rate")


def features(pruning: str, task: str) -> Number | None:
    """Table 2: features enumerated at depth 3 with ``pruning`` (both, dimension, signature, none)."""
    if pruning not in T2_FEATURES:
        return None
    return Number(f"Table 2 · {T2_ROWS[pruning]} · features enumerated · {task}", T2_FEATURES[pruning][task],
                  "count")


def pruned_success(pruning: str, task: str) -> Number | None:
    """Table 2: the success of the program synthesized with ``pruning`` (None value: the paper's dash)."""
    if pruning not in T2_SUCCESS:
        return None
    return Number(f"Table 2 · {T2_ROWS[pruning]} · success · {task}", T2_SUCCESS[pruning][task], "rate")


def efficiency(policy: str, task: str, measure: str) -> Number | None:
    """Table 3: ``measure`` ("success" or "examples") of ``policy`` (lstm_full, lstm_half, lstm_synth, ldips)."""
    if policy not in T3 or task not in T3[policy]:
        return None
    rate, n = T3[policy][task]
    if measure == "success":
        return Number(f"Table 3 · {T3_ROWS[policy]} · {task} %", rate, "rate")
    return Number(f"Table 3 · {T3_ROWS[policy]} · {task} N", n, "count")


def sim_to_real(task: str, program: str, scenario: str) -> Number | None:
    """Table 4: ``program`` (reference, lstm, L3) on ``task`` in ``scenario`` (sim, real, repaired)."""
    if task not in T4 or program not in T4[task]:
        return None
    return Number(f"Table 4 · {T4_SCENARIOS[scenario]} · {task} {T4_PROGRAMS[program]}",
                  T4[task][program][scenario], "rate")


#: Our table (``ldips.reproduce.tables``) that shows each of the paper's tables.
OUR_TABLE = {"Table 1": "success_rates", "Table 2": "features_enumerated", "Table 3": "data_efficiency",
             "Table 4": "sim_to_real"}


def numbers() -> Iterator[Number]:
    """Every number of the paper, in table order."""
    for method in T1:
        for task in T1[method]:
            n = success(method, task)
            assert n is not None
            yield n
    for pruning in T2_FEATURES:
        for task in TASKS:
            for n in (features(pruning, task), pruned_success(pruning, task)):
                assert n is not None
                yield n
    for policy in T3:
        for task in T3[policy]:
            for measure in ("success", "examples"):
                n = efficiency(policy, task, measure)
                assert n is not None
                yield n
    for task in T4:
        for program in T4[task]:
            for scenario in T4_SCENARIOS:
                n = sim_to_real(task, program, scenario)
                assert n is not None
                yield n


def by_table() -> dict[str, list[Number]]:
    """The paper's numbers grouped by our table that shows them."""
    out: dict[str, list[Number]] = {}
    for n in numbers():
        out.setdefault(OUR_TABLE[n.id.split(" · ")[0]], []).append(n)
    return out


__all__ = ["Number", "SOURCE", "by_table", "efficiency", "features", "numbers", "pruned_success", "sim_to_real",
           "success"]
