"""Arithmetic: the backends (float64, mpmath, intervals, MPFR, Arb), float64 interval arrays, exact decimal input and output."""
