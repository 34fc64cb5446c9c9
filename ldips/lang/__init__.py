"""The language stage: `.asp` text -> checked syntax trees, and their evaluation.

source -> parser -> nodes -> checker (dims, types, ops) -> interp; pretty prints
trees back. Imports nothing of data, synthesis or the tasks.
"""
