"""torus: orthogonal fits on data with known answers, derivatives in the data, input checks."""
from __future__ import annotations

import math
from decimal import Decimal

import numpy as np
import pytest
from mpmath import mp

from reference.geometry import axis as hopp
from reference.numerics.arith import MP
from reference.errors import DegenerateDataError, InputError
from reference.fitting.fit import fit
from reference.geometry import get_feature
from reference.geometry.base import Chart

from .construct import frame, quaternion_matrix

# (cos, sin) pairs with exact decimal values (Pythagorean triples): products stay exact
UNIT = [tuple(Decimal(v) for v in pair) for pair in
        [("1", "0"), ("0", "1"), ("-1", "0"), ("0", "-1"), ("0.6", "0.8"), ("-0.8", "0.6"), ("-0.6", "-0.8"), ("0.8", "-0.6")]]


def _canonical_torus_points(perturbed, R=20, r=5):
    """Exact decimal points about the torus centred at 0 with normal e_z.

    Unperturbed: on the torus, three tube angles per ring angle.  Perturbed:
    four tube angles 90° apart at every ring angle, tube distance r + 0.5 for
    the ring angles 0°, 90°, 180°, 270° and r − 0.5 for the other four; each
    stationarity condition is then a sum over equally spaced directions with
    weights summing to zero, so the torus stays the exact answer.
    """
    pts = []
    for k, (cp, sp) in enumerate(UNIT):
        if perturbed:
            d = r + (Decimal("0.5") if k < 4 else Decimal("-0.5"))
            tubes = UNIT[:4]
        else:
            d = r
            tubes = (UNIT[k % 8], UNIT[(k + 3) % 8], UNIT[(k + 5) % 8])
        for ct, st in tubes:
            rho = R + d * ct
            pts.append((rho * cp, rho * sp, d * st))
    return pts


def exact_case(kind, perturbed=False):
    """(decimal-string points, exact centre, normal, R, r) with a known exact answer."""
    c = [Decimal(1), Decimal("-2.5"), Decimal(3)]
    base = _canonical_torus_points(perturbed)
    if kind in ("x", "y", "z"):
        # cyclic relabelling puts the normal on the axis ``kind``
        shift = {"z": 0, "x": 1, "y": 2}[kind]
        pts = [[p[(i - shift) % 3] for i in range(3)] for p in base]
        n = [0] * 3
        n[{"x": 0, "y": 1, "z": 2}[kind]] = 1
        R, r = 20, 5
    elif kind == "rational-rotation":
        M = quaternion_matrix(3, 1, -2, 1)      # |q|² = 15
        pts = [[sum(int(M[i, j]) * p[j] for j in range(3)) for i in range(3)] for p in base]
        n = [mp.mpf(int(M[i, 2])) / 15 for i in range(3)]
        R, r = 300, 75
    else:
        raise ValueError(kind)
    pts = [[str(x + ci) for x, ci in zip(p, c)] for p in pts]
    return pts, [mp.mpf(str(x)) for x in c], [mp.mpf(x) for x in n], mp.mpf(R), mp.mpf(r)


def assert_bounds_hold(res, center, normal, R, r):
    p, b = res.parameters, res.bounds
    pn = [mp.mpf(x) for x in p["normal"]]
    if sum(x * y for x, y in zip(pn, normal)) < 0:
        normal = [-x for x in normal]
    for name, exact in (("center", center), ("normal", normal)):
        for got, e, bound in zip(p[name], exact, b[name]):
            assert abs(mp.mpf(got) - e) <= mp.mpf(bound), (name, got, e, bound)
    assert abs(mp.mpf(p["major_radius"]) - R) <= mp.mpf(b["major_radius"])
    assert abs(mp.mpf(p["minor_radius"]) - r) <= mp.mpf(b["minor_radius"])


@pytest.mark.parametrize("kind", ["x", "y", "z", "rational-rotation"])
def test_points_on_a_torus_give_the_exact_torus_within_the_bounds(kind):
    with mp.workdps(50):
        pts, c, n, R, r = exact_case(kind)
        res = fit("torus", pts)
        assert res.status == "certified", res.message
        assert res.certified_digits >= 30
        assert_bounds_hold(res, c, n, R, r)


@pytest.mark.parametrize("kind", ["y", "rational-rotation"])
def test_exact_symmetric_perturbations_keep_the_torus_within_the_bounds(kind):
    with mp.workdps(50):
        pts, c, n, R, r = exact_case(kind, perturbed=True)
        res = fit("torus", pts)
        assert res.status == "certified", res.message
        assert res.certified_digits >= 30
        assert_bounds_hold(res, c, n, R, r)
        assert mp.mpf(res.rms_residual) > mp.mpf("0.4")   # far from a zero-residual fit


