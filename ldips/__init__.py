"""ldips: learn robot action-selection policies as short, dimensioned programs.

The folders are the stages, each importing only those before it::

    lang/   .asp text -> checked trees (parser, checker, dims, ops, holes), evaluation, printing
    data/   demonstrations (CSV, importers/), scores, folds, explanations
    synth/  sketch + demonstrations -> program (l1 thresholds, l2 features, l3 predicates)
    repair/ program + corrections -> the program with its thresholds moved
    envs/   simulated tasks (soccer/, highway/) behind one Task contract
    infra/  executor, outputs, progress, optional extras

From Python: ``ldips.load`` a program, ``ldips.synthesize`` one from a sketch
and demonstrations, ``ldips.evaluate``, ``ldips.repair``, ``ldips.run`` it on a
simulated task (:mod:`ldips.library`; errors are :class:`ldips.errors.LdipsError`).
``ldips.api`` is the facade under it and under ``ldips.cli``, a thin click
front end; ``ldips.errors`` is the root of every error raised on purpose. The
map with its extension points: ``docs/architecture.md``.
"""

from __future__ import annotations

TYPE_CHECKING = False  # not typing's: importing typing would triple `import ldips`'s time (mypy reads the name)
if TYPE_CHECKING:
    from ldips.envs.gym.policy import Policy
    from ldips.errors import (InputError, InvalidInput, LdipsError, MissingExtra, OutputError, ProgramError,
                              SynthesisError, UsageError)
    from ldips.library import (Estimator, Program, RepairResult, RunResult, SynthesisResult, Table, evaluate,
                               load, repair, run, synthesize)

__version__ = "0.1.0"

_ERRORS = ("InputError", "InvalidInput", "LdipsError", "MissingExtra", "OutputError", "ProgramError",
           "SynthesisError", "UsageError")
_LIBRARY = ("Estimator", "Program", "RepairResult", "RunResult", "SynthesisResult", "Table", "evaluate", "load",
            "repair", "run", "synthesize")
__all__ = sorted(["Policy", "__version__", *_ERRORS, *_LIBRARY])

#: name -> the module it is loaded from on first use: ``import ldips`` (which the
#: gymnasium start-up hook does) stays free of numpy, lark and the simulators.
_LAZY = {"Policy": "ldips.envs.gym.policy", **dict.fromkeys(_ERRORS, "ldips.errors"),
         **dict.fromkeys(_LIBRARY, "ldips.library")}


def __getattr__(name: str) -> object:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'ldips' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
