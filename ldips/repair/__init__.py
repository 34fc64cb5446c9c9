"""The repair stage: a program and new demonstrations -> the same program with
thresholds moved as little as makes it agree (sim-to-real repair).

``ldips.repair`` is also the library's function (:func:`ldips.library.repair`):
importing any module of this package makes the package attribute ``ldips.repair``
this package, so the package itself is callable and calls it.
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable


class _Stage(types.ModuleType):
    def __call__(self, *args: object, **kwargs: object) -> object:
        from ldips.library import repair

        call: Callable[..., object] = repair
        return call(*args, **kwargs)


sys.modules[__name__].__class__ = _Stage
