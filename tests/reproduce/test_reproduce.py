"""The reproduction framework: a tiny run writes every table and plot, well-formed, resumable, repeatable."""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import ROOT, SKETCHES

from ldips.reproduce import rerender, reproduce
from ldips.reproduce.cache import cell_key
from ldips.reproduce.cells import Log, header_of
from ldips.reproduce.plan import TASKS, TINY
from ldips.reproduce.render import markdown, validate, validate_cell
from ldips.reproduce.synth_worker import SynthJob, run_synthesis
from ldips.reproduce.tables import METHODS, TABLES


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One tiny reproduction into a fresh output and cache directory."""
    base = tmp_path_factory.mktemp("reproduce")
    log = Log(io.StringIO())
    docs = reproduce(TINY, base / "out", cache=base / "cache", root=ROOT, log=log)
    return base, docs, log


def test_every_table_and_plot_is_written_and_well_formed(run):
    from PIL import Image

    base, docs, log = run
    out = base / "out"
    assert list(docs) == list(TABLES) and log.errors == 0
    for name in TABLES:
        doc = json.loads((out / f"{name}.json").read_text())
        validate(doc)
        assert doc == docs[name] and doc["scale"] == "tiny"
        assert (out / f"{name}.md").read_text() == markdown(doc)  # the Markdown is the JSON rendered
        for plot in doc["plots"]:
            with Image.open(out / plot) as im:
                im.verify()
            with Image.open(out / plot) as im:
                assert im.format == "PNG" and im.size[0] > 200 and im.size[1] > 100
    assert {p.name for p in out.glob("*.png")} == {"success_rates.png", "data_efficiency.png", "heatmap.png"}
    progress = log.stream.getvalue()
    assert "== success_rates" in progress and "LSTM training" in progress and " done in " in progress


def test_table_1_has_every_method_on_every_task(run):
    _, docs, _ = run
    doc = docs["success_rates"]
    assert [r["key"] for r in doc["rows"]] == [m for m, _ in METHODS]
    for r in doc["rows"]:
        for t in TASKS:
            for key in (t.key, f"{t.key}_exact"):
                cell = r["cells"][key]
                if r["key"] == "L2" and t.key == "passer":
                    assert cell["type"] == "status" and "no L2 sketch" in cell["reason"]
                    continue
                if key.endswith("_exact") and r["key"] in ("reference", "demonstrator"):
                    assert cell["type"] == "text"  # the reference does not learn; it is the exact demonstrator
                    continue
                assert cell["type"] == "success", (r["key"], key, cell)
                assert cell["episodes"] == TINY.test_episodes[t.key]
            assert r["cells"][f"{t.key}_paper"]["type"] == "paper"
            if r["key"] in ("tree_raw", "tree_bank", "lstm"):
                assert r["cells"][t.key]["runs"] == len(TINY.seeds) and "sd" in r["cells"][t.key]
    reference = {t.key: next(r for r in doc["rows"] if r["key"] == "reference")["cells"][t.key] for t in TASKS}
    assert reference["attacker"]["paper"] == 0.89
    assert reference["attacker"]["paper_id"] == "Table 1 · Ref · attacker"
    # the paper's 18 numbers of Table 1, each beside one cell of ours
    ids = [c["paper_id"] for r in doc["rows"] for c in r["cells"].values() if "paper_id" in c]
    assert len(ids) == len(set(ids)) == 18
    # the baselines were trained and validated, not skipped
    assert all(r["cells"]["accuracy"]["type"] == "number" for r in doc["extra_tables"][0]["rows"])
    assert any("LDIPS-L3" in block["title"] for block in doc["code"])


def test_table_1_reference_agrees_with_ldips_run(run):
    from ldips.cli import main

    _, docs, _ = run
    cell = next(r for r in docs["success_rates"]["rows"] if r["key"] == "reference")["cells"]["attacker"]
    result = CliRunner().invoke(main, ["run", "--env", "soccer-attacker", str(SKETCHES / "attacker_ref.asp"),
                                       "--episodes", str(cell["episodes"]), "--format", "json"])
    assert result.exit_code == 0, result.output
    cli = json.loads(result.stdout)
    assert (cli["success_rate"], cli["ci95"], cli["outcomes"]) == (cell["success_rate"], cell["ci95"],
                                                                    cell["outcomes"])


def test_pruning_removes_features(run):
    _, docs, _ = run
    for t in TASKS:
        counts = {r["key"].split("_", 1)[1]: r["cells"]["features"]["value"]
                  for r in docs["features_enumerated"]["rows"] if r["key"].startswith(t.key + "_")}
        assert set(counts) == {"both", "dimension", "signature", "none", "ours"}
        assert counts["both"] <= min(counts["dimension"], counts["signature"]) <= counts["none"]
        assert counts["ours"] <= counts["both"]  # normal forms prune further
    rows = {r["key"]: r["cells"] for r in docs["features_enumerated"]["rows"]}
    assert rows["attacker_both"]["features"]["value"] < rows["attacker_none"]["features"]["value"]
    assert rows["attacker_both"]["features"]["paper"] == 175 and rows["passer_none"]["success"]["paper"] is None


def test_data_efficiency_heatmap_and_cost_hold_their_numbers(run):
    _, docs, _ = run
    series = docs["data_efficiency"]["data"]["series"]["attacker"]
    assert [p["trajectories"] for p in series["lstm"]] == list(TINY.efficiency_episodes["attacker"])
    bundled = sum(1 for line in (ROOT / "demos" / "attacker.csv").read_text().splitlines() if line.strip()) - 1
    assert series["lstm"][0]["examples"] == bundled  # the first 10 training problems are the bundled demos
    assert {"ldips", "lstm_full", "lstm_half", "lstm_synth", "reference"} <= set(series)
    rows = {r["key"]: r["cells"] for r in docs["data_efficiency"]["rows"]}
    full, half = TINY.lstm_full_examples["attacker"], TINY.lstm_full_examples["attacker"] // 2
    assert (rows["attacker_lstm_full"]["examples"]["value"], rows["attacker_lstm_half"]["examples"]["value"]) == \
        (full, half)  # exactly N decisions, the last trajectory cut
    assert rows["attacker_lstm_full"]["examples"]["paper"] == 778_408
    maps = docs["heatmap"]["data"]["maps"]
    assert set(maps) == {"reference", "L3", "lstm"}
    assert sum(sum(col) for col in maps["reference"]["tries"]) == TINY.heatmap_episodes
    assert len(docs["heatmap"]["data"]["training_starts"]) == 10
    cost = docs["synthesis_cost"]["rows"]
    # per task: L1, L2, L3 and NoDim in both settings, the 4 prunings of Table 2; the passer has no L2 sketch
    assert len(cost) == 3 * (2 * 4 + 4) - 2
    for r in cost:
        assert r["cells"]["memory"]["unit"] == "MB" and r["cells"]["memory"]["value"] > 10


def _bundled_demos_rows(key: str) -> int:
    """The rows of a task's bundled demonstrations, as the CSV reader reads them."""
    from ldips import api
    from ldips.lang.diagnostics import Diagnostics
    from ldips.reproduce.plan import task_setup

    diags = Diagnostics()
    demos, _ = api.load_demos_for(None, ROOT / task_setup(key).demos, diags)
    assert demos is not None and not diags.has_errors
    return demos.n


