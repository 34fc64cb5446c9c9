"""The LSTM and decision-tree baselines: data preparation, training, running them as task policies."""

from __future__ import annotations

import pickle
import sys

import numpy as np
import pytest
from conftest import ROOT, SKETCHES

from ldips import api
from ldips.baselines import BaselineUnavailable, unavailable
from ldips.baselines import episodes as runner
from ldips.baselines.data import encoding_for, episode_rows, split_episodes
from ldips.data.demos import Demos
from ldips.lang.diagnostics import Diagnostics
from ldips.envs import get_task
from ldips.lang.source import SourceFile

DEMOS = ROOT / "demos"


def _load(sketch: str, csv: str):
    diags = Diagnostics()
    checked = api.load_asp(SKETCHES / sketch, diags)
    demos, _ = api.load_demos_for(checked.header, DEMOS / csv, diags)
    assert demos is not None, diags.errors
    return checked.header, demos


@pytest.fixture(scope="module")
def attacker():
    return _load("attacker.asp", "attacker.csv")


def _header(text: str):
    checked = api.check_source(SourceFile("h.asp", text), Diagnostics())
    assert checked is not None
    return checked.header


# -- data ---------------------------------------------------------------------------------------
def test_encoding_flattens_vectors_and_bools_and_appends_the_action():
    h = _header("actions A, B, C\ninput p : vec m\ninput v : num m/s\ninput ok : bool\n")
    enc = encoding_for(h)
    assert enc.labels == ("p.x", "p.y", "v", "ok")
    inputs = {"p": np.array([[1.0, 2.0], [3.0, 4.0]]), "v": np.array([5.0, 6.0]), "ok": np.array([True, False])}
    m = enc.with_start(np.array([2, 0]), inputs)
    assert m.tolist() == [[1, 2, 5, 1, 0, 0, 1], [3, 4, 6, 0, 1, 0, 0]]


def test_episode_rows_are_grouped_and_in_time_order():
    demos = Demos("d", ("A",), {}, np.zeros(6, int), np.zeros(6, int),
                  episode=np.array([3, 1, 3, 1, 3, 7]), t=np.array([0.2, 0.1, 0.0, 0.0, 0.1, 0.0]))
    assert [r.tolist() for r in episode_rows(demos)] == [[3, 1], [2, 4, 0], [5]]
    with pytest.raises(ValueError, match="episode column"):
        episode_rows(Demos("d", ("A",), {}, np.zeros(2, int), np.zeros(2, int)))


def test_split_is_a_seeded_partition_of_whole_episodes():
    train, held = split_episodes(10, 0.2, seed=3)
    assert sorted(train.tolist() + held.tolist()) == list(range(10)) and len(held) == 2
    assert [a.tolist() for a in split_episodes(10, 0.2, seed=3)] == [train.tolist(), held.tolist()]
    assert len(split_episodes(2, 0.01, 0)[1]) == 1 and len(split_episodes(2, 0.99, 0)[0]) == 1
    with pytest.raises(ValueError, match="at least 2 episodes"):
        split_episodes(1, 0.2, 0)


# -- trees --------------------------------------------------------------------------------------
needs_sklearn = pytest.mark.skipif(unavailable("tree") is not None, reason=str(unavailable("tree")))
needs_torch = pytest.mark.skipif(unavailable("lstm") is not None, reason=str(unavailable("lstm")))


