r"""ldips: learn robot action-selection policies as short, dimensioned programs.

The pipeline, one module per stage::

    source -> parser -> checker -> demos -> interp
                                       \-> enumerate -> solve -> synth -> pretty

``ldips.api`` is the library entry point; ``ldips.cli`` is a thin click
front end over it.
"""

__version__ = "0.1.0"
