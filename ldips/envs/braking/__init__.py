"""The 1-D braking task (``--env braking``): drive to a stop line and stop just before it.

A fast, numpy-only task whose right condition is a physical quantity at
feature depth 4 (the remaining distance against the stopping distance), with
stochastic demonstrators that switch near that boundary rather than on it.
"""
