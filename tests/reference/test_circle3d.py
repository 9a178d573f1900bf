"""circle3d: orthogonal and NIST's projected criterion, on data with known answers."""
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
from reference.datasets.suites import NIST_DIR

from .construct import frame, quaternion_matrix

CRITERIA = ["orthogonal", "projected"]
# integer in-plane offsets at distance 5 (Pythagorean triples)
RING5 = [(5, 0), (0, 5), (-5, 0), (0, -5), (3, 4), (-4, 3), (-3, -4), (4, -3)]


def exact_case(kind, perturbed=False):
    """(decimal-string points, exact centre, normal, radius as mpf) with a known exact answer.

    Unperturbed, the points lie on the circle.  Perturbed, they are moved
    radially by the factor 1 + 0.1 s_k and axially by 0.25 s_k (times the
    scale of the construction), with weights s_k that sum to zero over
    every subset whose in-plane directions sum to zero: each stationarity
    condition of both criteria is then a sum that cancels, so the circle
    stays the exact answer while the residuals are not zero.
    """
    D = Decimal
    c = [D(1), D(2), D(3)]
    k_rad, k_ax = (D("0.1"), D("0.25")) if perturbed else (D(0), D(0))
    if kind in ("x", "y", "z"):
        # normal along the axis ``kind``: offsets in the other two coordinates
        axis = {"x": 0, "y": 1, "z": 2}[kind]
        free = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[kind]
        pts = []
        for k, (u, w) in enumerate(RING5):
            sk = 1 if k < 4 else -1           # two groups of four equally spaced directions
            p = list(c)
            p[free[0]] += (1 + sk * k_rad) * u
            p[free[1]] += (1 + sk * k_rad) * w
            p[axis] += sk * k_ax
            pts.append(p)
        n = [0, 0, 0]
        n[axis] = 1
        return [[str(x) for x in p] for p in pts], [mp.mpf(v) for v in c], [mp.mpf(v) for v in n], mp.mpf(5)
    if kind == "45deg":
        # normal (1,1,0)/√2: positions a e_z + b (1,−1,0) with a² + 2b² = 9; the
        # directions of the first two and of the last four each sum to zero
        ab = [(3, 0), (-3, 0), (1, 2), (1, -2), (-1, 2), (-1, -2)]
        pts = []
        for k, (a, b) in enumerate(ab):
            sk = 2 if k < 2 else -1
            f, t = 1 + sk * k_rad, sk * k_ax
            pts.append([str(c[0] + f * b + t), str(c[1] - f * b + t), str(c[2] + f * a)])
        s = 1 / mp.sqrt(2)
        return pts, [mp.mpf(v) for v in c], [s, s, mp.mpf(0)], mp.mpf(3)
    if kind == "rational-rotation":
        M = quaternion_matrix(1, 2, 3, 4)      # |q|² = 30
        pts = []
        for k, (u, w) in enumerate(RING5):
            sk = 1 if k < 4 else -1
            loc = ((1 + sk * k_rad) * u, (1 + sk * k_rad) * w, sk * k_ax)
            pts.append([str(c[i] + sum(int(M[i, j]) * loc[j] for j in range(3))) for i in range(3)])
        n = [mp.mpf(int(M[i, 2])) / 30 for i in range(3)]
        return pts, [mp.mpf(v) for v in c], n, mp.mpf(150)
    raise ValueError(kind)


def _dist(published, exact):
    return [abs(mp.mpf(p) - e) for p, e in zip(published, exact)]


def assert_bounds_hold(res, center, normal, radius):
    """Every published entry is within its bound of the exact answer."""
    p, b = res.parameters, res.bounds
    pn = [mp.mpf(x) for x in p["normal"]]
    if sum(x * y for x, y in zip(pn, normal)) < 0:
        normal = [-x for x in normal]
    for name, exact in (("center", center), ("normal", normal)):
        for err, bound in zip(_dist(p[name], exact), b[name]):
            assert err <= mp.mpf(bound), (name, err, bound)
    assert abs(mp.mpf(p["radius"]) - radius) <= mp.mpf(b["radius"])


