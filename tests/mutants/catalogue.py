"""The planted bugs that ``run.py`` applies one at a time.

Each :class:`Mutant` is a few exact text edits (``old`` must occur exactly
``count`` times, or the mutant is reported STALE: the code it targets was
rewritten, so update the edit to plant the same bug in the new code). An
edit with ``old=None`` deletes the file. ``tests`` are the test files run
with it planted (``run.py --all`` runs the whole default suite instead).

Three kinds: bugs in the sources (the known ways a test suite failed to
catch one), bugs in the test data (a golden file lost), and behaviour changes
planted in both a reference program and its numpy twin, so that only the
pinned simulation outcomes can notice.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Edit:
    path: str
    old: str | None  # None: delete the file
    new: str | None = None
    count: int = 1


@dataclass(frozen=True)
class Mutant:
    id: str
    why: str
    edits: tuple[Edit, ...]
    tests: tuple[str, ...]
    #: Behaviour-preserving on every problem the tests use (checked by hand and
    #: said in ``why``): reported, expected to survive, not a failure.
    equivalent: bool = False


SYNTH_TESTS = ("tests/synth/test_solve.py", "tests/synth/test_synth.py", "tests/synth/test_golden_synth.py", "tests/repair/test_repair.py",
               "tests/data/test_pips.py", "tests/cli/test_cli_tasks.py")
EVAL_TESTS = ("tests/lang/test_interp.py", "tests/synth/test_synth.py", "tests/synth/test_golden_synth.py", "tests/repair/test_repair.py",
              "tests/envs/test_soccer.py", "tests/envs/test_highway.py", "tests/data/test_pips.py")

MUTANTS: tuple[Mutant, ...] = (
    # -- a mutant that once survived ---------------------------------------------------------
    Mutant("shortest-decimal-endpoints",
           "shortest_decimal accepts lo <= value <= hi (returns an endpoint: a training value)",
           (Edit("ldips/synth/l1/solve.py", "        if lo < value < hi:\n            return value\n",
                 "        if lo <= value <= hi:\n            return value\n"),),
           SYNTH_TESTS),
    # -- once caught by one test only ------------------------------------------------------
    Mutant("sig-pruning-keeps-duplicates",
           "signature pruning keeps features whose values were seen (depth >= 2)",
           (Edit("ldips/synth/l2/bank.py", "            if sig in self.sigs:\n                return False\n",
                 "            if sig in self.sigs:\n                pass\n"),),
           SYNTH_TESTS),
    Mutant("nan-guards-removed-alike",
           "comparisons with a NaN/infinite side no longer forced false, alike in the evaluator and in "
           "synthesis's own evaluation of a threshold atom (the solver's and the predicate search's) "
           "(the single-state evaluator, the old twin, was deleted in c8c3474)",
           (Edit("ldips/lang/interp.py", "    return ok & r\n", "    return r\n"),
            Edit("ldips/synth/l1/solve.py", "        return r & np.isfinite(v)\n", "        return r\n"),
            Edit("ldips/synth/l3/predicates.py", "        return r & np.isfinite(col)\n", "        return r\n")),
           EVAL_TESTS),
    # (best_single_cuts was replaced by SortedColumns.foil; the cut rule of every single-cut
    # search is now one function, cuts.allowed_cuts: the first bug is planted there, for all of them)
    Mutant("best-single-cuts-no-full-prefix",
           "cuts.allowed_cuts: a cut may not include the last finite value (<= became <), in every single-cut search",
           (Edit("ldips/synth/l1/cuts.py", "    return ok & (np.arange(n + 1)[None, :] <= finite[:, None])\n",
                 "    return ok & (np.arange(n + 1)[None, :] < finite[:, None])\n"),),
           SYNTH_TESTS),
    Mutant("best-single-cuts-inc-off-by-one",
           "SortedColumns.foil: the last included value read one position too far",
           (Edit("ldips/synth/l1/cuts.py", "order[r, np.maximum(idx - 1, 0)]", "order[r, np.minimum(idx, rows - 1)]"),),
           SYNTH_TESTS),
    # -- once tested by tests that could not fail -------------------------------------------------------
    Mutant("dim-pruning-ignored",
           "--no-dim-pruning has no effect (the enumerator always prunes by dimension)",
           (Edit("ldips/synth/l2/bank.py", "        self.dim_pruning = dim_pruning\n", "        self.dim_pruning = dim_pruning = True\n"),),
           SYNTH_TESTS),
    Mutant("golden-check-missing",
           "a golden diagnostics file is lost (tests/golden/holes.txt)",
           (Edit("tests/golden/holes.txt", None),),
           ("tests/lang/test_golden.py",)),
    Mutant("golden-synth-missing",
           "a golden program is lost (tests/golden/synth/kick.asp)",
           (Edit("tests/golden/synth/kick.asp", None),),
           ("tests/synth/test_golden_synth.py",)),
    Mutant("check-exits-early",
           "`ldips check` exits 2 before checking anything (imports nothing heavy either)",
           (Edit("ldips/cli.py", "    out = _out(fmt, max_errors)\n    src, csv = out.read(file, demos)\n",
                 "    raise _Exit(EXIT_USAGE)\n    out = _out(fmt, max_errors)\n    src, csv = out.read(file, demos)\n"),),
           ("tests/infra/test_startup.py", "tests/cli/test_cli.py")),
    Mutant("cli-imports-z3",
           "the CLI imports z3 at start-up",
           (Edit("ldips/cli.py", "import click\n", "import click\nimport z3  # noqa: F401\n"),),
           ("tests/infra/test_startup.py", "tests/cli/test_cli.py")),
    # -- once under bands too wide ---------------------------------------------------------------------
    Mutant("highway-rear-gap-weakened-alike",
           "passer reference pulls out with 0 m / 0.5 s to the car behind (asp and numpy twin alike)",
           (Edit("sketches/passer_ref.asp", "      && gap_adj_rear > 10\n", "      && gap_adj_rear > 0\n"),
            Edit("sketches/passer_ref.asp", "gap_adj_rear / (v_adj_rear - v_ego) > 2.5", "gap_adj_rear / (v_adj_rear - v_ego) > 0.5"),
            Edit("ldips/envs/highway/policies.py", "rear_ok = (gar > 10) & ((var < v) | (_ratio(gar, var - v) > 2.5))",
                 "rear_ok = (gar > 0) & ((var < v) | (_ratio(gar, var - v) > 0.5))")),
           ("tests/envs/test_highway.py", "tests/cli/test_cli_tasks.py")),
    Mutant("highway-no-front-gap-alike",
           "passer reference ignores the passing lane ahead (asp and numpy twin alike)",
           (Edit("sketches/passer_ref.asp",
                 "\n      && gap_adj_front > 15\n      && (v_adj_front - v_ego > 1 || gap_adj_front / (v_ego - v_adj_front) > 4)", ""),
            Edit("ldips/envs/highway/policies.py", "(lead & rear_ok & front_ok, PASS)", "(lead & rear_ok, PASS)")),
           ("tests/envs/test_highway.py", "tests/cli/test_cli_tasks.py")),
    Mutant("highway-problem-index-shift",
           "runner plumbing: highway episode i runs (and records) problem i + 1",
           (Edit("ldips/envs/highway/task.py", "seeds = [problem_seed(job.seed, i) for i in range(lo, hi)]",
                 "seeds = [problem_seed(job.seed, i + 1) for i in range(lo, hi)]"),),
           ("tests/envs/test_highway.py", "tests/cli/test_cli_tasks.py")),
    Mutant("soccer-problem-seed-shift",
           "runner plumbing: a soccer run simulated as one batch (one worker, a small run) uses the "
           "problems of seed + 1",
           (Edit("ldips/envs/soccer/task.py", "problems = _problem_set(self, job.episodes, job.seed).take(slice(lo, hi))",
                 "problems = _problem_set(self, job.episodes, job.seed + (hi - lo == job.episodes)).take(slice(lo, hi))"),),
           ("tests/envs/test_soccer.py", "tests/cli/test_cli_tasks.py")),
    Mutant("attacker-kick-entry-alike",
           "attacker reference enters Kick at 0.24 m, not 0.3 m (asp and numpy twin alike)",
           (Edit("sketches/attacker_ref.asp", "(dist(p_r, p_b) < 0.3 &&", "(dist(p_r, p_b) < 0.24 &&"),
            Edit("ldips/envs/soccer/task.py", "kick_enter_m: float = 0.3\n", "kick_enter_m: float = 0.24\n")),
           ("tests/envs/test_soccer.py", "tests/cli/test_cli_tasks.py")),
    Mutant("attacker-kick-keep-alike",
           "attacker reference stays in Kick within 0.36 m, not 0.45 m (asp and numpy twin alike)",
           (Edit("sketches/attacker_ref.asp", "dist(p_r, p_b) < 0.45)", "dist(p_r, p_b) < 0.36)"),
            Edit("ldips/envs/soccer/task.py", "kick_keep_m: float = 0.45\n", "kick_keep_m: float = 0.36\n")),
           ("tests/envs/test_soccer.py", "tests/cli/test_cli_tasks.py")),
    Mutant("attacker-intercept-asp-only",
           "attacker_ref.asp intercepts from 0.64 m/s (the .asp file alone)",
           (Edit("sketches/attacker_ref.asp", "elif norm(v_b) > 0.8: Inter", "elif norm(v_b) > 0.64: Inter"),),
           ("tests/envs/test_soccer.py", "tests/cli/test_cli_tasks.py")),
    Mutant("deflector-kick-distance-alike",
           "deflector reference kicks from 0.48 m, not 0.6 m (asp and numpy twin alike)",
           (Edit("sketches/deflector_ref.asp", "dist(p_r, p_b) < 0.6 &&", "dist(p_r, p_b) < 0.48 &&"),
            Edit("ldips/envs/soccer/task.py", "kick_m: float = 0.6\n", "kick_m: float = 0.48\n")),
           ("tests/envs/test_soccer.py", "tests/cli/test_cli_tasks.py")),
    Mutant("deflector-moving-threshold-alike",
           "deflector reference calls the ball moving above 0.24 m/s, not 0.3 (asp and twin alike). "
           "Equivalent: the same outcomes and goal times on all 4,800 standard problems, the same "
           "decisions on 200 recorded ones (a released ball never rolls that slowly before the end)",
           (Edit("sketches/deflector_ref.asp", "norm(v_b) > 0.3", "norm(v_b) > 0.24", count=2),
            Edit("ldips/envs/soccer/task.py", "moving_mps: float = 0.3\n", "moving_mps: float = 0.24\n")),
           ("tests/envs/test_soccer.py", "tests/cli/test_cli_tasks.py"), equivalent=True),
    # -- once under loose checks ------------------------------------------------------------------------
    Mutant("l3-drops-rare-transitions",
           "L3 writes branches only for transitions seen more than 5 times",
           (Edit("ldips/synth/l3/policies.py", "if f != stay and counts[f] > 0]", "if f != stay and counts[f] > 5]"),),
           SYNTH_TESTS + ("tests/synth/test_synth_scale.py",)),  # where the rare-transition tests now live
    # -- issue 19: realistic bugs that passed the whole suite ------------------------------------------------
    Mutant("dim-is-even-ignores-mass",
           "Dim.is_even ignores the mass exponent (`ldips check` accepts sqrt(m_kg) > 1 with m_kg : num kg)",
           (Edit("ldips/lang/dims.py", "return self.length % 2 == 0 and self.time % 2 == 0 and self.mass % 2 == 0",
                 "return self.length % 2 == 0 and self.time % 2 == 0"),),
           ("tests/lang/test_dims.py", "tests/lang/test_check_cases.py")),
    Mutant("cv-trains-on-held-out-fold",
           "episode-wise cross-validation grows each fold's paths on every row of the branch, its own fold's too "
           "(a leak that only makes the cross-validated figures look better)",
           (Edit("ldips/synth/l3/predicates.py", "jobs = [GrowJob(branch & (fold != f), y, weights(cfg),",
                 "jobs = [GrowJob(branch, y, weights(cfg),"),),
           ("tests/synth/test_synth_scale.py", "tests/synth/test_synth.py")),
    Mutant("borrow-from-equal-counts",
           "a transition borrows from a donor with as many examples as its own (two modes swap their conditions)",
           (Edit("ldips/synth/l3/policies.py", "int(((nxt2 == b2.action) & b2.rows).sum()) <= rows_mine",
                 "int(((nxt2 == b2.action) & b2.rows).sum()) < rows_mine"),),
           ("tests/synth/test_synth_scale.py",)),
    Mutant("repair-open-interval-wrong-side",
           "repair aims a threshold whose interval is open on one side on the wrong side of its edge (and falls "
           "back to the solver's value: d < 1 on rows all A with d in [0.5, 5] becomes d < 6)",
           (Edit("ldips/repair/fit.py", "        toward = 1.0 if math.isfinite(lo) else -1.0\n",
                 "        toward = -1.0 if math.isfinite(lo) else 1.0\n"),),
           ("tests/repair/test_repair.py", "tests/repair/test_repair_properties.py")),
    Mutant("action-order-swapped-translation",
           "a program whose `actions` line orders the task's actions differently runs with the two code "
           "translations swapped (invisible for a swap of two actions, not for a cycle of three)",
           (Edit("ldips/lang/interp.py", "inputs, to_prog[np.asarray(start, dtype=np.int64)])\n        return to_task[codes]",
                 "inputs, to_task[np.asarray(start, dtype=np.int64)])\n        return to_prog[codes]"),),
           ("tests/lang/test_interp.py", "tests/envs/test_action_order.py", "tests/envs/test_soccer.py")),
    Mutant("table3-rows-count-the-header",
           "Table 3's bundled-rows count includes the CSV header line (1,561 -> 1,562 examples for LDIPS-L3)",
           (Edit("ldips/reproduce/tables.py", "return sum(1 for line in f if line.strip()) - 1",
                 "return sum(1 for line in f if line.strip())"),),
           ("tests/reproduce/test_reproduce.py",)),
    Mutant("layer-times-not-shared",
           "Budget.absorb adds the workers' own per-layer times without taking them from the layer open "
           "(in parallel the layers add up to more than the wall time)",
           (Edit("ldips/synth/budget.py", "                    self.seconds[here] = self.seconds.get(here, 0.0) - moved\n", ""),),
           ("tests/synth/test_synth_parallel.py",)),
    Mutant("holdout-whole-table",
           "--holdout-episodes may hold out every episode (k > n instead of k >= n), leaving nothing to train on",
           (Edit("ldips/data/demos.py", "if k >= len(ids):", "if k > len(ids):"),),
           ("tests/data/test_csv_details.py",)),
    Mutant("raw-rows-count-lines-not-rows",
           "the rows kept for --predictions are numbered one line per row, so a quoted cell spanning lines "
           "shifts every later row onto its neighbour's text",
           (Edit("ldips/data/demos.py", "            yield line, tuple(r)\n            line = reader.line_num + 1\n",
                 "            yield line, tuple(r)\n            line += 1\n"),),
           ("tests/data/test_csv_details.py",)),
    Mutant("transition-report-placed-by-position",
           "an L3 transition's report names the program branch by its place among the reports, not where the "
           "simplified program holds its condition (after a branch is dropped or merged, --report points at "
           "another branch or none)",
           (Edit("ldips/synth/report.py", "        return self.branch\n", "        return self.index\n"),),
           ("tests/synth/test_generalize.py", "tests/synth/test_synth_scale.py")),
    Mutant("simplify-leading-start-tests-only",
           "the simplification sees only the start tests leading a condition: `start == A && (d < 2 && "
           "start != C)` keeps its redundant inner test, and a mode's `(start == A && ok) && P` cannot lose "
           "its start test",
           (Edit("ldips/synth/l3/simplify.py", "    if all(_starts_of(p, actions) is None for p in parts):\n",
                 "    if True:\n"),),
           ("tests/synth/test_generalize.py", "tests/synth/test_synth_scale.py")),
)
