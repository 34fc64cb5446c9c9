"""One synthesis in a child process, under a wall-time and a memory budget.

Stage: reproduction, synthesis cells.
Takes: a :class:`SynthJob` (the sketch's text, the demonstrations' path,
:class:`ldips.synth.run.Options` fields) and the budget (seconds, MB).
Returns: a JSON-able dict — ``status`` ``ok`` (with the program text,
training accuracy, feature counts, seconds per layer, wall time, the
child's peak resident memory and its pool workers' largest), ``over_time``,
``over_memory`` or ``failed`` (with the reason).

The child sets its address-space limit (``RLIMIT_AS``) to the memory
budget, so a search that outgrows it fails with ``MemoryError`` in the
child and is reported, never taking the machine down; the parent kills a
child that outlives the time budget. Peak memory is the high-water mark
of the child's own address space (``VmHWM``), so it measures that
synthesis alone.

Child side: ``python -m ldips.reproduce.synth_worker MEMORY_MB SECONDS`` reads
the job as JSON on stdin and prints the result as one JSON line.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from typing import Any

#: Seconds the child gets beyond the synthesis budget (start-up, loading, writing).
GRACE_S = 30.0


@dataclass(frozen=True)
class SynthJob:
    sketch_name: str  # for messages, e.g. "sketches/attacker.asp (header)"
    sketch_text: str
    demos_path: str
    options: dict[str, object] = field(default_factory=dict)  # ldips.synth.run.Options fields
    #: processes growing the cross-validation folds (a local pool started by the child; the
    #: program is the same for any number, so it is not part of a cell's key)
    workers: int = 1


def run_synthesis(job: SynthJob, seconds: float, memory_mb: int, *, grace_s: float = GRACE_S) -> dict[str, object]:
    """Run ``job`` in a child process within the budget; see the module docstring.

    The child is killed ``grace_s`` after the time budget (the engine gets the
    budget as its own ``timeout_s`` and may stop by itself, marked
    ``budget_exhausted``)."""
    cmd = [sys.executable, "-m", "ldips.reproduce.synth_worker", str(int(memory_mb)), repr(float(seconds))]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(json.dumps(asdict(job)), timeout=seconds + grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return {"status": "over_time", "reason": f"did not finish within the budget of {seconds:g} s",
                "wall_s": time.perf_counter() - t0}
    wall = time.perf_counter() - t0
    lines = [ln for ln in out.splitlines() if ln.startswith("{")]
    if lines:
        result = json.loads(lines[-1])
        result["wall_s"] = wall
        return result
    tail = " ".join(err.strip().splitlines()[-3:])
    if proc.returncode < 0:
        reason = f"the synthesis process was killed by signal {-proc.returncode} (out of memory?)"
    else:
        reason = f"the synthesis process exited with status {proc.returncode}: {tail}"
    return {"status": "failed", "reason": reason, "wall_s": wall}


def _peak_rss_mb() -> float:
    """This process's peak resident memory [MB].

    Linux's ``ru_maxrss`` carries the parent's peak over ``exec`` (the
    reproduction process forks the child while it holds trained models), so
    read the high-water mark of this address space, ``VmHWM``, where there is
    one.
    """
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0  # kB
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KB on Linux


def _child(memory_mb: int, seconds: float) -> dict[str, object]:
    import resource

    limit = memory_mb * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    job = SynthJob(**json.loads(sys.stdin.read()))
    try:
        from dataclasses import fields

        from ldips import api
        from ldips.lang.diagnostics import Diagnostics
        from ldips.lang.source import SourceFile
        from ldips.synth.run import Options, SynthesisError, synthesize

        diags = Diagnostics()
        sketch = api.check_source(SourceFile(job.sketch_name, job.sketch_text), diags)
        demos = None
        if sketch is not None:
            demos, _ = api.load_demos_for(sketch.header, job.demos_path, diags)
        if sketch is None or demos is None:
            return {"status": "failed", "reason": "; ".join(f"{d.file}:{d.span}: {d.message}" for d in diags.errors)}
        known = {f.name for f in fields(Options)}
        chosen: dict[str, Any] = {k: v for k, v in job.options.items() if k in known}
        if "timeout_s" in known:
            chosen["timeout_s"] = seconds
        from ldips.infra.executor import LocalExecutor

        t0 = time.perf_counter()
        try:
            with LocalExecutor(max(1, job.workers)) as pool:
                result = synthesize(sketch, demos, Options(**chosen), executor=pool)
        except SynthesisError as e:
            return {"status": "failed", "reason": str(e), "peak_rss_mb": _peak_rss_mb()}
        synth_s = time.perf_counter() - t0
        report = result.as_json()
        return {
            "status": "ok", "program": result.text, "met_min_accuracy": result.met,
            "training": report["training"], "features": report["features"], "layer_seconds": report["seconds"],
            "budget_exhausted": bool(report.get("budget_exhausted", False)), "synth_s": synth_s,
            "peak_rss_mb": _peak_rss_mb(), "workers": job.workers,
            "workers_peak_rss_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0, "rows": demos.n,
            "ignored_options": sorted(set(job.options) - known),
        }
    except MemoryError:
        return {"status": "over_memory", "reason": f"needed more than the budget of {memory_mb} MB",
                "peak_rss_mb": _peak_rss_mb()}


def main() -> None:
    memory_mb, seconds = int(sys.argv[1]), float(sys.argv[2])
    result = _child(memory_mb, seconds)
    sys.stdout.write(json.dumps(result) + "\n")


if __name__ == "__main__":
    main()