@needs_sklearn
@pytest.mark.parametrize("bank_depth", [None, 2])
def test_tree_policy_decides_as_scikit_learn_predicts(attacker, bank_depth):
    from sklearn.tree import DecisionTreeClassifier

    from ldips.baselines.tree import TreeConfig, _as_tree_input, train_tree, tree_columns

    header, demos = attacker
    config = TreeConfig(max_depths=(3, None), min_leaves=(1, 5), folds=3)
    policy, report = train_tree(demos, header, bank_depth, config)
    _, raw = tree_columns(header, demos, bank_depth)
    clf = DecisionTreeClassifier(max_depth=report.max_depth, min_samples_leaf=report.min_leaf, random_state=0)
    from ldips.baselines.data import change_weights

    weights = change_weights(demos.start, demos.next)  # the changes weighted as in training
    expected = clf.fit(_as_tree_input(raw), demos.next, sample_weight=weights).predict(_as_tree_input(raw))
    got = policy(demos.start, demos.inputs)  # columns recomputed from the inputs (the evaluator for the bank)
    assert got.dtype == np.int64 and np.array_equal(got, expected)
    assert report.leaves == clf.get_n_leaves() and len(report.grid) == 4 and report.folds == 3
    assert 0.0 <= report.heldout.accuracy <= 1.0 and report.training.rows == demos.n
    again = pickle.loads(pickle.dumps(policy))
    assert np.array_equal(again(demos.start, demos.inputs), got)
    assert "if " in policy.describe()


@needs_sklearn
def test_the_feature_bank_tree_finds_the_kick_rule_the_raw_tree_does_not():
    from ldips.baselines.tree import TreeConfig, train_tree

    header, demos = _load("kick_header.asp", "kick.csv")
    _, test = _load("kick_header.asp", "kick_test.csv")
    config = TreeConfig(max_depths=(2, 3, 4, 6, None), min_leaves=(1, 5))
    scores = {}
    for depth in (None, 2):
        policy, report = train_tree(demos, header, depth, config)
        scores[depth] = float(np.mean(policy(test.start, test.inputs) == test.next))
        if depth is not None:
            assert any("dist(" in u or "norm(" in u for u in report.used)
    assert scores[2] >= 0.97  # the rule is `dist(p_r, p_b) < 0.2 && norm(v_r - v_b) < 0.5` and `norm(v_b) > 1`
    assert scores[2] > scores[None] + 0.02


@needs_sklearn
def test_tree_training_is_deterministic(attacker):
    from ldips.baselines.tree import TreeConfig, train_tree

    header, demos = attacker
    config = TreeConfig(max_depths=(4,), min_leaves=(2,), folds=2, seed=5)
    a, ra = train_tree(demos, header, None, config)
    b, rb = train_tree(demos, header, None, config)
    assert np.array_equal(a.threshold, b.threshold) and np.array_equal(a.feature, b.feature)
    assert ra.heldout == rb.heldout


# -- LSTM ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def lstm(attacker):
    if unavailable("lstm") is not None:
        pytest.skip(str(unavailable("lstm")))
    from ldips.baselines.lstm import LSTMConfig, train_lstm

    header, demos = attacker
    small = demos.subset(demos.episode < 5)
    config = LSTMConfig(hidden=8, max_epochs=4, patience=2, batch_episodes=2, seed=1)
    policy, report = train_lstm(small, header, config)
    return header, small, config, policy, report


@needs_torch
def test_lstm_training_is_seeded_and_deterministic(lstm):
    from ldips.baselines.lstm import train_lstm

    header, small, config, policy, report = lstm
    again, report2 = train_lstm(small, header, config)
    for name in ("w_ih", "w_hh", "b", "w_out", "b_out"):
        assert np.array_equal(getattr(policy.weights, name), getattr(again.weights, name)), name
    assert report.curve == report2.curve and report.heldout == report2.heldout
    assert report.heldout_episodes and set(report.heldout_episodes) <= set(range(5))
    assert 1 <= report.best_epoch <= report.epochs_run <= config.max_epochs
    assert report.columns == ("p_r.x", "p_r.y", "v_r.x", "v_r.y", "h_r.x", "h_r.y", "p_b.x", "p_b.y",
                              "v_b.x", "v_b.y", "p_g.x", "p_g.y")


