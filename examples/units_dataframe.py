"""Train, evaluate and run a soccer attacker from a pandas DataFrame logged in cm and km/h.

A tracking system rarely logs SI units: here the bundled attacker demonstrations
are turned into the table such a system would write (positions in cm,
velocities in km/h, time in ms, units in the column names), and everything
else is ldips's library API:

1. ``ldips.synthesize`` fills the sketch's holes from the first 7 of 10 episodes; the
   sketch declares its inputs in the table's units, so the thresholds are
   written in them (``dist(p_r, p_b) < 180`` is 180 cm, ``norm(v_r - v_b) < 0.32`` 0.32 km/h);
   the SI sketch on the SI table finds the same program (1.8 m, 0.2274 m, 0.09 m/s);
2. ``ldips.evaluate`` scores the program on the episodes it did not see;
3. ``Program.decide`` makes one decision from values in cm and km/h;
4. ``ldips.run`` plays it in the simulator, which reads its inputs in SI: the
   program converts, so it plays as the same program written in m and m/s.

Run from the repository root: ``python examples/units_dataframe.py``
(tests/library/test_examples.py runs it).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

import ldips

ROOT = Path(__file__).resolve().parent.parent

SKETCH = """\
actions Goto, Inter, Kick
input p_r : vec cm                # robot position
input v_r : vec km/h              # robot velocity
input h_r : vec 1                 # robot heading (unit vector)
input p_b : vec cm                # ball position
input v_b : vec km/h              # ball velocity
input p_g : vec cm                # centre of the goal to score in
ops norm, dist, -, +

if (start == Kick && dist(p_r, p_b) < ?x_keep) || (dist(p_r, p_b) < ?x_near && norm(v_r - v_b) < ?x_rel): Kick
elif ?e > ?x: Inter
else: Goto
"""

#: SI column -> the unit the "tracking system" logs it in, and the factor from SI to it
LOGGED = {"m": ("cm", 100.0), "m/s": ("km/h", 3.6), "s": ("ms", 1000.0)}


def as_logged(si: pd.DataFrame) -> pd.DataFrame:
    """The SI demonstrations as logged: ``p_r.x[m]`` -> ``p_r.x[cm]`` (x 100), ``v_b.y[m/s]``
    -> ``v_b.y[km/h]`` (x 3.6), ``t[s]`` -> ``t[ms]``."""
    out = {}
    for col in si.columns:
        name, _, unit = col.partition("[")
        unit = unit.rstrip("]")
        if unit in LOGGED:
            new, factor = LOGGED[unit]
            out[f"{name}[{new}]"] = si[col] * factor
        else:
            out[col] = si[col]
    return pd.DataFrame(out)


def main() -> int:
    table = as_logged(pd.read_csv(ROOT / "demos" / "attacker.csv"))
    train, test = table[table["episode"] < 7], table[table["episode"] >= 7]
    print(f"demonstrations: {len(train)} rows of {train['episode'].nunique()} episodes to train on, "
          f"{len(test)} rows of {test['episode'].nunique()} to test on; columns {', '.join(table.columns[4:8])}, ...")

    result = ldips.synthesize(ldips.load(SKETCH), train)
    program = result.program
    print("\nsynthesized (thresholds in the declared units):")
    print(program.text.split("\n\n", 1)[1].rstrip())
    for t in result.thresholds:
        print(f"  {t.feature} {t.op} {t.text} {t.unit}".rstrip())

    score = ldips.evaluate(program, test)
    print(f"\nheld-out episodes: accuracy {score.accuracy:.3f} ({score.correct}/{score.rows} rows)")

    near = program.decide("Goto", p_r=(0, 0), v_r=(20, 0), h_r=(1, 0), p_b=(10, 0), v_b=(20.3, 0), p_g=(450, 0))
    print(f"one decision: the robot 10 cm behind the ball, moving with it at 20 km/h -> {near}")

    run = ldips.run(program, "soccer-attacker", episodes=300, seed=0)
    lo, hi = run.ci95
    print(f"\nsoccer-attacker: success {run.success_rate:.3f} (95% CI {lo:.3f}-{hi:.3f}) over {run.episodes} episodes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
