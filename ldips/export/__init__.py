"""Export: a program as one self-contained source file (Python or C++), standard library only.

Takes: a checked program, its source text and, optionally, demonstrations
(for each threshold's interval).
Returns: the text of a module with a typed input record (units in comments),
the action enumeration and ``decide(inputs, start) -> action`` deciding as the
evaluator does (IEEE doubles; a comparison with a non-finite side is false).

Stages: ``common`` (what both languages say: the header comment, names,
thresholds and their intervals), ``python``, ``cpp``.
"""
