"""Pictures of soccer episodes: an animated .gif or a last-frame .png, and the attacker heatmap.

Stage: output. Takes the per-step frames a simulation recorded (or a grid of
success rates) and writes an image file. matplotlib and pillow are imported
here, lazily, so nothing else in ldips pays for them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ldips.envs.soccer.physics import Physics

_ACTION_COLOURS = ("tab:blue", "tab:orange", "tab:red", "tab:purple", "tab:brown")


def _field(ax, physics: Physics) -> None:
    """Field lines, centre circle and both goals."""
    from matplotlib.patches import Circle, Rectangle

    hl, hw, gw = physics.field_length_m / 2, physics.field_width_m / 2, physics.goal_width_m
    m = physics.wall_margin_m
    ax.add_patch(Rectangle((-hl - m, -hw - m), 2 * (hl + m), 2 * (hw + m), color="#2e7d32", zorder=0))
    ax.add_patch(Rectangle((-hl, -hw), 2 * hl, 2 * hw, fill=False, ec="white", lw=1.5, zorder=1))
    ax.plot([0, 0], [-hw, hw], color="white", lw=1.0, zorder=1)
    ax.add_patch(Circle((0, 0), 0.5, fill=False, ec="white", lw=1.0, zorder=1))
    depth = 0.18
    for x, colour in ((hl, "gold"), (-hl - depth, "lightblue")):
        ax.add_patch(Rectangle((x, -gw / 2), depth, gw, color=colour, zorder=1))
    ax.set_xlim(-hl - m, hl + m)
    ax.set_ylim(-hw - m, hw + m)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def render_episode(
    frames: Sequence[dict[str, np.ndarray]],
    actions: Sequence[str],
    physics: Physics,
    goal: np.ndarray,
    path: str,
    *,
    title: str = "",
    fps: int = 30,
) -> None:
    """Draw one episode (row 0 of every frame) to ``path``.

    ``.gif``: an animation at ``fps`` (every other 60 Hz step); anything
    else: the last frame, with the robot's and ball's whole tracks, the
    robot's track coloured by the action it was executing.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Wedge

    p_r = np.array([f["p_r"][0] for f in frames])
    p_b = np.array([f["p_b"][0] for f in frames])
    th = np.array([f["th_r"][0] for f in frames])
    act = np.array([f["action"][0] for f in frames])
    times = np.array([f["t"][0] for f in frames])

    fig, ax = plt.subplots(figsize=(9, 6.4), dpi=80)
    _field(ax, physics)
    ax.plot(*goal, marker="x", color="black", ms=6, zorder=2)
    handles = [Line2D([], [], color=_ACTION_COLOURS[i], lw=2, label=a) for i, a in enumerate(actions)]
    handles.append(Line2D([], [], color="white", lw=1, ls="--", label="ball"))
    ax.legend(handles=handles, loc="upper left", fontsize=8, framealpha=0.8)
    ax.set_title(title, fontsize=10)

    # Draw the robot bigger than life (x3) so its heading is visible at field scale.
    scale = 3.0
    r = physics.robot_radius_m * scale
    half_face = np.degrees(np.arccos(physics.kicker_offset_m / physics.robot_radius_m))
    robot = Wedge((0, 0), r, 0, 360, color="black", zorder=4)
    ball = Circle((0, 0), max(physics.ball_radius_m * scale, 0.05), color="orange", ec="black", zorder=5)
    ax.add_patch(robot)
    ax.add_patch(ball)
    clock = ax.text(0.99, 0.01, "", transform=ax.transAxes, ha="right", va="bottom", color="white", fontsize=9)

    def draw_tracks(k: int) -> None:
        for i in range(len(actions)):
            seg = np.where(act[: k + 1] == i, 1.0, np.nan)
            ax.plot(p_r[: k + 1, 0] * seg, p_r[: k + 1, 1] * seg, color=_ACTION_COLOURS[i], lw=2, zorder=3)
        ax.plot(p_b[: k + 1, 0], p_b[: k + 1, 1], color="white", lw=1, ls="--", zorder=3)

    def place(k: int) -> None:
        # The flat kicker face is the gap of the wedge, centred on the heading.
        deg = np.degrees(th[k])
        robot.set_center(tuple(p_r[k]))
        robot.set_theta1(deg + half_face)
        robot.set_theta2(deg + 360 - half_face)
        robot.set_facecolor(_ACTION_COLOURS[act[k]])
        ball.set_center(tuple(p_b[k]))
        clock.set_text(f"t = {times[k]:.2f} s  {actions[act[k]]}")

    if path.lower().endswith(".gif"):
        from matplotlib.animation import FuncAnimation, PillowWriter

        step = max(1, round(physics.control_hz / fps))
        ks = list(range(0, len(frames), step))
        if ks[-1] != len(frames) - 1:
            ks.append(len(frames) - 1)
        lines: list = []

        def update(k: int):
            for line in lines:
                line.remove()
            lines.clear()
            before = len(ax.lines)
            draw_tracks(k)
            lines.extend(ax.lines[before:])
            place(k)
            return []

        anim = FuncAnimation(fig, update, frames=ks, blit=False)
        anim.save(path, writer=PillowWriter(fps=fps))
    else:
        draw_tracks(len(frames) - 1)
        place(len(frames) - 1)
        fig.savefig(path, bbox_inches="tight")
    plt.close(fig)


def draw_heatmap(rate: np.ndarray, physics: Physics, path: str, *, title: str = "") -> None:
    """Success rate per ball start cell, (nx, ny) array in [0, 1] (NaN: no data), over the field."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hl, hw = physics.field_length_m / 2, physics.field_width_m / 2
    fig, ax = plt.subplots(figsize=(9, 6.4), dpi=80)
    _field(ax, physics)
    im = ax.imshow(
        rate.T,
        origin="lower",
        extent=(-hl, hl, -hw, hw),
        cmap="viridis",
        vmin=0.0,
        vmax=1.0,
        interpolation="nearest",
        zorder=2,
    )
    ax.plot(0, 0, marker="o", color="white", ms=6, mec="black", zorder=3)  # robot start
    fig.colorbar(im, ax=ax, fraction=0.03, pad=0.02, label="success rate")
    ax.set_title(title, fontsize=10)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