@pytest.mark.parametrize("criterion", CRITERIA)
@pytest.mark.parametrize("kind", ["x", "y", "z", "45deg", "rational-rotation"])
def test_points_on_a_circle_give_the_exact_circle_within_the_bounds(kind, criterion):
    with mp.workdps(50):
        pts, c, n, R = exact_case(kind)
        res = fit("circle3d", pts, criterion=criterion)
        assert res.status == "certified", res.message
        assert res.certified_digits >= 30
        assert_bounds_hold(res, c, n, R)
        assert mp.mpf(res.rms_residual) < mp.mpf(10) ** -30 * R


@pytest.mark.parametrize("criterion", CRITERIA)
@pytest.mark.parametrize("kind", ["z", "45deg", "rational-rotation"])
def test_exact_symmetric_perturbations_keep_the_circle_within_the_bounds(kind, criterion):
    with mp.workdps(50):
        pts, c, n, R = exact_case(kind, perturbed=True)
        res = fit("circle3d", pts, criterion=criterion)
        assert res.status == "certified", res.message
        assert res.certified_digits >= 30
        assert_bounds_hold(res, c, n, R)
        assert mp.mpf(res.rms_residual) > mp.mpf("0.1")   # far from a zero-residual fit


def symmetric_cloud(center, normal, R, eps, eta, m=12):
    """m equally spaced points, radial ±eps and axial ±eta alternating: (center, n, R) is the fit of both criteria.

    The even and the odd points are each equally spaced, so every first-order
    sum that could move the centre, tilt the normal or change the radius cancels.
    """
    n, u, w = frame(normal)
    t = 2 * np.pi * np.arange(m) / m + 0.3
    s = np.where(np.arange(m) % 2 == 0, 1.0, -1.0)
    X = (np.asarray(center, float) + ((R + s * eps) * np.cos(t))[:, None] * u
         + ((R + s * eps) * np.sin(t))[:, None] * w + (s * eta)[:, None] * n)
    return X, n


RANDOM_NORMAL = [0.31, -0.74, 0.6]


@pytest.mark.parametrize("criterion", CRITERIA)
@pytest.mark.parametrize("normal", [[1, 0, 1], [0, 1, 1], RANDOM_NORMAL])
def test_symmetric_perturbations_leave_the_constructed_circle(normal, criterion):
    center, R = np.array([120.0, -35.0, 8.0]), 7.5
    X, n = symmetric_cloud(center, normal, R, eps=0.05, eta=0.03)
    res = fit("circle3d", X.tolist(), criterion=criterion)
    assert res.status == "certified" and res.certified_digits >= 30
    p = res.parameters
    got_n = np.array(p["normal"], float)
    assert min(np.max(np.abs(got_n - n)), np.max(np.abs(got_n + n))) < 1e-12
    np.testing.assert_allclose(np.array(p["center"], float), center, rtol=0, atol=1e-11)
    assert abs(float(p["radius"]) - R) < 1e-11


def nonplanar_cloud(seed=3, m=20):
    rng = np.random.default_rng(seed)
    n, u, w = frame([0.2, 0.5, 0.84])
    t = rng.uniform(0, 2 * np.pi, m)
    X = (np.array([10.0, 20.0, -5.0]) + (6 + 0.05 * rng.standard_normal(m))[:, None] * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * w)
         + (0.8 * rng.standard_normal(m))[:, None] * n)
    return [[f"{x:.5f}" for x in row] for row in X]


def test_projected_and_orthogonal_fits_differ_on_nonplanar_data():
    pts = nonplanar_cloud()
    orth = fit("circle3d", pts)
    proj = fit("circle3d", pts, criterion="projected")
    assert orth.status == proj.status == "certified"
    # both report Σ d² of true 3-D distances; the orthogonal fit minimises it
    assert mp.mpf(orth.objective) < mp.mpf(proj.objective) * (1 - 1e-6)
    gap = abs(mp.mpf(orth.parameters["radius"]) - mp.mpf(proj.parameters["radius"]))
    assert gap > 1e3 * (mp.mpf(orth.bounds["radius"]) + mp.mpf(proj.bounds["radius"]))


