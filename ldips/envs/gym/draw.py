"""Soccer frames for ``render_mode="rgb_array"``: the field, the robot (coloured by its action) and the ball.

Takes: one state (``p_r``, ``th_r``, ``p_b`` of row 0, ``action``), the physics profile, the goal.
Returns: an RGB image, uint8 (H, W, 3), drawn with numpy alone (no matplotlib):
about 0.3 ms a frame, so recording a video does not slow an episode down much.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

#: Pixels per metre.
SCALE = 50
_GRASS, _LINE = (46, 125, 50), (255, 255, 255)
_ACTIONS = ((31, 119, 180), (255, 127, 14), (214, 39, 40), (148, 103, 189), (140, 86, 75))
_BALL = (255, 165, 0)


def soccer_frame(state: Mapping[str, np.ndarray], physics: object, goal: np.ndarray) -> np.ndarray:
    hl = float(getattr(physics, "field_length_m")) / 2
    hw = float(getattr(physics, "field_width_m")) / 2
    margin = float(getattr(physics, "wall_margin_m"))
    gw = float(getattr(physics, "goal_width_m"))
    w, h = int(round(2 * (hl + margin) * SCALE)), int(round(2 * (hw + margin) * SCALE))
    img = np.empty((h, w, 3), dtype=np.uint8)
    img[:] = _GRASS
    ys, xs = np.mgrid[0:h, 0:w]
    # Pixel centres in field coordinates (x right, y up).
    fx = (xs + 0.5) / SCALE - (hl + margin)
    fy = (hw + margin) - (ys + 0.5) / SCALE
    line = 1.5 / SCALE

    def paint(mask: np.ndarray, colour: tuple[int, int, int]) -> None:
        img[mask] = colour

    border = (np.abs(np.abs(fx) - hl) < line) & (np.abs(fy) <= hw + line) | \
        (np.abs(np.abs(fy) - hw) < line) & (np.abs(fx) <= hl + line)
    paint(border | (np.abs(fx) < line) & (np.abs(fy) <= hw), _LINE)
    paint(np.abs(np.hypot(fx, fy) - 0.5) < line, _LINE)
    mouth = np.abs(fy) <= gw / 2
    paint(mouth & (fx > hl) & (fx < hl + 0.18), (255, 215, 0))
    paint(mouth & (fx < -hl) & (fx > -hl - 0.18), (173, 216, 230))
    gx, gy = float(goal[0]), float(goal[1])
    paint((np.abs(fx - gx) < 2 * line) & (np.abs(fy - gy) < 6 * line) |
          (np.abs(fy - gy) < 2 * line) & (np.abs(fx - gx) < 6 * line), (0, 0, 0))
    px, py = (float(v) for v in np.asarray(state["p_r"]).reshape(-1, 2)[0])
    th = float(np.asarray(state["th_r"]).reshape(-1)[0])
    action = int(np.asarray(state["action"]).reshape(-1)[0])
    r = 3 * float(getattr(physics, "robot_radius_m"))  # drawn three times life size, as the GIFs are
    paint(np.hypot(fx - px, fy - py) < r, _ACTIONS[action % len(_ACTIONS)])
    t = np.clip((fx - px) * np.cos(th) + (fy - py) * np.sin(th), 0, 1.4 * r)
    off = np.abs(-(fx - px) * np.sin(th) + (fy - py) * np.cos(th))
    paint((off < line) & (t > 0) & (np.hypot(fx - px, fy - py) < 1.4 * r), (0, 0, 0))
    bx, by = (float(v) for v in np.asarray(state["p_b"]).reshape(-1, 2)[0])
    paint(np.hypot(fx - bx, fy - by) < max(3 * float(getattr(physics, "ball_radius_m")), 0.05), _BALL)
    return img
