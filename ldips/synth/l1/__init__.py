"""LDIPS-L1: thresholds. Conditions with ``?x`` holes as threshold problems, solved
exactly by sorting where that is exact, by Z3 where it is not.
"""