def test_projected_fit_is_the_least_squares_plane_then_the_planar_circle():
    """Cross-check against an independent route: mpmath eigenvector, then a circle2d fit."""
    pts = nonplanar_cloud()
    proj = fit("circle3d", pts, criterion="projected")
    with mp.workdps(60):
        X = mp.matrix([[mp.mpf(x) for x in row] for row in pts])
        m = len(pts)
        cen = [sum(X[i, j] for i in range(m)) / m for j in range(3)]
        Y = mp.matrix([[X[i, j] - cen[j] for j in range(3)] for i in range(m)])
        E, Q = mp.eigsy(Y.T * Y)
        k = min(range(3), key=lambda i: E[i])
        n = [Q[j, k] for j in range(3)]
        pn = [mp.mpf(x) for x in proj.parameters["normal"]]
        if sum(a * b for a, b in zip(n, pn)) < 0:
            n = [-x for x in n]
        for a, b, bd in zip(n, pn, proj.bounds["normal"]):
            assert abs(a - b) <= mp.mpf(bd) + mp.mpf(10) ** -50
        others = [i for i in range(3) if i != k]
        basis = [[Q[j, i] for j in range(3)] for i in others]
        uv = [[mp.nstr(sum(Y[i, j] * b[j] for j in range(3)), 45) for b in basis] for i in range(m)]
    c2 = fit("circle2d", uv, digits=32)
    assert c2.status == "certified"
    assert abs(mp.mpf(c2.parameters["radius"]) - mp.mpf(proj.parameters["radius"])) < mp.mpf(10) ** -28
    with mp.workdps(60):
        cu, cw = (mp.mpf(x) for x in c2.parameters["center"])
        c3 = [cen[j] + cu * basis[0][j] + cw * basis[1][j] for j in range(3)]
        for a, b in zip(c3, proj.parameters["center"]):
            assert abs(a - mp.mpf(b)) < mp.mpf(10) ** -27


NIST = NIST_DIR / "Circle3d"


def _last_digit_unit(s):
    s = s.strip()
    return mp.mpf(10) ** -(len(s.split(".")[1]) if "." in s else 0)


@pytest.mark.parametrize("stem", ["cir5", "cir7", "cir10", "cir20", "cir22", "cir25"])
def test_nist_circle3d_pairs_agree_with_the_projected_fit(stem):
    lines = (NIST / f"{stem}.ds").read_text().split("\n")
    pts = [ln.split("\t") for ln in lines[1 : int(lines[0]) + 1]]
    ref = (NIST / f"{stem}.fit").read_text().split()
    res = fit("circle3d", pts, criterion="projected", digits=25)
    assert res.status == "certified"
    p = res.parameters
    with mp.workdps(40):
        got = [mp.mpf(x) for x in p["center"] + p["normal"]] + [2 * mp.mpf(p["radius"])]
        if sum(got[3 + i] * mp.mpf(ref[3 + i]) for i in range(3)) < 0:
            got[3:6] = [-x for x in got[3:6]]
        for g, r in zip(got, ref):
            # NIST computed at 60 digits and printed about 20: a few units in its last digit
            assert abs(g - mp.mpf(r)) <= 3 * _last_digit_unit(r), (stem, r, g)


def test_projected_jacobian_matches_numerical_differentiation_of_F():
    feat = get_feature("circle3d", "projected")
    rng = np.random.default_rng(5)
    X64 = rng.uniform(-2.5, 2.5, size=(12, 3))
    for mode in (hopp.PHI_THETA, hopp.XI_ETA):
        chart = Chart(mode)
        with mp.workdps(60):
            X = MP.array([[repr(float(x)) for x in r] for r in X64])
            q = [mp.mpf(x) for x in ("0.7", "1.1", "0.3", "-0.2", "0.4", "1.8")]
            _, Fv, J = feat.system(q, chart, X, MP, 2)
            h = mp.mpf(10) ** -20
            scale = max(abs(x) for x in J.flatten()) + 1
            for j in range(6):
                qp, qm = list(q), list(q)
                qp[j] += h
                qm[j] -= h
                col = (feat.system(qp, chart, X, MP, 1)[1] - feat.system(qm, chart, X, MP, 1)[1]) / (2 * h)
                for i in range(6):
                    assert abs(J[i, j] - col[i]) < mp.mpf(10) ** -30 * scale
            # the J blocks above the diagonal vanish identically
            assert all(J[i, j] == 0 for i in range(3) for j in range(3, 6))


