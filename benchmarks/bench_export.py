"""Benchmark: decisions per second of an exported, compiled C++ policy (and the Python module's).

For each bundled reference program: export it (--lang cpp), compile a driver that
loads 1,000,000 states drawn around its thresholds (ldips.export.sample) from a
binary file and times decide() over all of them (best of 5 passes; the chosen
actions are summed so the calls cannot be optimised away); the same states through
the exported Python module (100,000 of them) and through the numpy evaluator
(vectorised, all at once), for scale.

Usage: python benchmarks/bench_export.py [--states N] [--programs a.asp ...]
Prints one line per program; asserts nothing.
"""

from __future__ import annotations

import argparse
import importlib.util
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ldips import api  # noqa: E402
from ldips.export import cpp  # noqa: E402
from ldips.export.common import prepare  # noqa: E402
from ldips.export.sample import sample_states  # noqa: E402
from ldips.lang.diagnostics import Diagnostics  # noqa: E402
from ldips.lang.interp import decide_all  # noqa: E402

PROGRAMS = ("attacker_ref.asp", "deflector_ref.asp", "passer_ref.asp", "kick_program.asp")
FLAGS = ["-std=c++17", "-O2", "-ffp-contract=off"]


def driver(ns: str, header: Path, fields: list, n_cols: int) -> str:
    """A main() that reads N rows of float64 columns (start code first) and times decide()."""
    fill = []
    col = 1
    for f in fields:
        if f.kind == "vec":
            fill.append(f"in.{f.ident} = {ns}::Vec2{{r[{col}], r[{col + 1}]}};")
            col += 2
        elif f.kind == "bool":
            fill.append(f"in.{f.ident} = r[{col}] != 0.0;")
            col += 1
        else:
            fill.append(f"in.{f.ident} = r[{col}];")
            col += 1
    body = "\n            ".join(fill)
    return f"""#include "{header}"
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>
int main(int argc, char** argv) {{
    std::FILE* f = std::fopen(argv[1], "rb");
    long n = std::atol(argv[2]);
    std::vector<double> data(static_cast<std::size_t>(n) * {n_cols});
    if (std::fread(data.data(), sizeof(double), data.size(), f) != data.size()) return 2;
    std::vector<{ns}::Inputs> states(static_cast<std::size_t>(n));
    std::vector<{ns}::Action> starts(static_cast<std::size_t>(n));
    for (long i = 0; i < n; ++i) {{
        const double* r = &data[static_cast<std::size_t>(i) * {n_cols}];
        {ns}::Inputs in{{}};
            {body}
        states[static_cast<std::size_t>(i)] = in;
        starts[static_cast<std::size_t>(i)] = static_cast<{ns}::Action>(static_cast<int>(r[0]));
    }}
    double best = 1e30;
    long sum = 0;
    for (int pass = 0; pass < 5; ++pass) {{
        auto t0 = std::chrono::steady_clock::now();
        for (long i = 0; i < n; ++i) sum += static_cast<int>({ns}::decide(states[static_cast<std::size_t>(i)], starts[static_cast<std::size_t>(i)]));
        double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (s < best) best = s;
    }}
    std::printf("%.6f %ld\\n", best, sum);
    return 0;
}}
"""


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--states", type=int, default=1_000_000)
    p.add_argument("--programs", nargs="*", default=list(PROGRAMS))
    args = p.parse_args()
    compiler = shutil.which("c++")
    print(f"compiler: {compiler} ({subprocess.run([compiler or 'c++', '--version'], capture_output=True, text=True).stdout.splitlines()[0] if compiler else 'none'}), flags {' '.join(FLAGS)}")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.programs:
            src = api.read_source(ROOT / "sketches" / name)
            checked = api.check_source(src, Diagnostics())
            assert checked is not None
            states = sample_states(checked, args.states, seed=1)
            cols = [states.start.astype(np.float64)]
            for iname, _ in checked.header.inputs:
                v = np.asarray(states.inputs[iname], dtype=np.float64)
                cols += [v[:, 0], v[:, 1]] if v.ndim == 2 else [v]
            table = np.ascontiguousarray(np.stack(cols, axis=1))
            data = Path(tmp) / f"{name}.bin"
            table.tofile(data)
            header = Path(tmp) / f"{name}.hpp"
            ns = cpp.namespace_for(name)
            header.write_text(api.export_program(checked, src, "cpp"))
            fields = list(prepare(checked, src.name, src.text, cpp.RESERVED).fields)
            main_cpp = Path(tmp) / f"{name}_bench.cpp"
            main_cpp.write_text(driver(ns, header, fields, table.shape[1]))
            exe = Path(tmp) / f"{name}_bench"
            line = f"{name}: {args.states:,} states"
            if compiler:
                subprocess.run([compiler, *FLAGS, str(main_cpp), "-o", str(exe)], check=True)
                out = subprocess.run([str(exe), str(data), str(args.states)], capture_output=True, text=True,
                                     check=True).stdout.split()
                seconds = float(out[0])
                line += f"; C++ {args.states / seconds / 1e6:.1f} M decisions/s ({seconds / args.states * 1e9:.1f} ns each)"
            # The exported Python module, on 100,000 of the states.
            py = Path(tmp) / f"{ns}.py"
            py.write_text(api.export_program(checked, src, "python"))
            spec = importlib.util.spec_from_file_location(ns, py)
            assert spec is not None and spec.loader is not None
            mod = importlib.util.module_from_spec(spec)
            sys.modules[ns] = mod  # dataclasses look their module up
            spec.loader.exec_module(mod)
            k = min(100_000, args.states)
            rows = [mod.Inputs(**{f.ident: (tuple(states.inputs[f.name][i]) if f.kind == "vec" else
                                            bool(states.inputs[f.name][i]) if f.kind == "bool" else
                                            float(states.inputs[f.name][i])) for f in fields}) for i in range(k)]
            acts = list(mod.Action)
            starts = [acts[int(s)] for s in states.start[:k]]
            t0 = time.perf_counter()
            for r, s in zip(rows, starts):
                mod.decide(r, s)
            py_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            with np.errstate(all="ignore"):
                decide_all(checked.file.policy, checked.header.actions, states.inputs, states.start)
            np_s = time.perf_counter() - t0
            line += (f"; Python module {k / py_s / 1e6:.2f} M/s; numpy evaluator (batch) "
                     f"{args.states / np_s / 1e6:.1f} M/s")
            print(line, flush=True)


if __name__ == "__main__":
    main()