def test_table_3_gives_the_bundled_demonstrations_as_read_for_ldips(run):
    _, docs, _ = run
    doc = docs["data_efficiency"]
    keys = [r["key"] for r in doc["rows"] if r["key"].endswith("_ldips")]
    assert keys == [f"{k}_ldips" for k in TINY.efficiency_tasks]
    for key in TINY.efficiency_tasks:
        cells = next(r for r in doc["rows"] if r["key"] == f"{key}_ldips")["cells"]
        assert cells["examples"]["value"] == _bundled_demos_rows(key), cells["examples"]
        assert cells["trajectories"]["value"] == next(t for t in TASKS if t.key == key).trajectories


def test_table_3_plots_ldips_and_the_lstm_on_the_same_set_at_the_same_size(run):
    """The first LSTM set is the bundled demonstrations (the first 10 training
    problems): LDIPS-L3's point, learned from those, has the same examples."""
    _, docs, _ = run
    series = docs["data_efficiency"]["data"]["series"]["attacker"]
    first = series["lstm"][0]
    assert first["trajectories"] == next(t for t in TASKS if t.key == "attacker").trajectories
    assert series["ldips"]["examples"] == first["examples"] == _bundled_demos_rows("attacker") == 1606


def test_a_second_run_comes_from_the_cache_and_is_identical(run):
    base, _, _ = run
    log = Log(io.StringIO())
    reproduce(TINY, base / "again", cache=base / "cache", root=ROOT, log=log)
    assert log.computed == 0 and log.cached > 0
    for path in sorted((base / "out").iterdir()):
        if path.is_file():
            assert (base / "again" / path.name).read_bytes() == path.read_bytes(), path.name


