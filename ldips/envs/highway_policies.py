"""Hand-written passer policies in numpy, mirroring ``sketches/passer_*.asp``.

Stage: policies (for development, benchmarks and cross-checks). Takes the
BatchPolicy arguments -- ``start`` codes (n,) and the input arrays of
``sketches/passer.asp`` -- and returns the next skill codes (n,).

``ReferencePolicy`` is ``sketches/passer_ref.asp`` (or, with
``twoway=True``, ``sketches/passer_twoway_ref.asp``) and ``NaivePolicy``
is ``sketches/passer_naive.asp``, written out by hand; ``tests/test_highway.py``
checks that each agrees with its ``.asp`` file decision for decision once
the language front end exists. Both are plain picklable objects, so they
run under ``workers > 1``.

Division follows the ``.asp`` rule: a comparison with a NaN or infinite
side is false, which numpy gives for free (``inf > 3`` is true in numpy,
so the ratios below are made finite-or-NaN first, see :func:`_ratio`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ldips.envs.highway_skills import CRUISE, FOLLOW, PASS, RETURN


def _ratio(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a / b with infinities turned into NaN, so every comparison on them is false."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r = a / b
    r[~np.isfinite(r)] = np.nan
    return r


def _chain(n: int, branches: list[tuple[np.ndarray, int]], default: int) -> np.ndarray:
    """An if/elif/else chain: the first true branch wins."""
    out = np.full(n, default, dtype=np.int64)
    decided = np.zeros(n, dtype=bool)
    for cond, action in branches:
        take = cond & ~decided
        out[take] = action
        decided |= take
    return out


@dataclass(frozen=True)
class ReferencePolicy:
    """Sensible driving: pass only into a safe gap, return once clear (``passer_ref.asp``)."""

    twoway: bool = False

    def __call__(self, start: np.ndarray, x: Mapping[str, np.ndarray]) -> np.ndarray:
        v = x["v_ego"]
        left = x["left"]
        gf, vf = x["gap_front"], x["v_front"]
        gaf, vaf = x["gap_adj_front"], x["v_adj_front"]
        gar, var = x["gap_adj_rear"], x["v_adj_rear"]
        with np.errstate(invalid="ignore"):
            home_room = (gar > 10) & (_ratio(gar, var) > 0.6) & (_ratio(gaf, v) > 3)
            close_behind = _ratio(gf, v) < 2
            merging = (start == RETURN) & (x["lat"] > 0.3)
            lead = (_ratio(gf, v) < 2.5) & (vf < 28)
            if self.twoway:
                # Oncoming traffic: the time until we would meet the next car.
                meet = _ratio(gf, v - vf)
                safe = (vaf > 0) | (_ratio(gaf, v - vaf) > 10)
                branches = [
                    (merging, RETURN),  # finish a merge
                    (left & home_room, RETURN),
                    (left & (vf < 0) & (meet < 6), RETURN),  # abort: fall back and merge
                    (left, PASS),
                    (lead & safe, PASS),
                    (_ratio(gf, v) < 3, FOLLOW),
                ]
            else:
                rear_ok = (gar > 10) & ((var < v) | (_ratio(gar, var - v) > 2.5))
                front_ok = (gaf > 15) & ((vaf - v > 1) | (_ratio(gaf, v - vaf) > 4))
                # Behind a passing-lane car no faster than the home lane: get back in.
                stuck = left & close_behind & (vf - vaf < 1)
                branches = [
                    (merging, RETURN),  # finish a merge
                    (left & home_room, RETURN),
                    (stuck, RETURN),
                    (left & close_behind, FOLLOW),
                    (left, PASS),
                    (lead & rear_ok & front_ok, PASS),
                    (_ratio(gf, v) < 3, FOLLOW),
                ]
        return _chain(v.shape[0], branches, CRUISE)


@dataclass(frozen=True)
class NaivePolicy:
    """The reference, except that it pulls out whenever something is ahead (``passer_naive.asp``)."""

    def __call__(self, start: np.ndarray, x: Mapping[str, np.ndarray]) -> np.ndarray:
        v = x["v_ego"]
        left = x["left"]
        gf, vf = x["gap_front"], x["v_front"]
        gaf, vaf = x["gap_adj_front"], x["v_adj_front"]
        gar, var = x["gap_adj_rear"], x["v_adj_rear"]
        with np.errstate(invalid="ignore"):
            home_room = (gar > 10) & (_ratio(gar, var) > 0.6) & (_ratio(gaf, v) > 3)
            close_behind = _ratio(gf, v) < 2
            lead = (_ratio(gf, v) < 2.5) & (vf < 28)
            stuck = left & close_behind & (vf - vaf < 1)
            branches = [
                ((start == RETURN) & (x["lat"] > 0.3), RETURN),
                (left & home_room, RETURN),
                (stuck, RETURN),
                (left & close_behind, FOLLOW),
                (left, PASS),
                (lead, PASS),
                (_ratio(gf, v) < 3, FOLLOW),
            ]
        return _chain(v.shape[0], branches, CRUISE)
