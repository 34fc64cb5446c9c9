"""The repair stage: a program and new demonstrations -> the same program with
thresholds moved as little as makes it agree (sim-to-real repair).
"""
