"""The LSTM baseline: a recurrent network trained on the demonstrations, run per episode.

Stage: baselines. Takes :class:`~ldips.data.demos.Demos` with ``episode`` (and
``t``) columns, the :class:`~ldips.lang.checker.Header` they were read against,
and an :class:`LSTMConfig`.
Returns: :class:`LSTMPolicy` — a ``StatefulPolicy`` (``reset(episodes)``,
``policy(start, inputs, alive)``) that keeps one hidden state per running
episode — and an :class:`LSTMReport` (held-out accuracy, epochs, curve).

Model (``docs/baselines.md``): at every decision the input is the task's
inputs flattened (vectors as components, booleans 0/1), standardised with
the training rows' mean and standard deviation, followed by the current
action one-hot; one LSTM layer, then a linear layer to one logit per
action; the next action is the arg-max. Trained with Adam on the
cross-entropy of the demonstrated next action over whole episodes (padded
mini-batches of episodes, teacher forcing: the demonstrated current action
is the input), early-stopped on the loss of held-out episodes; then, with
``refit``, trained again from the same seed on every episode for the
number of epochs that was best (so the final model has seen all the data
LDIPS sees).

Training uses PyTorch on the CPU, seeded, with deterministic algorithms and
a fixed thread count, so the same demonstrations and seed give the same
weights bit for bit. Running the policy needs only numpy (the same float32
arithmetic), so simulator workers neither import torch nor fork it.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np

from ldips.baselines import require
from ldips.baselines.data import (Accuracy, Encoding, accuracy, change_weights, check_demos, encoding_for, episode_rows,
                                  one_hot, split_episodes)
from ldips.lang.header import Header
from ldips.data.demos import Demos

#: A column whose training spread is below this is not scaled (it would blow up noise).
_MIN_SCALE = 1e-6


@dataclass(frozen=True)
class LSTMConfig:
    hidden: int = 64
    max_epochs: int = 300
    patience: int = 30  # epochs without a better held-out loss before stopping
    learning_rate: float = 3e-3
    batch_episodes: int = 16  # episodes per mini-batch
    holdout: float = 0.2  # share of the episodes held out for early stopping
    refit: bool = True
    grad_clip: float = 1.0
    seed: int = 0
    threads: int = 1  # torch intra-op threads while training
    #: weight the rows where the demonstrator switched action so that they count as much, in
    #: total, as the rows where it kept its action (``ldips.baselines.data.change_weights``)
    change_weight: bool = True
    #: what early stopping and the search keep: "transitions" (the held-out transition-balanced
    #: accuracy, ties to the lower held-out loss) or "loss" (the held-out loss alone)
    select: str = "transitions"
    #: other (hidden, learning rate) pairs tried besides ``(hidden, learning_rate)``; the best
    #: by the held-out score is refitted
    search: tuple[tuple[int, float], ...] = ()


@dataclass(frozen=True)
class LSTMReport:
    """What training did and how well the model predicts held-out episodes."""

    config: LSTMConfig
    columns: tuple[str, ...]
    episodes: int
    rows: int
    heldout_episodes: tuple[int, ...]  # episode numbers (the CSV's) held out for early stopping
    best_epoch: int
    epochs_run: int
    heldout: Accuracy  # of the early-stopped model, on the held-out episodes
    training: Accuracy  # of the final model, on every demonstration row
    curve: tuple[tuple[int, float, float], ...]  # (epoch, training loss, held-out loss) of the chosen one
    parameters: int
    seconds: float
    torch_version: str
    hidden: int = 0  # chosen
    learning_rate: float = 0.0  # chosen
    #: every (hidden, learning rate) tried: its best epoch and held-out score
    tried: tuple[dict[str, float | int], ...] = ()

    def as_json(self) -> dict[str, object]:
        return {
            "config": asdict(self.config), "columns": list(self.columns), "episodes": self.episodes,
            "rows": self.rows, "heldout_episodes": list(self.heldout_episodes), "best_epoch": self.best_epoch,
            "epochs_run": self.epochs_run, "heldout": self.heldout.as_json(), "training": self.training.as_json(),
            "curve": [list(c) for c in self.curve], "parameters": self.parameters, "seconds": self.seconds,
            "torch_version": self.torch_version, "hidden": self.hidden, "learning_rate": self.learning_rate,
            "tried": [dict(t) for t in self.tried],
        }


@dataclass(frozen=True, eq=False)
class LSTMWeights:
    """The trained network as float32 arrays (torch's gate order: input, forget, cell, output)."""

    w_ih: np.ndarray  # (4H, width)
    w_hh: np.ndarray  # (4H, H)
    b: np.ndarray  # (4H,) = b_ih + b_hh
    w_out: np.ndarray  # (A, H)
    b_out: np.ndarray  # (A,)

    @property
    def hidden(self) -> int:
        return int(self.w_hh.shape[1])


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * x))  # no overflow for large |x|


