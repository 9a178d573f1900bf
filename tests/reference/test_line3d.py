"""line3d: constructed fits of known answer, mode switching, failure sentences."""
from __future__ import annotations

import math

import numpy as np
import pytest
from mpmath import mp

from reference.geometry import axis as hopp
from reference.errors import DegenerateDataError, InputError
from reference.fitting.fit import fit

from .constructed import (FRAMES, assert_within_bound, foot_on_line, mp_unit, same_sign_as, solve_from,
                          symmetric_levels)

C = ("12.5", "-3.25", "7.75")
LEVELS = [(t, [("0.01", "0.02"), ("0.015", "-0.005")]) for t in ("-2", "-0.5", "1", "2.5")]


@pytest.mark.parametrize("frame", sorted(FRAMES))
def test_symmetric_points_give_the_known_line_with_honest_bounds(frame):
    d = FRAMES[frame][0]
    pts = symmetric_levels(C, FRAMES[frame], LEVELS)
    r = fit("line3d", pts)
    assert r.status == "certified"
    assert r.certified_digits >= 30
    with mp.workdps(60):
        c0 = r.internal["c0"]
        exact_point, _ = foot_on_line(c0, C, d)
        exact_dir = same_sign_as(r.parameters["direction"], mp_unit(d))
        assert_within_bound(r.parameters["point"], r.bounds["point"], exact_point, "point")
        assert_within_bound(r.parameters["direction"], r.bounds["direction"], exact_dir, "direction")


def test_points_exactly_on_a_random_line_fit_with_zero_residual():
    rng = np.random.default_rng(5)
    d = rng.standard_normal(3)
    d /= np.linalg.norm(d)
    t = rng.uniform(-10, 10, 20)
    pts = np.array([100.0, -40.0, 7.0]) + t[:, None] * d
    r = fit("line3d", pts.tolist())
    assert r.status == "certified"
    got = np.array([float(x) for x in r.parameters["direction"]])
    assert min(np.linalg.norm(got - d), np.linalg.norm(got + d)) < 1e-12
    assert float(r.rms_residual) < 1e-12


def test_published_direction_has_its_largest_component_positive():
    pts = symmetric_levels(C, ((-1, -2, -6), (2, -1, 0), (6, 12, -5)), LEVELS)
    r = fit("line3d", pts)
    d = [float(x) for x in r.parameters["direction"]]
    assert d[int(np.argmax(np.abs(d)))] > 0


def test_iteration_crosses_the_mode_threshold_and_reaches_the_certified_line():
    # the answer is the z axis (the pole of φ-θ mode); the start is 50° away, in φ-θ mode
    pts = symmetric_levels(C, FRAMES["z"], LEVELS)
    start = {"point": [12.5, -3.25, 7.75], "direction": [math.sin(math.radians(50)), 0, math.cos(math.radians(50))]}
    sol, feat, X, _ = solve_from("line3d", pts, start)
    phases = [s.phase for s in sol.trace]
    assert "mode-switch" in phases
    assert sol.trace[0].mode == hopp.PHI_THETA and sol.chart.mode == hopp.XI_ETA
    assert sol.converged
    r = fit("line3d", pts)
    assert r.status == "certified"
    got = feat.orient(feat.canonical_f64(sol.q, sol.chart))["direction"]
    np.testing.assert_allclose(got, [float(x) for x in r.parameters["direction"]], atol=1e-12)


def test_too_few_points_is_rejected():
    with pytest.raises(InputError, match=r"^a line3d needs at least 2 points, got 1$"):
        fit("line3d", [[1, 2, 3]])


def test_coincident_points_are_rejected():
    with pytest.raises(DegenerateDataError, match=r"^all points coincide, so no line is defined$"):
        fit("line3d", [[1, 2, 3]] * 5)


def test_points_exactly_on_a_line_give_a_zero_residual_sigma():
    # float64 sums of P = |x − a|² − h² cancel and can round below zero on such data
    rng = np.random.default_rng(5)
    d = rng.standard_normal(3)
    t = rng.uniform(-10, 10, 20)
    r = fit("line3d", (np.array([100.0, -40.0, 7.0]) + t[:, None] * d / np.linalg.norm(d)).tolist())
    assert r.sigma_source == "residuals"
    assert 0 <= r.sigma < 1e-12


def test_residual_sigma_counts_two_noise_components_per_point():
    # isotropic noise of σ per coordinate: E[Σ P_i] ≈ (2n − 4) σ² at the fitted line
    rng = np.random.default_rng(11)
    n, sigma = 400, 0.01
    t = rng.uniform(-10, 10, n)
    pts = np.array([1.0, 2.0, 3.0]) + t[:, None] * np.array([0.6, 0.0, 0.8]) + sigma * rng.standard_normal((n, 3))
    r = fit("line3d", pts.tolist(), digits=16)
    # the mean of 798 squared normals has a relative standard deviation of 5 %
    assert r.sigma == pytest.approx(sigma, rel=0.1)