@needs_torch
def test_numpy_inference_is_the_torch_network(lstm):
    import torch

    from ldips.baselines.lstm import encoded_episodes

    _, small, _, policy, _ = lstm
    w = policy.weights
    net = torch.nn.LSTM(w.w_ih.shape[1], w.hidden, batch_first=True)
    out = torch.nn.Linear(w.hidden, w.w_out.shape[0])
    with torch.no_grad():
        net.weight_ih_l0.copy_(torch.from_numpy(w.w_ih))
        net.weight_hh_l0.copy_(torch.from_numpy(w.w_hh))
        net.bias_ih_l0.copy_(torch.from_numpy(w.b))
        net.bias_hh_l0.zero_()
        out.weight.copy_(torch.from_numpy(w.w_out))
        out.bias.copy_(torch.from_numpy(w.b_out))
        for x in encoded_episodes(policy, small):
            ours = policy.sequence_logits(x)
            theirs = out(net(torch.from_numpy(x)[None])[0])[0].numpy()
            np.testing.assert_allclose(ours, theirs, atol=2e-5)


@needs_torch
def test_lstm_memory_is_kept_per_episode(lstm):
    """A lock-step batch whose episodes end at different times decides as each episode alone."""
    _, small, _, policy, _ = lstm
    eps = episode_rows(small)
    alone = []
    for rows in eps:
        policy.reset(1)
        alone.append([int(policy(small.start[[r]], {k: v[[r]] for k, v in small.inputs.items()}, np.array([0]))[0])
                      for r in rows])
    policy.reset(len(eps))
    together: list[list[int]] = [[] for _ in eps]
    for step in range(max(len(r) for r in eps)):
        alive = np.array([i for i, r in enumerate(eps) if step < len(r)])
        rows = np.array([eps[i][step] for i in alive])
        chosen = policy(small.start[rows], {k: v[rows] for k, v in small.inputs.items()}, alive)
        for i, a in zip(alive, chosen):
            together[i].append(int(a))
    assert together == alone
    assert np.abs(policy._h).max() > 0  # the state did carry something from step to step


@needs_torch
def test_lstm_says_it_needs_the_protocol(lstm):
    _, small, _, policy, _ = lstm
    fresh = pickle.loads(pickle.dumps(policy))
    fresh._h = None
    with pytest.raises(ValueError, match="StatefulPolicy"):
        fresh(small.start[:2], {k: v[:2] for k, v in small.inputs.items()})
    policy.reset(2)
    with pytest.raises(ValueError, match="one id per row"):
        policy(small.start[:2], {k: v[:2] for k, v in small.inputs.items()}, np.array([0]))


class _Remembering:
    """A stateless program seen through the stateful protocol (and a record that it was used so)."""

    def __init__(self, policy) -> None:
        self.policy = policy
        self.resets = 0

    def reset(self, episodes: int) -> None:
        self.resets += 1
        self.batch = episodes

    def __call__(self, start, inputs, alive=None):
        assert alive is not None and len(alive) == len(start) and np.all(alive < self.batch)
        return self.policy(start, inputs)


@pytest.mark.parametrize("env, program, episodes", [
    ("soccer-attacker", "attacker_ref.asp", 8),
    ("soccer-deflector", "deflector_ref.asp", 8),
    ("highway", "passer_ref.asp", 2),
])
def test_a_stateful_policy_runs_as_the_task_runner_runs_programs(env, program, episodes):
    task = get_task(env)
    program_policy = api.policy_for_task(str(SKETCHES / program), task)
    direct = task.run(program_policy, episodes, task.standard_seed)
    wrapped = _Remembering(program_policy)
    through = runner.run(task, wrapped, episodes, task.standard_seed)
    assert dict(through.outcomes) == dict(direct.outcomes) and through.episodes == episodes
    assert wrapped.resets >= 1


@needs_torch
def test_a_trained_lstm_plays_the_task(lstm):
    _, _, _, policy, _ = lstm
    task = get_task("soccer-attacker")
    result = runner.run(task, pickle.loads(pickle.dumps(policy)), 3, task.standard_seed)
    assert result.episodes == 3 and sum(result.outcomes.values()) == 3
    again = runner.run(task, policy, 3, task.standard_seed)
    assert dict(again.outcomes) == dict(result.outcomes)


