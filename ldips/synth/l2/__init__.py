"""LDIPS-L2: features. Dimension-correct expressions of the inputs, enumerated by
depth and pruned by normal form and by signature on the demonstrations.
"""
