"""Infrastructure under every stage: executors (process pool, Ray), output files
written atomically, progress lines, optional extras.
"""
