"""The synthesis stage: a checked sketch and demonstrations -> a complete program.

l1/ thresholds, l2/ features, l3/ predicates and whole policies (each with the
search of its hole kind, holes.py); run.py is the entry point, with the
options, budget, run context, hole filling (fill.py) and the report and
written program (report.py) beside it.
"""
