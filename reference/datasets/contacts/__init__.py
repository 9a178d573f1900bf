"""Datasets by construction for the contact-based criteria.

The counterpart of the null-space method (:mod:`reference.datasets.generate`):
choose the true feature and zone, put contact points exactly on the boundaries
in a pattern whose optimality conditions hold with strictly positive
multipliers, every other point strictly inside by a margin; one module per
feature.
"""
