"""The language stage: `.asp` text -> checked syntax trees, and their evaluation.

source -> parser -> nodes -> checker (dims, types, ops, holes) -> interp; pretty
prints trees back (and lays them out: where each node stands); thresholds finds
the numbers compared with features. Imports nothing of data, synthesis or the tasks.
"""
