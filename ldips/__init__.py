"""ldips: learn robot action-selection policies as short, dimensioned programs.

The folders are the stages, each importing only those before it::

    lang/   .asp text -> checked trees (parser, checker, dims, ops, holes), evaluation, printing
    data/   demonstrations (CSV, importers/), scores, folds, explanations
    synth/  sketch + demonstrations -> program (l1 thresholds, l2 features, l3 predicates)
    repair/ program + corrections -> the program with its thresholds moved
    envs/   simulated tasks (soccer/, highway/) behind one Task contract
    infra/  executor, outputs, progress, optional extras

``ldips.api`` is the library entry point; ``ldips.cli`` is a thin click
front end over it; ``ldips.errors`` is the root of every error raised on
purpose. The map with its extension points: ``docs/architecture.md``.
"""

__version__ = "0.1.0"


def __getattr__(name: str) -> object:
    # ``ldips.Policy`` loads on first use: ``import ldips`` (which the gymnasium
    # start-up hook does) stays free of numpy, lark and the simulators.
    if name == "Policy":
        from ldips.envs.gym.policy import Policy

        return Policy
    raise AttributeError(f"module 'ldips' has no attribute {name!r}")
