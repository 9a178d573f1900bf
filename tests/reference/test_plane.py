"""plane: constructed fits of known answer, mode switching, failure sentences."""
from __future__ import annotations

import math

import numpy as np
import pytest
from mpmath import mp

from reference.geometry import axis as hopp
from reference.errors import DegenerateDataError, InputError
from reference.fitting.fit import fit

from .constructed import FRAMES, assert_within_bound, combine, mp_unit, same_sign_as, solve_from

C = ("-30.5", "8.125", "41")


def _points(frame):
    # pairs mirrored across the plane through C spanned by u and w; normal d
    d, u, w = FRAMES[frame]
    pts = []
    grid = [("-2", "-1.5"), ("-1", "2"), ("0.5", "-0.5"), ("1.5", "1"), ("2", "-2"), ("-0.5", "0.5")]
    for k, (a, b) in enumerate(grid):
        off = ("0.01", "0.02", "0.005")[k % 3]
        for s in (1, -1):
            pts.append(combine(C, [(a, u), (b, w), (s * float(off), d)]))
    return pts


def _exact_foot(c0, normal):
    n = mp_unit(normal)
    diff = [mp.mpf(str(a)) - mp.mpf(b) for a, b in zip(c0, C)]
    t = sum(x * y for x, y in zip(diff, n))
    return [mp.mpf(str(a)) - t * ni for a, ni in zip(c0, n)]


@pytest.mark.parametrize("frame", sorted(FRAMES))
def test_mirrored_points_give_the_known_plane_with_honest_bounds(frame):
    d = FRAMES[frame][0]
    r = fit("plane", _points(frame))
    assert r.status == "certified"
    assert r.certified_digits >= 30
    with mp.workdps(60):
        exact_n = same_sign_as(r.parameters["normal"], mp_unit(d))
        assert_within_bound(r.parameters["normal"], r.bounds["normal"], exact_n, "normal")
        assert_within_bound(r.parameters["point"], r.bounds["point"], _exact_foot(r.internal["c0"], d), "point")


def test_points_exactly_on_a_random_plane_fit_with_zero_residual():
    rng = np.random.default_rng(7)
    n = rng.standard_normal(3)
    n /= np.linalg.norm(n)
    u = np.cross(n, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    w = np.cross(n, u)
    st = rng.uniform(-20, 20, (15, 2))
    pts = np.array([500.0, -200.0, 30.0]) + st[:, :1] * u + st[:, 1:] * w
    r = fit("plane", pts.tolist())
    assert r.status == "certified"
    got = np.array([float(x) for x in r.parameters["normal"]])
    assert min(np.linalg.norm(got - n), np.linalg.norm(got + n)) < 1e-12
    assert float(r.rms_residual) < 1e-12


def test_iteration_crosses_the_mode_threshold_and_reaches_the_certified_plane():
    pts = _points("z")        # normal along +z, the pole of φ-θ mode
    start = {"point": [-30.5, 8.125, 41], "normal": [math.sin(math.radians(50)), 0, math.cos(math.radians(50))]}
    sol, feat, X, _ = solve_from("plane", pts, start)
    assert "mode-switch" in [s.phase for s in sol.trace]
    assert sol.trace[0].mode == hopp.PHI_THETA and sol.chart.mode == hopp.XI_ETA
    assert sol.converged
    r = fit("plane", pts)
    assert r.status == "certified"
    got = feat.orient(feat.canonical_f64(sol.q, sol.chart))["normal"]
    np.testing.assert_allclose(got, [float(x) for x in r.parameters["normal"]], atol=1e-12)


def test_too_few_points_is_rejected():
    with pytest.raises(InputError, match=r"^a plane needs at least 3 points, got 2$"):
        fit("plane", [[1, 2, 3], [4, 5, 6]])


def test_collinear_points_are_rejected():
    with pytest.raises(DegenerateDataError, match=r"^the points are collinear, so no plane is defined$"):
        fit("plane", [[1, 2, 3], [2, 4, 6], ["3.5", 7, "10.5"], [-1, -2, -3]])