_BLAS: list = []


def _one_blas_thread():  # noqa: ANN202 - a context manager
    """Run the step's small matrix products on one BLAS thread.

    A (episodes x 64) @ (64 x 256) product is big enough for OpenBLAS to wake
    its threads, and in simulator workers on a busy machine those threads cost
    50x the product itself. threadpoolctl comes with scikit-learn; without it
    the products run as numpy decides.
    """
    if not _BLAS:
        try:
            from threadpoolctl import ThreadpoolController

            _BLAS.append(ThreadpoolController())
        except ImportError:
            _BLAS.append(None)
    if _BLAS[0] is None:
        import contextlib

        return contextlib.nullcontext()
    return _BLAS[0].limit(limits=1, user_api="blas")


class LSTMPolicy:
    """A trained LSTM as a task policy with one hidden state per running episode.

    ``reset(episodes)`` starts a batch (forgets everything);
    ``policy(start, inputs, alive)`` decides for the episodes ``alive``
    (ascending batch-local ids; row i of ``start``/``inputs`` is episode
    ``alive[i]``) and advances only their states. Picklable.
    """

    __slots__ = ("encoding", "mean", "scale", "weights", "_h", "_c", "_w_ih_t", "_w_hh_t", "_w_out_t")

    def __init__(self, encoding: Encoding, mean: np.ndarray, scale: np.ndarray, weights: LSTMWeights) -> None:
        self.encoding = encoding
        self.mean = mean.astype(np.float32)
        self.scale = scale.astype(np.float32)
        self.weights = weights
        self._h: np.ndarray | None = None
        self._c: np.ndarray | None = None
        # transposed once, contiguous: the products of every step read them row by row
        self._w_ih_t = np.ascontiguousarray(weights.w_ih.T)
        self._w_hh_t = np.ascontiguousarray(weights.w_hh.T)
        self._w_out_t = np.ascontiguousarray(weights.w_out.T)

    @property
    def actions(self) -> tuple[str, ...]:
        return self.encoding.actions

    def __getstate__(self) -> dict[str, object]:
        return {k: getattr(self, k) for k in self.__slots__}

    def __setstate__(self, state: dict[str, object]) -> None:
        for k, v in state.items():
            object.__setattr__(self, k, v)

    def reset(self, episodes: int) -> None:
        h = self.weights.hidden
        self._h = np.zeros((episodes, h), dtype=np.float32)
        self._c = np.zeros((episodes, h), dtype=np.float32)

    def features(self, start: np.ndarray, inputs: Mapping[str, np.ndarray]) -> np.ndarray:
        """The network's input rows, float32 (n, width)."""
        raw = (self.encoding.inputs_matrix(inputs) - self.mean) / self.scale
        raw = np.nan_to_num(raw, nan=0.0, posinf=1e6, neginf=-1e6)
        return np.hstack([raw, one_hot(start, len(self.encoding.actions))]).astype(np.float32)

    def step(self, x: np.ndarray, h: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One LSTM step for rows ``x`` from states (h, c): (logits, h', c')."""
        with _one_blas_thread():
            gates = x @ self._w_ih_t + h @ self._w_hh_t + self.weights.b
            i, f, g, o = np.split(gates, 4, axis=1)
            c2 = _sigmoid(f) * c + _sigmoid(i) * np.tanh(g)
            h2 = _sigmoid(o) * np.tanh(c2)
            return h2 @ self._w_out_t + self.weights.b_out, h2, c2

    def __call__(self, start: np.ndarray, inputs: Mapping[str, np.ndarray], alive: np.ndarray | None = None) -> np.ndarray:
        if self._h is None or self._c is None or alive is None:
            raise ValueError("LSTMPolicy keeps per-episode memory: the runner must call reset(episodes) "
                             "and pass alive (the StatefulPolicy protocol)")
        alive = np.asarray(alive, dtype=np.int64)
        if alive.shape != (len(start),):
            raise ValueError(f"alive has shape {alive.shape}; expected ({len(start)},), one id per row")
        logits, h, c = self.step(self.features(start, inputs), self._h[alive], self._c[alive])
        self._h[alive], self._c[alive] = h, c
        return np.argmax(logits, axis=1).astype(np.int64)

    def sequence_logits(self, x: np.ndarray) -> np.ndarray:
        """Logits (T, A) of one episode's input rows ``x`` (T, width), from a zero state."""
        h = np.zeros((1, self.weights.hidden), dtype=np.float32)
        c = np.zeros_like(h)
        out = []
        for row in x.astype(np.float32):
            logits, h, c = self.step(row[None, :], h, c)
            out.append(logits[0])
        return np.array(out)


# -- training ------------------------------------------------------------------------------
def train_lstm(demos: Demos, header: Header, config: LSTMConfig = LSTMConfig()) -> tuple[LSTMPolicy, LSTMReport]:
    """Train on ``demos`` (read against ``header``); see the module docstring."""
    require("lstm")
    import torch

    if config.select not in ("transitions", "loss"):
        raise ValueError(f"LSTMConfig.select must be 'transitions' or 'loss', not {config.select!r}")
    t0 = time.perf_counter()
    check_demos(demos, header)
    enc = encoding_for(header)
    episodes = episode_rows(demos)
    train_ids, held_ids = split_episodes(len(episodes), config.holdout, config.seed)
    raw = enc.inputs_matrix(demos.inputs)
    start, nxt = demos.start.astype(np.int64), demos.next.astype(np.int64)
    train_rows = np.concatenate([episodes[i] for i in train_ids])
    weight = np.ones(demos.n)
    if config.change_weight:
        w = change_weights(start[train_rows], nxt[train_rows])
        ratio = float(w.max())  # the weight of a change row on the training episodes
        weight = np.where(nxt != start, ratio, 1.0)

    threads, deterministic = torch.get_num_threads(), torch.are_deterministic_algorithms_enabled()
    torch.set_num_threads(config.threads)
    torch.use_deterministic_algorithms(True)
    try:
        mean, scale = _normalisation(raw[train_rows])
        seqs = _sequences(torch, raw, start, nxt, weight, episodes, mean, scale, len(enc.actions))
        held_rows = np.concatenate([episodes[i] for i in held_ids])
        held = ([seqs[i] for i in held_ids], start[held_rows], nxt[held_rows])
        tried, best = [], None
        for hidden, lr in ((config.hidden, config.learning_rate), *config.search):
            cfg = replace(config, hidden=hidden, learning_rate=lr)
            net, curve, best_epoch, key = _fit(torch, [seqs[i] for i in train_ids], held, config.max_epochs, cfg,
                                               len(enc.actions))
            heldout = accuracy(_predict(torch, net, held[0]), held[1], held[2])
            tried.append({"hidden": hidden, "learning_rate": lr, "best_epoch": best_epoch, "epochs_run": len(curve),
                          "heldout_transition_balanced": heldout.transition_balanced,
                          "heldout_loss": float(curve[best_epoch - 1][2]) if curve else float("nan")})
            if best is None or key > best[0]:
                best = (key, cfg, net, curve, best_epoch, heldout)
        assert best is not None
        _, chosen, net, curve, best_epoch, heldout = best
        if config.refit:
            mean, scale = _normalisation(raw)
            if config.change_weight:
                weight = change_weights(start, nxt)
            seqs = _sequences(torch, raw, start, nxt, weight, episodes, mean, scale, len(enc.actions))
            net, _, _, _ = _fit(torch, seqs, None, best_epoch, chosen, len(enc.actions))
        all_rows = np.concatenate(episodes)
        training = accuracy(_predict(torch, net, seqs), start[all_rows], nxt[all_rows])
        weights = _weights(net)
        parameters = sum(int(p.numel()) for p in net.parameters())
    finally:
        torch.set_num_threads(threads)
        torch.use_deterministic_algorithms(deterministic)

    assert demos.episode is not None
    numbers = tuple(int(demos.episode[episodes[i][0]]) for i in held_ids)
    report = LSTMReport(chosen, enc.labels, len(episodes), demos.n, numbers, best_epoch, len(curve),
                        heldout, training, tuple(curve), parameters, time.perf_counter() - t0, torch.__version__,
                        chosen.hidden, chosen.learning_rate, tuple(tried))
    return LSTMPolicy(enc, mean, scale, weights), report


def _normalisation(raw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    finite = np.where(np.isfinite(raw), raw, np.nan)
    mean = np.nan_to_num(np.nanmean(finite, axis=0)) if raw.size else np.zeros(raw.shape[1])
    std = np.nan_to_num(np.nanstd(finite, axis=0)) if raw.size else np.ones(raw.shape[1])
    return mean, np.where(std > _MIN_SCALE, std, 1.0)


def _sequences(torch, raw, start, nxt, weight, episodes, mean, scale, n_actions):  # noqa: ANN001, ANN202
    """Per episode: (inputs float32 (T, width), next actions int64 (T,), row weights float32 (T,)) as tensors."""
    x = np.nan_to_num((raw - mean) / scale, nan=0.0, posinf=1e6, neginf=-1e6)
    x = np.hstack([x, one_hot(start, n_actions)]).astype(np.float32)
    w = np.asarray(weight, dtype=np.float32)
    return [(torch.from_numpy(np.ascontiguousarray(x[rows])), torch.from_numpy(nxt[rows].copy()),
             torch.from_numpy(np.ascontiguousarray(w[rows]))) for rows in episodes]


def _network(torch, width: int, hidden: int, n_actions: int):  # noqa: ANN001, ANN202
    class Net(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.lstm = torch.nn.LSTM(width, hidden, batch_first=True)
            self.out = torch.nn.Linear(hidden, n_actions)

        def forward(self, x):  # noqa: ANN001, ANN202
            return self.out(self.lstm(x)[0])

    return Net()


def _batches(torch, seqs, order: Sequence[int], size: int):  # noqa: ANN001, ANN202
    """Padded mini-batches: (x (B, T, width), y (B, T), mask (B, T), row weights (B, T))."""
    pad = torch.nn.utils.rnn.pad_sequence
    for k in range(0, len(order), size):
        chunk = [seqs[i] for i in order[k : k + size]]
        x = pad([s[0] for s in chunk], batch_first=True)
        y = pad([s[1] for s in chunk], batch_first=True)
        w = pad([s[2] for s in chunk], batch_first=True)
        lengths = torch.tensor([len(s[1]) for s in chunk])
        mask = torch.arange(x.shape[1])[None, :] < lengths[:, None]
        yield x, y, mask, w


def _fit(torch, train, held, epochs: int, config: LSTMConfig, n_actions: int):  # noqa: ANN001, ANN202
    """Train a fresh network on the weighted cross-entropy of the next action. With ``held``
    (held-out sequences, their start and next actions) keep the epoch the config's score is
    best at and stop after ``patience`` epochs without a better one.
    Returns (network, curve, best epoch, the best score key: higher is better)."""
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    net = _network(torch, int(train[0][0].shape[1]), config.hidden, n_actions)
    opt = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    loss_fn = torch.nn.functional.cross_entropy
    curve: list[tuple[int, float, float]] = []
    best: tuple[tuple[float, float], int, dict] = ((-float("inf"), -float("inf")), 0,
                                                   {k: v.detach().clone() for k, v in net.state_dict().items()})
    for epoch in range(1, epochs + 1):
        net.train()
        total, count = 0.0, 0.0
        for x, y, mask, w in _batches(torch, train, rng.permutation(len(train)).tolist(), config.batch_episodes):
            logits = net(x)
            per_row = loss_fn(logits[mask], y[mask], reduction="none")
            weight = w[mask]
            loss = (per_row * weight).sum() / weight.sum()
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), config.grad_clip)
            opt.step()
            total, count = total + float((per_row * weight).sum().detach()), count + float(weight.sum())
        held_loss = _loss(torch, net, held[0]) if held else float("nan")
        curve.append((epoch, total / max(count, 1e-12), held_loss))
        if held:
            if config.select == "transitions":
                score = accuracy(_predict(torch, net, held[0]), held[1], held[2]).transition_balanced
                key = (round(score, 9), -held_loss)
            else:
                key = (-held_loss, 0.0)
            if key > best[0]:
                best = (key, epoch, {k: v.detach().clone() for k, v in net.state_dict().items()})
            elif epoch - best[1] >= config.patience:
                break
    if held:
        net.load_state_dict(best[2])
        return net, curve, max(best[1], 1), best[0]
    return net, curve, epochs, (0.0, 0.0)


def _loss(torch, net, seqs) -> float:  # noqa: ANN001
    """The mean weighted cross-entropy of ``seqs`` (as the training loss weighs rows)."""
    net.eval()
    total, count = 0.0, 0.0
    with torch.no_grad():
        for x, y, mask, w in _batches(torch, seqs, list(range(len(seqs))), 64):
            per_row = torch.nn.functional.cross_entropy(net(x)[mask], y[mask], reduction="none")
            total, count = total + float((per_row * w[mask]).sum()), count + float(w[mask].sum())
    return total / max(count, 1e-12)


def _predict(torch, net, seqs) -> np.ndarray:  # noqa: ANN001
    """Arg-max next actions of every row of ``seqs``, concatenated in order (teacher forcing)."""
    net.eval()
    out = []
    with torch.no_grad():
        for x, _, mask, _ in _batches(torch, seqs, list(range(len(seqs))), 64):
            out.append(net(x).argmax(dim=2)[mask].numpy())
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


def _weights(net) -> LSTMWeights:  # noqa: ANN001
    sd = {k: v.detach().numpy().astype(np.float32) for k, v in net.state_dict().items()}
    return LSTMWeights(sd["lstm.weight_ih_l0"], sd["lstm.weight_hh_l0"], sd["lstm.bias_ih_l0"] + sd["lstm.bias_hh_l0"],
                       sd["out.weight"], sd["out.bias"])


def encoded_episodes(policy: LSTMPolicy, demos: Demos) -> list[np.ndarray]:
    """The network input rows of each episode of ``demos`` (for checks against torch)."""
    return [policy.features(demos.start[rows], {k: v[rows] for k, v in demos.inputs.items()})
            for rows in episode_rows(demos)]