def test_a_policy_for_other_actions_is_refused():
    class Other:
        actions = ("A", "B")

        def __call__(self, start, inputs):
            return np.zeros(len(start), dtype=np.int64)

    with pytest.raises(ValueError, match="decides among A, B"):
        runner.run(get_task("soccer-attacker"), Other(), 1, 0)


def test_missing_libraries_are_named_with_the_extra(monkeypatch, attacker):
    monkeypatch.setitem(sys.modules, "torch", None)
    monkeypatch.setitem(sys.modules, "sklearn", None)
    assert unavailable("lstm") == "torch==2.13.0 not installed (pip install 'ldips[baselines]')"
    assert "scikit-learn" in unavailable("tree")
    from ldips.baselines.lstm import train_lstm
    from ldips.baselines.tree import train_tree

    header, demos = attacker
    with pytest.raises(BaselineUnavailable, match="lstm baseline needs torch"):
        train_lstm(demos, header)
    with pytest.raises(BaselineUnavailable, match="tree baseline needs scikit-learn"):
        train_tree(demos, header)


# -- training with the changes in view ------------------------------------------------------------
def test_change_weights_balance_the_changes_and_transitions_count_alike():
    from ldips.baselines.data import accuracy, change_weights

    start = np.array([0, 0, 0, 0, 0, 0, 0, 0, 1, 1])
    nxt = np.array([0, 0, 0, 0, 0, 0, 0, 1, 1, 0])  # 2 changes (0->1, 1->0) among 10 rows
    w = change_weights(start, nxt)
    assert w.tolist() == [1.0] * 7 + [4.0, 1.0, 4.0]  # the changes weigh 8, as the stays do
    assert change_weights(start, start).tolist() == [1.0] * 10  # no change: all alike
    assert change_weights(np.zeros(200, int), np.r_[1, np.zeros(199, int)])[0] == 100.0  # capped
    never = accuracy(start.copy(), start, nxt)  # "keep doing the same": right on 8 of 10 rows
    assert never.accuracy == 0.8 and never.change_recall == 0.0
    assert never.transition_balanced == pytest.approx((1 + 0 + 1 + 0) / 4)  # 0->0, 0->1, 1->1, 1->0
    assert accuracy(nxt.copy(), start, nxt).transition_balanced == 1.0


@needs_sklearn
def test_a_tree_fitted_with_the_changes_weighted_switches_where_the_plain_one_copies_the_action():
    """The raw-input attacker tree: selected on balanced accuracy without weights it copied the
    current action and never left Goto (0.4% of episodes won)."""
    from ldips.baselines.tree import TreeConfig, train_tree

    header, demos = _load("attacker.asp", "attacker_exact.csv")
    grid = dict(max_depths=(2, 4, 8), min_leaves=(1, 10), folds=3)
    plain, plain_report = train_tree(demos, header, None, TreeConfig(**grid, change_weight=False, select="balanced"))
    weighted, report = train_tree(demos, header, None, TreeConfig(**grid))
    assert report.heldout.change_recall > plain_report.heldout.change_recall + 0.2
    assert report.training.change_recall > plain_report.training.change_recall


@needs_torch
def test_an_lstm_trained_with_the_changes_weighted_predicts_them():
    from ldips.baselines.lstm import LSTMConfig, train_lstm

    header, demos = _load("deflector.asp", "deflector_exact.csv")
    base = dict(hidden=16, max_epochs=12, patience=12, seed=0)
    _, plain = train_lstm(demos, header, LSTMConfig(**base, change_weight=False, select="loss"))
    _, weighted = train_lstm(demos, header, LSTMConfig(**base, search=((8, 3e-3),)))
    assert weighted.training.change_recall > plain.training.change_recall + 0.2
    assert len(weighted.tried) == 2 and weighted.hidden in (16, 8)
    assert all("heldout_transition_balanced" in t for t in weighted.tried)
