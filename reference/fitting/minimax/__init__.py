"""Certified fits by the ISO GPS associations other than least squares.

The minimum-zone (Chebyshev), minimum-circumscribed and maximum-inscribed
criteria: the optimum is decided by a finite set of contact points, so each
feature's module finds the contacts, encloses the solution of their equations
and proves the optimality conditions in interval or exact arithmetic
(:mod:`reference.fitting.minimax.common` holds what they share).
"""
