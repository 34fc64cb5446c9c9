"""LDIPS-L3: predicates and whole policies from a header and demonstrations alone.
"""
