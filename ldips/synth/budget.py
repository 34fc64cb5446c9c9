"""Budgets of a synthesis run: the deadline, the time spent per layer, progress.

Takes: the overall time budget in seconds and a progress callback (a
function of one :class:`Step`; the CLI draws it, the stages never print).
Returns: :class:`Budget`, the one mutable object the stages share, passed
to them as an argument: they ask it whether time is up, time their layer
with it, and tell it what they are doing; and :func:`wall_parts`, a run's
wall time in the parts the summary lists.

Time per layer is *exclusive*: while a nested layer runs (L1 threshold
solving inside an L3 predicate search) the outer one's clock stops, so the
layers' times add up to no more than the run's wall time. The layers are
feature enumeration and the layers of the hole kinds
(:data:`ldips.lang.holes.LAYERS`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from collections.abc import Mapping
from dataclasses import dataclass, field

from ldips.lang import holes


@dataclass(frozen=True)
class Step:
    """What a run is doing: a line of text, and how far it is (``total`` 0: unknown)."""

    text: str
    done: int = 0
    total: int = 0
    elapsed_s: float = 0.0


#: Told what a run is doing (the CLI draws it; the stages never print).
OnStep = Callable[[Step], None]

#: The layers a run reports, in the order the summary lists them: enumeration, then the hole kinds'.
LAYERS: tuple[str, ...] = ("enumerate", *holes.LAYERS)
#: The innermost layers (enumeration and the threshold solver run inside the searches above them).
LEAVES: tuple[str, str] = ("enumerate", holes.LAYERS[0])
#: What each part of :func:`wall_parts` is, as the summary says it.
PARTS: dict[str, str] = {
    "enumerate": "enumerating features",
    holes.KINDS[0].layer: f"solving {holes.KINDS[0].candidate}s ({holes.KINDS[0].layer})",
    "search": f"choosing {' and '.join(k.candidate + 's' for k in holes.KINDS[1:])} "
              f"({', '.join(k.layer for k in holes.KINDS[1:])}) and the rest",
    "other": "the rest",
}


def wall_parts(seconds: Mapping[str, float], total: float) -> dict[str, float]:
    """A run's layer times as parts of its wall time ``total`` that do not overlap and
    add up to it exactly: the leaves (:data:`LEAVES`) and ``search`` for the rest.

    Times of other parts (not a run's layers) are kept as they are, with the
    remainder as ``other`` (scaled down to the whole if they exceed it)."""
    parts = {k: max(float(v), 0.0) for k, v in seconds.items()}
    if not ("enumerate" in parts and set(parts) <= set(LAYERS)):
        spent = sum(parts.values())
        if spent > total > 0:  # measured inside a little longer than outside: shares of the whole
            return {**{k: v * total / spent for k, v in parts.items()}, "other": 0.0}
        return {**parts, "other": max(total - spent, 0.0)}
    enum, l1 = (parts.get(k, 0.0) for k in LEAVES)
    leaves = enum + l1
    if leaves > total > 0:  # clock granularity: never report more than the whole
        enum, l1 = enum * total / leaves, l1 * total / leaves
    return {LEAVES[0]: enum, LEAVES[1]: l1, "search": max(total - enum - l1, 0.0)}


def _silent(_step: Step) -> None:
    return None


@dataclass(eq=False)
class Budget:
    """A deadline (``time.monotonic()`` seconds), per-layer exclusive timing and a progress sink."""

    deadline: float
    progress: OnStep = _silent
    seconds: dict[str, float] = field(default_factory=lambda: {k: 0.0 for k in LAYERS})
    #: Set once the deadline has been seen to pass: the result is the best found in time.
    exhausted: bool = False
    #: units of work (searches) finished and expected, for the progress bar
    done: int = 0
    total: int = 0
    began: float = field(default_factory=time.monotonic)
    _stack: list[tuple[str, float]] = field(default_factory=list, repr=False)
    _last: str = field(default="", repr=False)

    @staticmethod
    def start(timeout_s: float, progress: OnStep | None = None) -> Budget:
        now = time.monotonic()
        return Budget(now + timeout_s, progress or _silent, began=now)

    def expired(self) -> bool:
        """Is time up? Remembers that it was, for the report."""
        if time.monotonic() > self.deadline:
            self.exhausted = True
        return self.exhausted

    def remaining(self) -> float:
        return max(0.0, self.deadline - time.monotonic())

    def wall_deadline(self) -> float:
        """The deadline as ``time.time()`` seconds, for work run in other
        processes or on other machines (whose monotonic clocks differ)."""
        return time.time() + self.remaining()

    def absorb(self, parts: list[dict[str, float]], wall: float) -> None:
        """Account for ``wall`` seconds of work that ran elsewhere, in the
        layer open now, while its units kept their own per-layer clocks
        (``parts``): the wall time is split between the layers in the shares
        the units spent (their sum exceeds the wall time when they ran in
        parallel), so the layers still add up to the run's wall time."""
        total = sum(sum(p.values()) for p in parts)
        if total <= 0 or not self._stack:
            return
        here = self._stack[-1][0]
        for p in parts:
            for name, spent in p.items():
                if name != here and spent > 0:
                    moved = wall * spent / total
                    self.seconds[name] = self.seconds.get(name, 0.0) + moved
                    self.seconds[here] = self.seconds.get(here, 0.0) - moved

    def solver_ms(self, asked_ms: int) -> int:
        """A solver call's timeout: as asked, but never past the deadline."""
        return max(10, min(asked_ms, int(self.remaining() * 1000)))

    def expect(self, units: int) -> None:
        """``units`` more searches are coming (the bar's length grows)."""
        self.total += units

    def say(self, message: str) -> None:
        """Tell what is being done now."""
        self._last = message
        self.progress(Step(message, self.done, self.total, time.monotonic() - self.began))

    def tick(self) -> None:
        """One expected search is finished."""
        self.done += 1
        self.progress(Step(self._last, self.done, self.total, time.monotonic() - self.began))

    @contextmanager
    def layer(self, name: str) -> Iterator[None]:
        """Charge the time inside the block to ``name`` (and not to the layer around it)."""
        now = time.monotonic()
        if self._stack:
            outer, since = self._stack[-1]
            self.seconds[outer] = self.seconds.get(outer, 0.0) + now - since
        self._stack.append((name, now))
        try:
            yield
        finally:
            end = time.monotonic()
            _, since = self._stack.pop()
            self.seconds[name] = self.seconds.get(name, 0.0) + end - since
            if self._stack:
                outer, _ = self._stack[-1]
                self._stack[-1] = (outer, end)
