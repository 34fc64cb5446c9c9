r"""ldips: learn robot action-selection policies as short, dimensioned programs.

The pipeline, one module per stage::

    source -> parser -> checker -> demos -> interp
                                       \-> enumerate -> solve -> synth -> pretty

``ldips.api`` is the library entry point; ``ldips.cli`` is a thin click
front end over it.
"""

__version__ = "0.1.0"


def __getattr__(name: str) -> object:
    # ``ldips.Policy`` loads on first use: ``import ldips`` (which the gymnasium
    # start-up hook does) stays free of numpy, lark and the simulators.
    if name == "Policy":
        from ldips.envs.gym.policy import Policy

        return Policy
    raise AttributeError(f"module 'ldips' has no attribute {name!r}")
