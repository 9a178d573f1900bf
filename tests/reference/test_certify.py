"""Krawczyk enclosures and the positive-definiteness test on systems with known zeros."""
from __future__ import annotations

import numpy as np
from mpmath import iv, mp

from reference.fitting.certify import interval_cholesky_pd, krawczyk


def _system_from(f, jac):
    def system(q, order):
        F = np.array(f(q), dtype=object)
        J = np.array(jac(q), dtype=object) if order >= 2 else None
        return None, F, J

    return system


def test_enclosure_contains_the_exact_zero_and_is_tight():
    # F = grad of E = (x² − 2)²/4 + (y − x)²/2 : zero at x = y = √2
    f = lambda q: [q[0] * (q[0] ** 2 - 2) - (q[1] - q[0]), q[1] - q[0]]
    jac = lambda q: [[3 * q[0] ** 2 - 2 + 1, -1], [-1, 1]]
    with mp.workdps(40):
        iv.prec = mp.prec
        c = [mp.sqrt(2) + mp.mpf(10) ** -30, mp.sqrt(2) - mp.mpf(10) ** -31]
        enc = krawczyk(_system_from(f, jac), c, [1, 1], [[0, 1]])
        assert enc.success and enc.positive_definite
        for lo, hi in zip(enc.lo, enc.hi):
            assert lo <= mp.sqrt(2) <= hi
            assert hi - lo < mp.mpf(10) ** -28


def test_a_saddle_is_enclosed_but_not_positive_definite():
    # E = x²/2 − y²/2 has a stationary point at 0 that is not a minimum
    f = lambda q: [q[0], -q[1]]
    jac = lambda q: [[1, 0], [0, -1]]
    with mp.workdps(30):
        iv.prec = mp.prec
        enc = krawczyk(_system_from(f, jac), [mp.mpf(10) ** -20, mp.mpf(0)], [1, 1], [[0, 1]])
        assert enc.success
        assert not enc.positive_definite
        assert "not positive definite" in enc.message


def test_no_zero_in_reach_fails_honestly():
    # F = x² + 1 has no real zero
    f = lambda q: [q[0] ** 2 + 1]
    jac = lambda q: [[2 * q[0]]]
    with mp.workdps(30):
        iv.prec = mp.prec
        enc = krawczyk(_system_from(f, jac), [mp.mpf("0.001")], [1], [[0]])
        assert not enc.success


def test_interval_cholesky_decides_positive_definiteness():
    with mp.workdps(30):
        iv.prec = mp.prec
        A = [[iv.mpf([3.9, 4.1]), iv.mpf(1)], [iv.mpf(1), iv.mpf([2.9, 3.1])]]
        assert interval_cholesky_pd(A)
        B = [[iv.mpf(1), iv.mpf(2)], [iv.mpf(2), iv.mpf(1)]]
        assert not interval_cholesky_pd(B)
        # straddling singularity cannot be proved definite
        C = [[iv.mpf([-0.1, 1]), iv.mpf(0)], [iv.mpf(0), iv.mpf(1)]]
        assert not interval_cholesky_pd(C)


def _fast_from(f, jac, wrong=None):
    """Fast evaluators for a toy system: F(c) in iv, J(X) as float64 intervals (or a wrong J)."""
    from reference.fitting.certify import FastEvaluators
    from reference.numerics.fastiv import fiv

    def gradient(c):
        return list(f([iv.mpf(x) for x in c]))

    def jacobian(box):
        J = np.array(jac([fiv(b) for b in box]), dtype=object) if wrong is None else np.array(wrong, dtype=float)
        return fiv(J)

    return FastEvaluators(gradient, jacobian)


