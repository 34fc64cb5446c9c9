"""The picture of EM's run on one episode (``ldips synth --plot``).

Takes: :class:`ldips.unlabeled.em.Learned` and its :class:`ldips.unlabeled.em.Unlabeled`
data, an episode (an index into ``data.episodes``) and a PNG path.
Draws: one panel per observed command, the recorded command over time (``t``
when the CSV has it, else the row within the episode), the inferred actions (each
row's most likely action under the kept program) as coloured bands, and each
action's expected command (its motor rule's mean) as a line. In the commands'
declared units. Raises ImportError when matplotlib is missing.
"""

from __future__ import annotations

import numpy as np

from ldips.unlabeled.em import Learned, Unlabeled


def runs(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """(first, last + 1, label) of each run of equal labels."""
    if labels.size == 0:
        return []
    cuts = np.flatnonzero(np.diff(labels)) + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [labels.size]])
    return [(int(s), int(e), int(labels[s])) for s, e in zip(starts, ends)]


def plot(learned: Learned, data: Unlabeled, episode: int, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    model = data.model
    rows = data.episodes[episode]
    demos = data.demos
    if demos.t is not None:
        x, xlabel = demos.t[rows], "t [s]"
    else:
        x, xlabel = np.arange(rows.size, dtype=np.float64), "row in the episode"
    # the edges of each row's band: halfway to its neighbours
    mid = (x[1:] + x[:-1]) / 2 if x.size > 1 else np.array([])
    step = float(x[1] - x[0]) if x.size > 1 else 1.0
    edges = np.concatenate([[x[0] - step / 2], mid, [x[-1] + step / 2]])
    means = model.means(demos.inputs, demos.n)[rows]  # (T, A, C), SI
    colours = plt.get_cmap("tab10")
    count = len(model.commands)
    fig, axes = plt.subplots(count, 1, figsize=(9.0, 2.2 + 2.0 * count), sharex=True, squeeze=False)
    bands = runs(learned.labels[rows])
    for c, ax in enumerate(axes[:, 0]):
        scale = model.scales[c]
        for first, end, a in bands:
            ax.axvspan(edges[first], edges[end], color=colours(a % 10), alpha=0.18, linewidth=0)
        for a, action in enumerate(model.actions):
            ax.plot(x, means[:, a, c] / scale, color=colours(a % 10), linewidth=1.2, linestyle="--",
                    label=f"{action}: expected")
        ax.plot(x, data.commands[rows, c] / scale, color="black", linewidth=0.9, marker=".", markersize=2.5,
                label="recorded")
        unit = model.units[c]
        ax.set_ylabel(model.commands[c][0] + (f" [{unit}]" if unit else ""))
        handles, _ = ax.get_legend_handles_labels()
        shaded = [Patch(color=colours(a % 10), alpha=0.3, label=f"{action}: inferred")
                  for a, action in enumerate(model.actions)]
        ax.legend(handles=[*handles, *shaded], fontsize=7, loc="upper right", ncol=2)
    axes[-1, 0].set_xlabel(xlabel)
    name = data.episode_ids()[episode]
    where = f"episode {name}" if demos.episode is not None else "the recording"
    fig.suptitle(f"{demos.name}, {where} ({rows.size} rows): recorded commands, inferred actions shaded",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, format="png", dpi=90, metadata={"Software": None})
    plt.close(fig)