@pytest.mark.parametrize("mode", [hopp.PHI_THETA, hopp.XI_ETA])
def test_projected_system_equals_its_composition_from_plane_and_cylinder_terms(mode):
    from reference.geometry.circle3d import composed_system

    feat = get_feature("circle3d", "projected")
    chart = Chart(mode)
    X64 = np.random.default_rng(8).uniform(-2.5, 2.5, size=(9, 3))
    with mp.workdps(50):
        X = MP.array([[repr(float(x)) for x in r] for r in X64])
        q = [mp.mpf(x) for x in ("-0.4", "0.8", "0.2", "0.6", "-0.1", "2.2")]
        E, Fv, J = feat.system(q, chart, X, MP, 2)
        E2, F2, J2 = composed_system(q, chart, X, MP, 2)
        tol = mp.mpf(10) ** -45
        assert abs(E - E2) < tol * E
        assert all(abs(a - b) < tol * (1 + abs(b)) for a, b in zip(Fv, F2))
        assert all(abs(a - b) < tol * (1 + abs(b)) for a, b in zip(J.flatten(), J2.flatten()))


def test_projected_objective_is_the_sum_of_squared_3d_distances_with_exact_derivatives():
    feat = get_feature("circle3d", "projected")
    chart = Chart(hopp.XI_ETA)
    rng = np.random.default_rng(6)
    X64 = rng.uniform(-2.5, 2.5, size=(10, 3))
    with mp.workdps(60):
        X = MP.array([[repr(float(x)) for x in r] for r in X64])
        q = [mp.mpf(x) for x in ("0.5", "1.3", "-0.4", "0.25", "-0.6", "1.7")]
        E, g, H = feat.objective(q, chart, X, MP, 2)
        E_sys, _, _ = feat.system(q, chart, X, MP, 0)
        assert abs(E - E_sys) < mp.mpf(10) ** -50 * E
        d = feat.residuals(q, chart, X, MP)
        assert abs(sum(x**2 for x in d) - E) < mp.mpf(10) ** -50 * E
        h = mp.mpf(10) ** -20
        for j in range(6):
            qp, qm = list(q), list(q)
            qp[j] += h
            qm[j] -= h
            gp = feat.objective(qp, chart, X, MP, 1)
            gm = feat.objective(qm, chart, X, MP, 1)
            assert abs((gp[0] - gm[0]) / (2 * h) - g[j]) < mp.mpf(10) ** -30 * (abs(E) + 1)
            for i in range(6):
                assert abs((gp[1][i] - gm[1][i]) / (2 * h) - H[i, j]) < mp.mpf(10) ** -30 * (abs(E) + 1)