def torus_points(center, normal, R, r, ring, tube, tube_offsets=None):
    """Float points at ring angles × tube angles, tube distance r + offset per ring angle."""
    n, u, w = frame(normal)
    X = []
    for k, p in enumerate(ring):
        d = r + (0.0 if tube_offsets is None else tube_offsets[k])
        for t in tube:
            rho = R + d * math.cos(t)
            X.append(np.asarray(center) + rho * (math.cos(p) * u + math.sin(p) * w) + d * math.sin(t) * n)
    return np.array(X), n


@pytest.mark.parametrize("normal", [[1, 0, 1], [1, 1, 0], [0.31, -0.74, 0.6]])
def test_symmetric_perturbations_leave_the_constructed_torus(normal):
    """Tube distances r ± ε alternating over 8 equally spaced ring angles: every first-order sum cancels."""
    center, R, r = np.array([40.0, -12.0, 7.0]), 9.0, 2.5
    ring = 2 * np.pi * np.arange(8) / 8 + 0.2
    tube = 2 * np.pi * np.arange(4) / 4 + 0.4
    X, n = torus_points(center, normal, R, r, ring, tube, tube_offsets=[0.04 * (-1) ** k for k in range(8)])
    res = fit("torus", X.tolist())
    assert res.status == "certified" and res.certified_digits >= 30
    p = res.parameters
    got_n = np.array(p["normal"], float)
    assert min(np.max(np.abs(got_n - n)), np.max(np.abs(got_n + n))) < 1e-12
    np.testing.assert_allclose(np.array(p["center"], float), center, rtol=0, atol=1e-11)
    assert abs(float(p["major_radius"]) - R) < 1e-11
    assert abs(float(p["minor_radius"]) - r) < 1e-11


@pytest.mark.parametrize(
    "ring_deg, tube_deg",
    [((0, 100), (0, 360)), ((0, 360), (-60, 60)), ((10, 70), (-90, 90))],
    ids=["sector-100deg", "outer-band", "sector-60deg-outer-half"],
)
def test_partial_rings_are_recovered(ring_deg, tube_deg):
    center, normal, R, r = np.array([3.0, 1.0, -2.0]), [0.2, -0.4, 0.9], 20.0, 5.0
    ring = np.radians(np.linspace(*ring_deg, 7, endpoint=ring_deg[1] - ring_deg[0] < 360))
    tube = np.radians(np.linspace(*tube_deg, 5, endpoint=tube_deg[1] - tube_deg[0] < 360))
    X, n = torus_points(center, normal, R, r, ring, tube)
    res = fit("torus", X.tolist(), digits=20)
    assert res.status == "certified", res.message
    p = res.parameters
    got_n = np.array(p["normal"], float)
    assert min(np.max(np.abs(got_n - n)), np.max(np.abs(got_n + n))) < 1e-9
    np.testing.assert_allclose(np.array(p["center"], float), center, rtol=0, atol=1e-8)
    assert abs(float(p["major_radius"]) - R) < 1e-8 and abs(float(p["minor_radius"]) - r) < 1e-8


def test_mixed_derivatives_match_numerical_differentiation_in_the_data():
    feat = get_feature("torus")
    params = {"center": np.array([0.1, 0.2, -0.1]), "normal": np.array([0.2, 0.3, 0.9]),
              "major_radius": 3.0, "minor_radius": 0.7}
    chart = feat.chart_for(params)
    q = feat.from_canonical(params, chart)
    X = np.random.default_rng(9).uniform(-2.5, 2.5, size=(6, 3))
    Bm = feat.mixed(q, chart, X)
    with mp.workdps(40):
        qm = [mp.mpf(float(x)) for x in q]
        h = mp.mpf(10) ** -15
        for i in (1, 4):
            for d in range(3):
                Xp = MP.array([[repr(float(x)) for x in row] for row in X])
                Xm = MP.array([[repr(float(x)) for x in row] for row in X])
                Xp[i, d] += h
                Xm[i, d] -= h
                num = (feat.system(qm, chart, Xp, MP, 1)[1] - feat.system(qm, chart, Xm, MP, 1)[1]) / (2 * h)
                np.testing.assert_allclose(Bm[i, :, d], np.array(num, float), rtol=1e-9, atol=1e-9)


