"""Hopp's axis representation (seed 001): maps, inverses, derivatives, mode rule."""
from __future__ import annotations

import math

import numpy as np
import pytest
from mpmath import mp

from reference.geometry import axis as hopp
from reference.numerics.arith import F64, MP


@pytest.mark.parametrize("mode", [hopp.PHI_THETA, hopp.XI_ETA])
def test_frame_is_orthonormal_and_right_handed(mode):
    n, xp, yp = hopp.orientation(mode, 0.7, 1.1, F64)
    F = np.array([xp, yp, n]).T
    np.testing.assert_allclose(F.T @ F, np.eye(3), atol=1e-15)
    assert np.linalg.det(F) == pytest.approx(1.0)


@pytest.mark.parametrize("mode", [hopp.PHI_THETA, hopp.XI_ETA])
@pytest.mark.parametrize("direction", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, 0, 1], [0.2, -0.5, 0.8]])
def test_angles_invert_the_direction_map(mode, direction):
    d = np.array(direction, float) / np.linalg.norm(direction)
    t1, t2 = hopp.angles_from_direction(mode, d)
    n, _, _ = hopp.orientation(mode, t1, t2, F64)
    np.testing.assert_allclose(n, d, atol=1e-15)


@pytest.mark.parametrize("mode", [hopp.PHI_THETA, hopp.XI_ETA])
def test_axis_derivatives_match_numerical_differentiation(mode):
    with mp.workdps(50):
        q = [mp.mpf("0.7"), mp.mpf("1.1"), mp.mpf("0.3"), mp.mpf("-0.4")]
        a, n, da, dn, d2a, d2n = hopp.axis_derivatives(mode, q, MP)
        h = mp.mpf(10) ** -20
        for j in range(4):
            qp, qm = list(q), list(q)
            qp[j] += h
            qm[j] -= h
            ap, np_, dap, dnp, _, _ = hopp.axis_derivatives(mode, qp, MP)
            am, nm, dam, dnm, _, _ = hopp.axis_derivatives(mode, qm, MP)
            for i in range(3):
                assert abs((ap[i] - am[i]) / (2 * h) - da[i, j]) < 1e-30
                assert abs((np_[i] - nm[i]) / (2 * h) - dn[i, j]) < 1e-30
                for k in range(4):
                    assert abs((dap[i, k] - dam[i, k]) / (2 * h) - d2a[i, k, j]) < 1e-30
                    assert abs((dnp[i, k] - dnm[i, k]) / (2 * h) - d2n[i, k, j]) < 1e-30


def test_axis_point_is_nearest_the_origin():
    a, n, *_ = hopp.axis_derivatives(hopp.PHI_THETA, [0.7, 1.1, 0.3, -0.4], F64)
    assert abs(np.dot(a, n)) < 1e-15


def test_mode_choice_and_switch_thresholds_are_separated():
    assert hopp.choose_mode([0, 0, 1]) == hopp.XI_ETA
    assert hopp.choose_mode([1, 0, 0]) == hopp.PHI_THETA
    assert hopp.choose_mode([0, 1, 0]) in (hopp.PHI_THETA, hopp.XI_ETA)
    # 29° from +z: φ-θ must switch; after switching, the ξ-η sine is far from 0.5
    d = [math.sin(math.radians(29)), 0, math.cos(math.radians(29))]
    assert hopp.needs_switch(hopp.PHI_THETA, d)
    assert hopp.mode_sine(hopp.XI_ETA, d) > 0.85
    # 31° from +z stays in φ-θ mode
    d = [math.sin(math.radians(31)), 0, math.cos(math.radians(31))]
    assert not hopp.needs_switch(hopp.PHI_THETA, d)
