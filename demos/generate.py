"""Regenerate the bundled synthetic demonstrations (deterministic by seed).

    .venv/bin/python demos/generate.py

demos/kick.csv (training, 400 rows, seed 1) and demos/kick_test.csv (fresh
rows, 2000, seed 2) are labelled by sketches/kick_program.asp over states
drawn by ldips.data.synthetic.kick_states.
"""

from pathlib import Path

from ldips.api import load_program
from ldips.data.demos import to_csv
from ldips.lang.diagnostics import Diagnostics
from ldips.infra.files import atomic_write
from ldips.data.synthetic import demonstrate, kick_states

HERE = Path(__file__).resolve().parent


def main() -> None:
    diags = Diagnostics()
    truth = load_program(HERE.parent / "sketches" / "kick_program.asp", diags)
    assert truth is not None, diags.items
    for name, rows, seed in (("kick.csv", 400, 1), ("kick_test.csv", 2000, 2)):
        d = demonstrate(truth, rows, seed, sampler=kick_states)
        atomic_write(HERE / name, to_csv(truth.header, d.start, d.next, d.inputs, d.episode))
        print(f"wrote demos/{name}: {rows} rows")


if __name__ == "__main__":
    main()