def test_signed_distance_is_positive_outside_the_tube():
    feat = get_feature("torus")
    params = {"center": np.zeros(3), "normal": np.array([0.0, 0.0, 1.0]), "major_radius": 3.0, "minor_radius": 1.0}
    chart = feat.chart_for(params)
    q = feat.from_canonical(params, chart)
    X = np.array([[5.0, 0, 0], [3.5, 0, 0], [0, 3.0, 1.5], [0, 0, 0]])
    with mp.workdps(30):
        d = feat.residuals([mp.mpf(float(x)) for x in q], chart, MP.array(X.tolist()), MP)
        expected = [1, -0.5, 0.5, 2]
        # q holds float64 angles, so the normal is e_z to 1e-16
        assert all(abs(a - b) < 1e-14 for a, b in zip(d, expected))


def test_renormalize_switches_mode_near_the_pole_and_keeps_the_torus():
    feat = get_feature("torus")
    d = [math.sin(math.radians(20)), 0.0, math.cos(math.radians(20))]
    params = {"center": np.array([0.5, -0.3, 0.2]), "normal": np.array(d), "major_radius": 4.0, "minor_radius": 1.0}
    q2, chart2 = feat.renormalize(feat.from_canonical(params, Chart(hopp.PHI_THETA)), Chart(hopp.PHI_THETA))
    assert chart2.mode == hopp.XI_ETA
    back = feat.canonical_f64(q2, chart2)
    for k in params:
        np.testing.assert_allclose(back[k], params[k], atol=1e-14)


def test_sigma_from_residuals_estimates_the_coordinate_noise():
    rng = np.random.default_rng(13)
    ring = rng.uniform(0, 2 * np.pi, 15)
    tube = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    X, _ = torus_points(np.zeros(3), [0.3, 0.2, 0.9], 6.0, 2.0, ring, tube)
    X = X + 0.01 * rng.standard_normal(X.shape)
    res = fit("torus", X.tolist(), digits=15)
    assert res.sigma_source == "residuals"
    assert res.sigma == pytest.approx(0.01, rel=0.1)


def test_fit_is_invariant_under_a_rigid_motion():
    rng = np.random.default_rng(14)
    ring = rng.uniform(0, 2 * np.pi, 10)
    tube = rng.uniform(0, 2 * np.pi, 4)
    X, _ = torus_points(np.array([1.0, 2.0, 3.0]), [0.5, -0.2, 0.8], 6.0, 1.5, ring, tube)
    X = X + 0.02 * rng.standard_normal(X.shape)
    Q = np.array(quaternion_matrix(2, -1, 3, 1), float) / 15
    t = np.array([-300.0, 45.0, 1200.0])
    a = fit("torus", X.tolist(), digits=20)
    b = fit("torus", (X @ Q.T + t).tolist(), digits=20)
    pa, pb = a.parameters, b.parameters
    np.testing.assert_allclose(np.array(pa["center"], float) @ Q.T + t, np.array(pb["center"], float), atol=1e-9)
    na, nb = np.array(pa["normal"], float) @ Q.T, np.array(pb["normal"], float)
    assert min(np.max(np.abs(na - nb)), np.max(np.abs(na + nb))) < 1e-11
    for k in ("major_radius", "minor_radius"):
        assert abs(float(pa[k]) - float(pb[k])) < 1e-11


def test_too_few_points_is_rejected():
    with pytest.raises(InputError, match=r"^a torus needs at least 7 points, got 6$"):
        fit("torus", [[i, i * i % 5, i % 3] for i in range(6)])


def test_collinear_points_are_rejected():
    with pytest.raises(DegenerateDataError, match=r"^the points are collinear, so no torus is defined$"):
        fit("torus", [[i, 2 * i, -i] for i in range(8)])


@pytest.mark.parametrize("seed", [0, 3])
def test_a_short_sector_reaches_the_true_minimum(seed):
    # 35° of the ring, tube all round: the principal-axis starts alone led to a
    # certified R ≈ 1 minimum with Σd² ≈ 2 instead of the truth's 1.6e-6
    from reference.fitting.fit import fit
    from reference.datasets.generate import construct, point_strings
    from reference.datasets.suites import example_design

    con = construct(example_design("torus", "orthogonal", seed=seed, n_points=18, extent_deg=35.0, residual=1e-4))
    truth_E = float(sum(r**2 for r in con.residuals))
    res = fit("torus", point_strings(con), digits=20)
    assert res.status == "certified"
    assert float(res.objective) <= 1.5 * truth_E
    assert abs(float(res.parameters["major_radius"]) - float(con.truth["major_radius"])) < 1e-3