@pytest.mark.parametrize("criterion", CRITERIA)
def test_mixed_derivatives_match_numerical_differentiation_in_the_data(criterion):
    feat = get_feature("circle3d", criterion)
    params = {"center": np.array([0.1, 0.2, -0.1]), "normal": np.array([0.2, 0.3, 0.9]), "radius": 1.5}
    chart = feat.chart_for(params)
    q = feat.from_canonical(params, chart)
    X = np.random.default_rng(7).uniform(-2.5, 2.5, size=(6, 3))
    Bm = feat.mixed(q, chart, X)
    with mp.workdps(40):
        qm = [mp.mpf(float(x)) for x in q]
        h = mp.mpf(10) ** -15
        for i in (0, 3):
            for d in range(3):
                Xp = MP.array([[repr(float(x)) for x in r] for r in X])
                Xm = MP.array([[repr(float(x)) for x in r] for r in X])
                Xp[i, d] += h
                Xm[i, d] -= h
                num = (feat.system(qm, chart, Xp, MP, 1)[1] - feat.system(qm, chart, Xm, MP, 1)[1]) / (2 * h)
                np.testing.assert_allclose(Bm[i, :, d], np.array(num, float), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("criterion", CRITERIA)
def test_renormalize_switches_mode_near_the_pole_and_keeps_the_circle(criterion):
    feat = get_feature("circle3d", criterion)
    d = [math.sin(math.radians(20)), 0.0, math.cos(math.radians(20))]
    params = {"center": np.array([0.5, -0.3, 0.2]), "normal": np.array(d), "radius": 2.0}
    chart = Chart(hopp.PHI_THETA)
    q = feat.from_canonical(params, chart)
    q2, chart2 = feat.renormalize(q, chart)
    assert chart2.mode == hopp.XI_ETA
    back = feat.canonical_f64(q2, chart2)
    for k in ("center", "normal", "radius"):
        np.testing.assert_allclose(back[k], params[k], atol=1e-14)
    # far from the pole nothing changes
    q3, chart3 = feat.renormalize(q2, chart2)
    assert chart3 == chart2 and np.array_equal(q3, q2)


def test_float_solver_crosses_the_mode_threshold():
    """A start 35° from +z in φ-θ mode on a circle normal to z must switch mode on the way."""
    feat = get_feature("circle3d")
    pts, *_ = exact_case("z")
    X = np.array(pts, float) - np.mean(np.array(pts, float), axis=0)
    d = [math.sin(math.radians(35)), 0.0, math.cos(math.radians(35))]
    chart = Chart(hopp.PHI_THETA)
    q0 = feat.from_canonical({"center": np.zeros(3), "normal": np.array(d), "radius": 4.0}, chart)
    sol = feat.solve_float(X, q0, chart, feat.scales(q0, 5.0))
    assert sol.converged and sol.chart.mode == hopp.XI_ETA
    assert any(s.phase == "mode-switch" for s in sol.trace)
    got = feat.canonical_f64(sol.q, sol.chart)
    assert abs(abs(got["normal"][2]) - 1) < 1e-12 and abs(got["radius"] - 5) < 1e-12


def test_fit_is_invariant_under_a_rigid_motion():
    pts = np.array(nonplanar_cloud(seed=11), float)
    Q = np.array(quaternion_matrix(2, -1, 3, 1), float) / 15
    t = np.array([250.0, -40.0, 13.0])
    moved = pts @ Q.T + t
    a = fit("circle3d", pts.tolist(), digits=20)
    b = fit("circle3d", moved.tolist(), digits=20)
    pa, pb = a.parameters, b.parameters
    np.testing.assert_allclose(np.array(pa["center"], float) @ Q.T + t, np.array(pb["center"], float), atol=1e-10)
    na, nb = np.array(pa["normal"], float) @ Q.T, np.array(pb["normal"], float)
    assert min(np.max(np.abs(na - nb)), np.max(np.abs(na + nb))) < 1e-11
    assert abs(float(pa["radius"]) - float(pb["radius"])) < 1e-11


@pytest.mark.parametrize("criterion", CRITERIA)
def test_sigma_from_residuals_counts_two_noise_components_per_point(criterion):
    """Isotropic coordinate noise σ puts two components into each squared distance to a space curve."""
    rng = np.random.default_rng(12)
    n, u, w = frame([0.3, 0.2, 0.9])
    t = rng.uniform(0, 2 * np.pi, 150)
    X = 5 * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * w) + 0.01 * rng.standard_normal((150, 3))
    res = fit("circle3d", X.tolist(), criterion=criterion, digits=15)
    assert res.sigma_source == "residuals"
    assert res.sigma == pytest.approx(0.01, rel=0.1)


@pytest.mark.parametrize("criterion", CRITERIA)
def test_too_few_points_is_rejected(criterion):
    with pytest.raises(InputError, match=r"^a circle3d needs at least 3 points, got 2$"):
        fit("circle3d", [[0, 0, 0], [1, 0, 0]], criterion=criterion)


@pytest.mark.parametrize("criterion", CRITERIA)
def test_collinear_points_are_rejected(criterion):
    with pytest.raises(DegenerateDataError, match=r"^the points are collinear, so no circle is defined$"):
        fit("circle3d", [[0, 0, 0], [1, 2, 3], [2, 4, 6], [-1, -2, -3]], criterion=criterion)