def test_the_fast_route_encloses_the_same_zero():
    f = lambda q: [q[0] * (q[0] ** 2 - 2) - (q[1] - q[0]), q[1] - q[0]]
    jac = lambda q: [[3 * q[0] ** 2 - 2 + 1, -1], [-1, 1]]
    with mp.workdps(40):
        iv.prec = mp.prec
        c = [mp.sqrt(2) + mp.mpf(10) ** -30, mp.sqrt(2) - mp.mpf(10) ** -31]
        J0 = [[mp.mpf(5), -1], [-1, 1]]
        enc = krawczyk(_system_from(f, jac), c, [1, 1], [[0, 1]], J_approx=J0, fast=_fast_from(f, jac))
        assert enc.success and enc.positive_definite and enc.method == "fast"
        for lo, hi in zip(enc.lo, enc.hi):
            assert lo <= mp.sqrt(2) <= hi
            assert hi - lo < mp.mpf(10) ** -28


def test_a_fast_jacobian_that_disagrees_with_the_hessian_is_not_trusted():
    # a J(X) far from the approximate Hessian would "verify" a wrong box: mpmath.iv decides instead
    f = lambda q: [q[0] ** 2 + 1]
    jac = lambda q: [[2 * q[0]]]
    with mp.workdps(30):
        iv.prec = mp.prec
        enc = krawczyk(_system_from(f, jac), [mp.mpf("0.001")], [1], [[0]], J_approx=[[mp.mpf("0.002")]],
                       fast=_fast_from(f, jac, wrong=[[1e6]]))
        assert not enc.success and enc.method == "iv"


def test_the_fast_route_never_declares_a_saddle_a_minimum():
    f = lambda q: [q[0], -q[1]]
    jac = lambda q: [[1, 0], [0, -1]]
    with mp.workdps(30):
        iv.prec = mp.prec
        enc = krawczyk(_system_from(f, jac), [mp.mpf(10) ** -20, mp.mpf(0)], [1, 1], [[0, 1]],
                       J_approx=[[mp.mpf(1), 0], [0, mp.mpf(-1)]], fast=_fast_from(f, jac))
        assert enc.success and not enc.positive_definite and enc.method == "iv"


def test_the_fast_route_encloses_the_zero_of_a_lagrange_system():
    # x² + y² on xy = ¼: F = (2x + μy, 2y + μx, xy − ¼), zero (½, ½, −2); J has a zero diagonal entry, and
    # the approximate J (evaluated elsewhere, in other arithmetic) is off by 1e-13 in the constraint's gradient
    f = lambda q: [2 * q[0] + q[2] * q[1], 2 * q[1] + q[2] * q[0], q[0] * q[1] - mp.mpf(1) / 4]
    jac = lambda q: [[2, q[2], q[1]], [q[2], 2, q[0]], [q[1], q[0], 0]]
    zero = (mp.mpf("0.5"), mp.mpf("0.5"), mp.mpf(-2))
    with mp.workdps(40):
        iv.prec = mp.prec
        c = [zero[0] + mp.mpf(10) ** -30, zero[1] - mp.mpf(10) ** -31, zero[2] + mp.mpf(10) ** -30]
        J0 = jac(c)
        for i in range(2):
            J0[i][2] = J0[2][i] = J0[i][2] * (1 + mp.mpf("1e-13"))
        enc = krawczyk(_system_from(f, jac), c, [1, 1, 1], [], J_approx=J0, fast=_fast_from(f, jac))
        assert enc.success and enc.method == "fast"
        for lo, hi, x in zip(enc.lo, enc.hi, zero):
            assert lo <= x <= hi


def test_the_guard_scales_a_multiplier_row_by_its_largest_entry():
    from reference.fitting.certify import _guard_scales

    A = np.array([[4.0, 0.0, 6.0], [0.0, 9.0, -1.5], [6.0, -1.5, 0.0]])
    # √4, √9, and for the zero diagonal max(6/2, 1.5/3) = 3
    np.testing.assert_array_equal(_guard_scales(A), [2.0, 3.0, 3.0])
    np.testing.assert_array_equal(_guard_scales(np.zeros((2, 2))), [1e-150, 1e-150])
