"""The driving passer tasks on highway-env: the scenario, the ego's skills, the
simulator loop and the reference policies.
"""
