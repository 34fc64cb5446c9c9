"""The synthesis stage: a checked sketch and demonstrations -> a complete program.

l1/ thresholds, l2/ features, l3/ predicates and whole policies; run.py is the
entry point, with the options, budget and hole filling beside it.
"""