def test_rerender_draws_the_same_files_from_the_json_alone(run, tmp_path):
    base, _, _ = run
    for path in (base / "out").glob("*.json"):
        (tmp_path / path.name).write_text(path.read_text())
    written = rerender(tmp_path)
    assert sorted(written) == sorted(p.name for p in (base / "out").iterdir() if p.suffix in (".md", ".png"))
    for name in written:
        assert (tmp_path / name).read_bytes() == (base / "out" / name).read_bytes(), name


def test_an_interrupted_run_resumes_where_it_stopped(run, tmp_path):
    """Cells missing from the cache (never finished) are computed; the others are not."""
    import shutil

    base, _, _ = run
    cache = tmp_path / "cache"
    shutil.copytree(base / "cache", cache)
    dropped = 0
    for path in (cache / "cells").glob("*.json"):
        if "L1 synthesis" in json.loads(path.read_text())["label"]:
            path.unlink()
            dropped += 1
    assert dropped == 2 * len(TASKS)  # both settings
    log = Log(io.StringIO())
    docs = reproduce(TINY, tmp_path / "out", cache=cache, root=ROOT, log=log)
    assert log.computed == dropped  # the runs of the L1 programs are keyed by their text: still cached
    assert docs["success_rates"] == json.loads((base / "out" / "success_rates.json").read_text())


def test_cell_keys_follow_their_parameters():
    a = cell_key("run", {"env": "x", "episodes": 10, "seed": 0})
    assert a == cell_key("run", {"seed": 0, "episodes": 10, "env": "x"})
    assert a != cell_key("run", {"env": "x", "episodes": 11, "seed": 0})
    assert a != cell_key("synth", {"env": "x", "episodes": 10, "seed": 0})


def test_a_synthesis_over_its_budget_says_so():
    text = header_of((SKETCHES / "passer.asp").read_text())  # depth 3 takes minutes and gigabytes
    job = SynthJob("passer.asp (header)", text, str(ROOT / "demos" / "passer.csv"), {"depth": 3})
    late = run_synthesis(job, 0.5, 16_000, grace_s=1.0)
    assert late["status"] == "over_time" or late.get("budget_exhausted"), late
    assert late["wall_s"] < 20
    big = run_synthesis(job, 120.0, 600)
    assert big["status"] == "over_memory" and "600 MB" in big["reason"], big


def test_a_broken_sketch_is_a_failed_cell_not_a_crash():
    job = SynthJob("bad.asp", "actions A, B\ninput x : num m\nif x < : A\nelse: B\n", str(ROOT / "demos" / "kick.csv"))
    result = run_synthesis(job, 30.0, 4000)
    assert result["status"] == "failed" and "bad.asp" in result["reason"]


