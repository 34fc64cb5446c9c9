"""Verification: properties of a program over every state of its input domain (Z3).

Takes: a checked program, the ranges of its inputs (:mod:`ldips.verify.domain`)
and properties (``assert`` lines, ``--assert``).
Returns: :class:`ldips.verify.check.Report`: each property proved, refuted by a
concrete state (replayed through the evaluator) or unknown with the reason;
each branch reachable (a witness state) or dead (what shadows it); which
actions can follow which.

Stages: ``domain`` (ranges), ``encode`` (the program as Z3 terms), ``check``
(the questions and their answers).
"""
