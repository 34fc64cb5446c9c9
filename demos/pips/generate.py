"""Regenerate the bundled pips-format example (deterministic by seed).

    .venv/bin/python demos/pips/generate.py

A stop/go robot drives along a corridor towards a person. The person
stands until the robot has stopped in front of them for a moment, then
walks away and stands again further on; so each episode has a few
approach / stop / follow cycles: long runs of the same action with rare
changes. The demonstrator decides from the true distance; the files record
what the robot measured (Gaussian noise: 3 cm on positions and distance,
3 cm/s on speed), so rows near a threshold can look contradictory.

Ground truth (also written to ``stopgo_truth.asp``; the hysteresis is in
the ``start ==`` branches)::

    if d_person < 1: Stop
    elif start == Stop && d_person < 1.5: Stop
    elif d_person < 3: Slow
    elif start == Slow && d_person < 3.5: Slow
    else: Go

Writes ``stopgo_0.json`` .. ``stopgo_2.json`` (100 decisions each, seeds
0-2, one JSON element per line) and ``library.json``, a pips operator
library that, like the authors' own ``social_ref.json``, declares SqDist's
result as a length (it is an area) and contains an operator ldips lacks
(Neg), so that an import shows both reports.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DT_S = 0.25  # [s] between decisions
SPEED_MPS = {"Go": 1.2, "Slow": 0.5, "Stop": 0.0}  # robot target speed per action [m/s]
NOISE_M = 0.03  # [m] position / distance measurement noise (1 sigma)
NOISE_MPS = 0.03  # [m/s] speed measurement noise

TRUTH = """\
# Ground truth of demos/pips/stopgo_*.json (see demos/pips/generate.py).
actions Go, Slow, Stop
input d_person      : num m
input v             : num m/s
input p_robot       : vec m
input person_moving : bool

if d_person < 1: Stop
elif start == Stop && d_person < 1.5: Stop
elif d_person < 3: Slow
elif start == Slow && d_person < 3.5: Slow
else: Go
"""


def decide(start: str, d_m: float) -> str:
    """The ground-truth rule (TRUTH), on the true distance."""
    if d_m < 1.0:
        return "Stop"
    if start == "Stop" and d_m < 1.5:
        return "Stop"
    if d_m < 3.0:
        return "Slow"
    if start == "Slow" and d_m < 3.5:
        return "Slow"
    return "Go"


def _entry(name: str, kind: str, dim: list[int], value: object) -> dict:
    return {"name": name, "type": kind, "dim": dim, "value": value}


def simulate(seed: int, rows: int) -> list[dict]:
    """One episode of ``rows`` decisions as pips example objects."""
    rng = np.random.default_rng(seed)
    x_r, y_r = 0.0, float(rng.normal(0, 0.2))  # [m] robot
    x_p = float(rng.uniform(4.5, 6.0))  # [m] person, on the corridor's centre line
    v = 0.0  # [m/s]
    action = "Go"
    stopped_for = 0  # decisions the robot has been stopped in front of the person
    wait = int(rng.integers(3, 8))
    walk_to = None  # [m] where the walking person will stand again
    walk_mps = 0.0
    out = []
    for _ in range(rows):
        d = math.hypot(x_p - x_r, y_r)
        moving = walk_to is not None
        nxt = decide(action, d)
        n = lambda s: float(rng.normal(0, s))  # noqa: E731
        out.append({
            "start": _entry("start", "STATE", [0, 0, 0], action),
            "d_person": _entry("d_person", "NUM", [1, 0, 0], round(d + n(NOISE_M), 4)),
            "v": _entry("v", "NUM", [1, -1, 0], round(v + n(NOISE_MPS), 4)),
            "p_robot": _entry("p_robot", "VEC", [1, 0, 0], [round(x_r + n(NOISE_M), 4), round(y_r + n(NOISE_M), 4)]),
            "person_moving": _entry("person_moving", "BOOL", [0, 0, 0], moving),
            "output": _entry("output", "STATE", [0, 0, 0], nxt),
        })
        action = nxt
        # Robot: first-order speed response to the chosen action.
        v += (SPEED_MPS[action] - v) * 0.6
        x_r += v * DT_S
        y_r += float(rng.normal(0, 0.01)) - 0.1 * y_r
        # Person: waits for the robot to stop, then walks a few metres on.
        stopped_for = stopped_for + 1 if action == "Stop" else 0
        if walk_to is None and stopped_for >= wait:
            walk_to = x_p + float(rng.uniform(3.0, 4.5))
            walk_mps = float(rng.uniform(1.1, 1.5))
            wait = int(rng.integers(3, 8))
        if walk_to is not None:
            x_p = min(x_p + walk_mps * DT_S, walk_to)
            if x_p >= walk_to:
                walk_to = None
    return out


def library() -> list[dict]:
    """A pips operator library for the corridor task."""
    L, V, T, ONE = [1, 0, 0], [1, -1, 0], [0, 1, 0], [0, 0, 0]

    def op(name: str, types: list[str], dims: list[list[int]], out_type: str, out_dim: list[int]) -> dict:
        return {"op": name, "inputType": types, "inputDim": dims, "outputType": out_type, "outputDim": out_dim}

    return [
        op("Plus", ["NUM", "NUM"], [L, L], "NUM", L),
        op("Minus", ["NUM", "NUM"], [L, L], "NUM", L),
        op("Minus", ["NUM", "NUM"], [V, V], "NUM", V),
        op("DividedBy", ["NUM", "NUM"], [L, V], "NUM", T),
        op("Abs", ["NUM"], [V], "NUM", V),
        op("Norm", ["VEC"], [L], "NUM", L),
        op("SqDist", ["VEC", "VEC"], [L, L], "NUM", L),  # as declared in pips' social_ref.json: wrong, it is m^2
        op("VecX", ["VEC"], [L], "NUM", L),
        op("Neg", ["NUM"], [V], "NUM", V),
        op("Sin", ["NUM"], [ONE], "NUM", ONE),
    ]


def examples_text(elements: list[dict]) -> str:
    """A pips examples file, one element per line (pips reads any JSON layout)."""
    return "[\n" + ",\n".join(json.dumps(e, separators=(", ", ": ")) for e in elements) + "\n]\n"


def main() -> None:
    for seed in range(3):
        path = HERE / f"stopgo_{seed}.json"
        path.write_text(examples_text(simulate(seed, 100)), encoding="utf-8")
        print(f"wrote {path.relative_to(HERE.parent.parent)}")
    (HERE / "library.json").write_text(json.dumps(library(), indent=1) + "\n", encoding="utf-8")
    (HERE / "stopgo_truth.asp").write_text(TRUTH, encoding="utf-8")
    print("wrote demos/pips/library.json, demos/pips/stopgo_truth.asp")


if __name__ == "__main__":
    main()