def test_l1_sketches_are_the_references_with_thresholds_as_holes():
    number = re.compile(r"(?<![\w.?])\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
    for t in TASKS:
        ref, sketch = (SKETCHES.parent / t.reference).read_text(), (SKETCHES.parent / t.l1).read_text()

        def policy(text: str) -> str:
            body = text[len(header_of(text)):]
            return " ".join(re.sub(r"#.*", "", body).split())

        declared = [[ln for ln in header_of(x).splitlines() if ln.startswith(("actions", "input"))]
                    for x in (ref, sketch)]
        assert declared[0] == declared[1], t.key
        assert number.sub("?x", policy(ref)) == re.sub(r"\?x_\w+", "?x", policy(sketch)), t.key


def test_header_of_keeps_the_header_lines():
    text = "# c\nactions A, B\ninput x : num m\n\nif x < 1: A\nelse: B\n"
    assert header_of(text) == "# c\nactions A, B\ninput x : num m\n\n"
    assert header_of("actions A\n") == "actions A\n"


def test_validate_rejects_malformed_documents(run):
    _, docs, _ = run
    doc = json.loads(json.dumps(docs["success_rates"]))
    validate(doc)
    bad = json.loads(json.dumps(doc))
    bad["rows"][0]["cells"]["attacker"]["ci95"] = [0.0, 0.01]
    with pytest.raises(ValueError, match="does not bracket"):
        validate(bad)
    bad = json.loads(json.dumps(doc))
    del bad["plots"]
    with pytest.raises(ValueError, match="no 'plots'"):
        validate(bad)
    bad = json.loads(json.dumps(doc))
    bad["rows"][0]["cells"]["nowhere"] = {"type": "text", "value": "x"}
    with pytest.raises(ValueError, match="no column"):
        validate(bad)
    with pytest.raises(ValueError, match="known status"):
        validate_cell({"type": "status", "status": "meh", "reason": "x"})


def test_the_command_line_lists_and_refuses_unknown_tables():
    cmd = [sys.executable, "-m", "ldips.reproduce"]
    listed = subprocess.run(cmd + ["--list"], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert listed.returncode == 0 and listed.stdout.split() == list(TABLES)
    bad = subprocess.run(cmd + ["--only", "nope"], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert bad.returncode == 2 and "invalid choice" in bad.stderr


def test_rendering_reads_documents_only():
    """render.py imports none of the computing modules: what it draws it reads from the document."""
    source = (ROOT / "ldips" / "reproduce" / "render.py").read_text()
    assert not re.findall(r"^\s*(?:from|import) ldips\.(?!reproduce\.render)", source, re.M)


def test_a_baseline_trains_on_another_csv(tmp_path):
    """Table 4 retrains on corrections: a training set may be any demonstration CSV of the task."""
    from ldips.baselines import unavailable
    from ldips.reproduce.cache import Cache
    from ldips.reproduce.cells import Context, TrainingSet, trained
    from ldips.reproduce.plan import task_setup

    if unavailable("tree") is not None:
        pytest.skip(str(unavailable("tree")))
    lines = (ROOT / "demos" / "attacker.csv").read_text().splitlines(keepends=True)
    half = [ln for ln in lines if ln.split(",")[0] in ("episode", "0", "1", "2", "3", "4")]
    (tmp_path / "corrections.csv").write_text("".join(half))
    ctx = Context(ROOT, TINY, Cache(tmp_path / "cache"), Log(io.StringIO()))
    setup = task_setup("attacker")
    other = trained(ctx, setup, "tree_raw", TrainingSet(csv=str(tmp_path / "corrections.csv")))
    bundled = trained(ctx, setup, "tree_raw")
    assert other["type"] == bundled["type"] == "baseline"
    assert other["rows"] == len(half) - 1 < bundled["rows"] == len(lines) - 1 and other["cell"] != bundled["cell"]
    seeded = trained(ctx, setup, "tree_raw", seed=1)
    assert seeded["cell"] != bundled["cell"] and seeded["report"]["config"]["seed"] == 1


def test_peak_memory_is_the_synthesis_process_own():
    """Linux's ru_maxrss would report the parent's peak after exec; the child's own is measured."""
    import numpy as np

    ballast = np.ones(400_000_000 // 8)  # the parent holds 400 MB
    job = SynthJob("attacker.asp (header)", header_of((SKETCHES / "attacker.asp").read_text()),
                   str(ROOT / "demos" / "attacker.csv"), {"depth": 2})
    result = run_synthesis(job, 60.0, 4000)
    assert result["status"] == "ok" and 10 < result["peak_rss_mb"] < 300, result["peak_rss_mb"]
    assert ballast.sum() == ballast.size


def test_sim_to_real_table_has_sim_real_and_repaired_for_each_soccer_program(run):
    _, docs, _ = run
    doc = docs["sim_to_real"]
    assert set(doc["results"]) == {"attacker", "deflector"}
    for task, programs in doc["results"].items():
        assert set(programs) == {"reference", "L3", "lstm"}
        ref = programs["reference"]
        for k in ("sim", "real", "repaired"):
            validate_cell(ref[k])
            assert ref[k]["type"] == "success" and ref[k]["episodes"] == TINY.test_episodes[task]
        assert (ref["sim"]["physics"], ref["real"]["physics"], ref["repaired"]["physics"]) == ("default", "real", "real")
        assert programs["lstm"]["repaired"]["type"] == "text" and programs["lstm"]["repaired"]["paper"] is None
    rows = {r["key"]: r["cells"] for r in doc["rows"]}
    # The L3 program's corrections were recorded in the run (the reference's are bundled).
    assert rows["attacker_L3"]["corrections"]["type"] in ("text", "status")
    assert rows["attacker_reference"]["corrections"]["value"] == "demos/attacker_real.csv"
    # the repair was chosen by rollouts among candidates, the program itself first
    assert rows["attacker_reference"]["chosen"]["value"].split(" (")[1].startswith("unrepaired ")
    ids = [c["paper_id"] for r in doc["rows"] for c in r["cells"].values() if "paper_id" in c]
    assert len(ids) == len(set(ids)) == 18


# -- what a cell kind's fingerprint leaves out, it must not import ------------------------------
_KINDS_SCRIPT = r"""
import json, sys
from pathlib import Path
from ldips.reproduce.cache import Cache
from ldips.reproduce.cells import Context, Log, reference, recorded, success, trained, baseline
from ldips.reproduce.plan import TASKS, TINY

def loaded_now():
    return {str(Path(m.__file__).resolve()) for name, m in list(sys.modules.items())
            if name.startswith("ldips.") and getattr(m, "__file__", None)}
harness = loaded_now()  # what the reproduction's own package imports, before any cell runs
ctx = Context(Path(sys.argv[1]), TINY, Cache(Path(sys.argv[2])), Log())
task = next(t for t in TASKS if t.key == sys.argv[3])
kind = sys.argv[4]
if kind == "run":
    success(ctx, task, reference(ctx, task), episodes=1)
elif kind == "record":
    recorded(ctx, task, 1)
else:
    for name in ("lstm", "tree_raw", "tree_bank"):
        baseline(ctx, task, name)  # training alone; its episodes are a run cell
loaded = {kind: sorted(loaded_now() - harness)}
print(json.dumps(loaded))
"""


@pytest.mark.skipif(not __import__("importlib.util").util.find_spec("torch"), reason="needs the baselines extra")
@pytest.mark.parametrize("task", ["attacker", "passer"])
def test_a_kind_never_imports_what_its_fingerprint_leaves_out(tmp_path, task):
    """Every ldips module a cell of a kind loads (beyond what the reproduction's
    own package imports before any cell runs) is in that kind's fingerprint:
    running, recording and training leave the synthesis folders out of their
    cache key, and a cell of one simulator the other simulator's folder; if one
    of them started importing a left-out module, a change there would silently
    reuse stale cells."""
    if task == "passer":
        pytest.importorskip("highway_env")
    from ldips.reproduce.cache import ENV_FAMILIES, code_files, env_family

    loaded: dict[str, set[Path]] = {}
    for kind in ("run", "record", "train") if task == "attacker" else ("run", "record"):
        # each kind in a fresh interpreter: what one kind loads must not hide in another's
        proc = subprocess.run([sys.executable, "-c", _KINDS_SCRIPT, str(ROOT), str(tmp_path / "cache"), task, kind],
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
        loaded.update({k: {Path(f) for f in v} for k, v in json.loads(proc.stdout.strip().splitlines()[-1]).items()})
    env = next(t.env for t in TASKS if t.key == task)
    assert any(f.name == "interp.py" for f in loaded["run"])  # the script did the work
    for kind, files in loaded.items():
        missing = files - {f.resolve() for f in code_files(kind, env)}
        assert not missing, (kind, sorted(str(f) for f in missing))
    if task == "attacker":
        assert any(f.name == "bank.py" for f in loaded["train"])
        assert not any(f.name == "run.py" and f.parent.name == "synth" for f in loaded["run"])
    family = env_family(env)
    envs = {f for f in loaded["run"] | loaded["record"] if "envs" in f.parts}
    assert family is not None and any(family in f.parts for f in envs)
    others = [f for f in ENV_FAMILIES if f != family]
    assert not [f for f in envs if any(o in f.parts for o in others)], sorted(map(str, envs))


def test_fingerprints_read_the_code_a_cell_runs():
    from ldips.reproduce.cache import code_files

    def names(kind, env=None):
        import ldips

        base = Path(ldips.__file__).resolve().parent
        return {str(f.relative_to(base)) for f in code_files(kind, env) if base in f.parents}

    highway, soccer, synth = names("run", "highway"), names("run", "soccer-attacker"), names("synth", "highway")
    assert {"envs/highway/sim.py", "lang/interp.py", "envs/base.py", "reproduce/cells.py"} <= highway
    assert not {n for n in highway if n.startswith("envs/soccer")} and "synth/run.py" not in highway
    assert {"envs/soccer/physics.py", "envs/soccer/oracle.py", "envs/base.py"} <= soccer
    assert not {n for n in soccer if n.startswith("envs/highway")}
    assert {"synth/run.py", "synth/l1/solve.py", "synth/l2/bank.py"} <= synth
    assert "synth/l2/bank.py" in names("train", "soccer-attacker") and "synth/run.py" not in names("train")
    assert names("run") >= highway | soccer  # a cell naming no environment reads them all


@pytest.mark.slow  # a second tiny reproduction of Table 1 on a pool: 188 s of the default suite's 1,371 s
def test_cells_on_a_shared_pool_give_the_same_table(run, tmp_path):
    """One executor for the whole run (``--executor``/``--workers``): its pool runs
    every cell's episodes and recordings, synthesis grows its folds on 2 workers;
    the table is the one-process run's, number for number."""
    from dataclasses import replace

    from ldips.infra.executor import LocalExecutor

    base, _, _ = run
    log = Log(io.StringIO())
    with LocalExecutor(2) as pool:
        reproduce(replace(TINY, workers=2), tmp_path / "out", cache=tmp_path / "cache", root=ROOT, log=log,
                  only=["success_rates"], executor=pool)
        assert pool._pool is not None  # the episodes ran in the pool's processes
    assert log.computed > 0 and log.errors == 0

    def rates(path):  # noqa: ANN001, ANN202 - every success cell: its rate, interval and outcomes
        doc = json.loads(path.read_text())
        rows = doc["rows"] + [r for t in doc.get("extra_tables", []) for r in t.get("rows", [])]
        return {(r["key"], k): (c["success_rate"], c["ci95"], c["outcomes"]) for r in rows
                for k, c in r["cells"].items() if c.get("type") == "success"}

    # The header syntheses (L3 and NoDim) run into the tiny scale's 8 s of wall time: the program
    # they are cut to depends on how busy the machine is, not on the executor, so they are left
    # out here (every other cell is compared).
    cut = {(method, task.key + suffix) for method in ("L3", "nodim") for task in TASKS for suffix in ("", "_exact")}
    alone = {k: v for k, v in rates(base / "out/success_rates.json").items() if k not in cut}
    pooled = {k: v for k, v in rates(tmp_path / "out/success_rates.json").items() if k not in cut}
    assert len(alone) >= 8 and pooled == alone


def test_the_readme_section_is_the_run_s_tables(run):
    from ldips.reproduce.readme import BEGIN, END, section, updated

    base, docs, _ = run
    text = section(base / "out", strict=False)
    for name, doc in docs.items():
        assert f"### {doc['title']}" in text and f"results/{name}.md" in text
        for plot in doc["plots"]:
            assert f"](results/{plot})" in text
    # every success rate of Table 1 appears as the table renders it
    from ldips.reproduce.render import format_cell

    for r in docs["success_rates"]["rows"]:
        for c in r["cells"].values():
            if c.get("type") == "success":
                assert format_cell(c) in text
    readme = f"intro\n{BEGIN}\nold text\n{END}\nrest\n"
    assert updated(readme, base / "out", strict=False) == f"intro\n{BEGIN}\n{text}{END}\nrest\n"
    with pytest.raises(ValueError, match="no"):
        updated("a README without the block\n", base / "out")


def test_a_difference_from_the_paper_needs_a_reason(tmp_path):
    from ldips.reproduce.readme import section

    cell = {"type": "success", "success_rate": 0.5, "ci95": [0.45, 0.55], "episodes": 100, "seed": 0,
            "physics": "default", "outcomes": {"success": 50}, "paper": 0.9, "paper_id": "Table 1 · Ref · attacker"}
    doc = {"table": "success_rates", "title": "Table 1", "description": "d", "scale": "tiny", "command": "c",
           "columns": [{"key": "method", "title": "method"}, {"key": "attacker", "title": "Attacker"}],
           "rows": [{"key": "made_up", "cells": {"method": {"type": "text", "value": "Made up"},
                                                 "attacker": cell}}],
           "extra_tables": [], "code": [], "notes": [], "plots": [], "data": {}}
    (tmp_path / "success_rates.json").write_text(json.dumps(doc))
    with pytest.raises(KeyError, match="made_up"):
        section(tmp_path)
    assert "no reason recorded" in section(tmp_path, strict=False)
    doc["rows"][0]["cells"]["attacker"]["paper"] = 0.52  # within the interval: no reason needed
    (tmp_path / "success_rates.json").write_text(json.dumps(doc))
    with pytest.raises(KeyError, match="shown beside no cell"):  # ... but 17 paper numbers of Table 1 are missing
        section(tmp_path)
    assert "Made up, Attacker 50.0% (45.0–55.0) (paper 52%)" in section(tmp_path, strict=False)


def test_the_committed_readme_shows_the_committed_results():
    """README.md's Results block is what `python -m ldips.reproduce --readme` writes from results/*.json."""
    from ldips.reproduce.readme import BEGIN, END, section

    if not (ROOT / "results" / "success_rates.json").exists():
        pytest.skip("no committed results/ yet")
    if "paper_id" not in (ROOT / "results" / "success_rates.json").read_text():
        pytest.skip("results/ were written before every paper number was compared (issue 21): regenerate them "
                    "with make reproduce, then python -m ldips.reproduce --readme")
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = readme.split(BEGIN, 1)[1].split(END, 1)[0]
    assert block == "\n" + section(ROOT / "results")
