"""Learning from unlabeled demonstrations (issue 24): expectation-maximisation.

Takes: a checked header or sketch with an observation model (``observe`` and
``motor`` lines, :mod:`ldips.unlabeled.model`) and demonstrations that record
the states and the low-level commands but not the actions.
Returns: the program synthesized from the inferred actions, the per-row
posterior of every action, and the per-iteration log-likelihood
(:func:`ldips.unlabeled.em.learn`). The E-step is exact: each episode is a
hidden Markov model over actions whose transitions come from the current
program made probabilistic (:mod:`ldips.unlabeled.soft`), solved by
forward-backward (:mod:`ldips.unlabeled.hmm`); the M-step is ldips synthesis
on the most likely labels.
"""
