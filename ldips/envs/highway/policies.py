"""Hand-written passer policies in numpy, mirroring ``sketches/passer_*.asp``.

Stage: policies (for development, benchmarks and cross-checks). Takes the
BatchPolicy arguments -- ``start`` codes (n,) and the input arrays of
``sketches/passer.asp`` -- and returns the next skill codes (n,).

``ReferencePolicy`` is ``sketches/passer_ref.asp`` (or, with
``twoway=True``, ``sketches/passer_twoway_ref.asp``) and ``NaivePolicy``
is ``sketches/passer_naive.asp``, written out by hand; ``tests/envs/test_highway.py``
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

from ldips.envs.highway.skills import CRUISE, FOLLOW, PASS, RETURN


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
    """Sensible driving: pull out only into a safe gap, merge back once clear.

    ``twoway=False`` is ``sketches/passer_ref.asp``, ``twoway=True``
    ``sketches/passer_twoway_ref.asp``; the branches below follow the files
    line by line. Safe gaps are in seconds (gap / speed, gap / closing speed)
    and metres.
    """

    twoway: bool = False

    def __call__(self, start: np.ndarray, x: Mapping[str, np.ndarray]) -> np.ndarray:
        v, left, lat = x["v_ego"], x["left"], x["lat"]
        gf, vf = x["gap_front"], x["v_front"]
        gaf, vaf = x["gap_adj_front"], x["v_adj_front"]
        gar, var = x["gap_adj_rear"], x["v_adj_rear"]
        with np.errstate(invalid="ignore"):
            merging = (start == RETURN) & (lat > 0.3)
            home_room = left & (gar > 10) & (_ratio(gaf, v) > 3)
            lead = (_ratio(gf, v) < 2.5) & (vf < 28)
            if self.twoway:
                meet = _ratio(gf, v - vf)  # time until we meet the oncoming car [s]
                branches = [
                    (merging, RETURN),
                    (home_room, RETURN),
                    (left & (vf < 0) & (meet < 4), RETURN),  # abort: drop back, merge
                    (left, PASS),
                    (lead & ((vaf > 0) | (_ratio(gaf, v - vaf) > 7)), PASS),
                    (_ratio(gf, v) < 3, FOLLOW),
                ]
            else:
                close = _ratio(gf, v) < 2
                rear_ok = (gar > 10) & ((var < v) | (_ratio(gar, var - v) > 2.5))
                front_ok = (gaf > 15) & ((vaf - v > 1) | (_ratio(gaf, v - vaf) > 4))
                branches = [
                    (merging, RETURN),
                    (home_room, RETURN),
                    (left & close & (vf - vaf < 1), RETURN),  # stuck behind a slow car
                    (left & close, FOLLOW),
                    (left, PASS),
                    (lead & rear_ok & front_ok, PASS),
                    (_ratio(gf, v) < 3, FOLLOW),
                ]
        return _chain(v.shape[0], branches, CRUISE)


@dataclass(frozen=True)
class NaivePolicy:
    """The one-way reference without its look at the passing lane (``passer_naive.asp``).

    It pulls out whenever a slower car is ahead, whatever the passing lane holds.
    """

    def __call__(self, start: np.ndarray, x: Mapping[str, np.ndarray]) -> np.ndarray:
        v, left, lat = x["v_ego"], x["left"], x["lat"]
        gf, vf = x["gap_front"], x["v_front"]
        gaf, vaf, gar = x["gap_adj_front"], x["v_adj_front"], x["gap_adj_rear"]
        with np.errstate(invalid="ignore"):
            close = _ratio(gf, v) < 2
            branches = [
                ((start == RETURN) & (lat > 0.3), RETURN),
                (left & (gar > 10) & (_ratio(gaf, v) > 3), RETURN),
                (left & close & (vf - vaf < 1), RETURN),
                (left & close, FOLLOW),
                (left, PASS),
                ((_ratio(gf, v) < 2.5) & (vf < 28), PASS),
                (_ratio(gf, v) < 3, FOLLOW),
            ]
        return _chain(v.shape[0], branches, CRUISE)
