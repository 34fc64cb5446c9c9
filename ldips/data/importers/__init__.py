"""Demonstration importers: other tools' recordings -> a header and demonstration CSV.
"""
