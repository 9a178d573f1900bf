"""The exact linear criteria (issue 15): ``height`` (line2d, plane, paraboloid) and ``squared_lengths``.

Every reference is checked against an answer computed without reference.fitting.linear: the
classical closed forms or the normal equations solved by mpmath at 100 digits in the data's own
frame (no centring), constructed data whose minimiser is known, and the covariance against finite
differences of whole refits.
"""
from __future__ import annotations

from decimal import Decimal

import numpy as np
import pytest
from mpmath import mp

from reference.errors import DegenerateDataError, UnknownFeatureError
from reference.fitting.fit import fit
from reference.geometry import CRITERIA, FEATURES, FIT_CRITERIA, FIT_FEATURES, get_feature

DPS = 100


def _noisy(rng, rows, decimals):
    return [[f"{v:.{decimals}f}" for v in row] for row in rows]


def _line_points(seed=1, n=25, offset=(0.0, 0.0)):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-20, 20, n)
    y = -0.7 * x + 3 + rng.normal(0, 0.02, n)
    return _noisy(rng, np.c_[x + offset[0], y + offset[1]], 4)


def _plane_points(seed=2, n=30, offset=(0.0, 0.0, 0.0)):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-10, 10, (n, 2))
    z = 1.3 * X[:, 0] - 0.2 * X[:, 1] + 7 + rng.normal(0, 0.01, n)
    return _noisy(rng, np.c_[X, z] + np.array(offset), 4)


def _paraboloid_points(seed=3, n=40, offset=(0.0, 0.0, 0.0)):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-4, 4, (n, 2))
    z = (0.05 * X[:, 0] ** 2 - 0.02 * X[:, 0] * X[:, 1] + 0.08 * X[:, 1] ** 2 + 0.4 * X[:, 0] - X[:, 1] + 2
         + rng.normal(0, 0.005, n))
    return _noisy(rng, np.c_[X, z] + np.array(offset), 4)


def _arc_points(dim, seed=4, n=30, arc=1.2, centre=None, radius=25.0, decimals=4):
    """Points on a partial arc (circle) or cap (sphere) with noise: where Kåsa's fit differs most."""
    rng = np.random.default_rng(seed)
    centre = np.zeros(dim) if centre is None else np.asarray(centre, float)
    if dim == 2:
        t = rng.uniform(0, arc, n)
        u = np.c_[np.cos(t), np.sin(t)]
    else:
        t, p = rng.uniform(0, arc, n), rng.uniform(0, 2 * np.pi, n)
        u = np.c_[np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)]
    return _noisy(rng, centre + (radius + rng.normal(0, 0.05, (n, 1))) * u, decimals)


def _mp_rows(points):
    return [[mp.mpf(v) for v in p] for p in points]


def _lstsq(rows, targets):
    """The normal equations solved by mpmath (LU) at the current precision: the independent minimiser."""
    A = mp.matrix(rows)
    b = mp.matrix(targets)
    return list(mp.lu_solve(A.T * A, A.T * b))


def _within(got, bounds, exact, digits=28):
    """Each published value lies within its bound of the exact one, and the bound gives ≥ ``digits`` digits."""
    for g, b, x, scale in zip(got, bounds, exact["values"], exact["scales"]):
        err = abs(mp.mpf(g) - x)
        # the oracle's own rounding at DPS digits is far below any published bound
        assert err <= mp.mpf(b) + mp.mpf(10) ** (10 - DPS) * scale, (g, x, b)
        assert mp.mpf(b) <= mp.mpf(10) ** -digits * scale, (g, b)


def _oriented(v):
    k = max(range(len(v)), key=lambda i: abs(v[i]))
    return [x if v[k] > 0 else -x for x in v]


def _foot(c0, normal, point_on):
    """The point of the hyperplane through ``point_on`` with unit ``normal`` nearest ``c0``."""
    h = sum((a - b) * n for a, b, n in zip(c0, point_on, normal))
    return [a - h * n for a, n in zip(c0, normal)]


def _c0(result):
    return [mp.mpf(str(c)) for c in result.internal["c0"]]


def test_the_new_criteria_are_registered_with_datasets_and_comparison():
    # the contact-based criteria of issue 14 follow the exact ones
    assert FIT_CRITERIA["line2d"][:2] == ("orthogonal", "height")
    assert FIT_CRITERIA["circle2d"][:3] == ("orthogonal", "squared_lengths", "quadratic_coefficients")
    assert FIT_CRITERIA["plane"][:2] == ("orthogonal", "height")
    assert FIT_CRITERIA["paraboloid"] == ("height",)
    assert "squared_lengths" in FIT_CRITERIA["sphere"] and "squared_lengths" in FIT_CRITERIA["circle2d"]
    # datasets, comparison and test runs too (issue 15, steps 3-4): the one registry
    assert FIT_FEATURES == FEATURES and FIT_CRITERIA == CRITERIA
    assert CRITERIA["paraboloid"] == ("height",) and "squared_lengths" in CRITERIA["sphere"]
    with pytest.raises(UnknownFeatureError,
                       match="available: orthogonal, directional, squared_lengths, quadratic_coefficients"):
        get_feature("sphere", "height")


def test_line2d_height_is_the_classical_regression_line_to_its_bounds():
    pts = _line_points()
    r = fit("line2d", pts, criterion="height")
    assert r.status == "certified" and r.certified_digits >= 28 and r.criterion == "height"
    with mp.workdps(DPS):
        X = _mp_rows(pts)
        n = len(X)
        mx, my = sum(p[0] for p in X) / n, sum(p[1] for p in X) / n
        a = sum((p[0] - mx) * (p[1] - my) for p in X) / sum((p[0] - mx) ** 2 for p in X)
        b = my - a * mx
        s = mp.sqrt(1 + a * a)
        direction = _oriented([1 / s, a / s])
        normal = [-a / s, 1 / s]
        point = _foot(_c0(r), normal, [mp.zero, b])
        extent = max(abs(v - c) for p in X for v, c in zip(p, _c0(r)))
        _within(r.parameters["direction"], r.bounds["direction"], {"values": direction, "scales": [1, 1]})
        _within(r.parameters["point"], r.bounds["point"],
                {"values": point, "scales": [max(extent, max(abs(v) for v in point))] * 2})
        S = sum((p[1] - a * p[0] - b) ** 2 for p in X)
        assert abs(mp.mpf(r.objective) - S) <= mp.mpf(10) ** -24 * S
    assert r.noise_in == ("y",)


def test_a_constructed_line_whose_height_minimiser_is_known():
    # pairs (x, 2x + 1 ± e) with the same ±e at every x: the height fit is y = 2x + 1 exactly
    pts = []
    for x, e in (("0.5", "0.03"), ("1.7", "0.011"), ("-2.25", "0.2"), ("4", "0.007")):
        y = 2 * Decimal(x) + 1
        pts += [[x, str(y + Decimal(e))], [x, str(y - Decimal(e))]]
    r = fit("line2d", pts, criterion="height")
    with mp.workdps(DPS):
        s = mp.sqrt(5)
        _within(r.parameters["direction"], r.bounds["direction"], {"values": [1 / s, 2 / s], "scales": [1, 1]})
        point = _foot(_c0(r), [-2 / s, 1 / s], [0, 1])
        _within(r.parameters["point"], r.bounds["point"], {"values": point, "scales": [1, 1]})
        E = 2 * sum(mp.mpf(e) ** 2 for e in ("0.03", "0.011", "0.2", "0.007"))
        assert abs(mp.mpf(r.objective) - E) <= mp.mpf(10) ** -24 * E


def test_plane_height_matches_the_normal_equations_in_the_data_frame():
    pts = _plane_points(offset=(1000.0, -2000.0, 50.0))
    r = fit("plane", pts, criterion="height")
    assert r.status == "certified" and r.certified_digits >= 28 and r.noise_in == ("z",)
    with mp.workdps(DPS):
        X = _mp_rows(pts)
        a, b, c = _lstsq([[p[0], p[1], 1] for p in X], [p[2] for p in X])
        s = mp.sqrt(1 + a * a + b * b)
        normal = [-a / s, -b / s, 1 / s]
        point = _foot(_c0(r), normal, [0, 0, c])
        _within(r.parameters["normal"], r.bounds["normal"], {"values": _oriented(normal), "scales": [1] * 3})
        scale = max(max(abs(v) for v in point), 10)
        _within(r.parameters["point"], r.bounds["point"], {"values": point, "scales": [scale] * 3})


def test_paraboloid_coefficients_match_the_normal_equations_in_the_data_frame():
    pts = _paraboloid_points(offset=(300.0, -120.0, 15.0))
    r = fit("paraboloid", pts, criterion="height")
    assert r.status == "certified" and r.certified_digits >= 28
    assert r.covariance_parameters == tuple(f"coefficients[{i}]" for i in range(6))
    with mp.workdps(DPS):
        X = _mp_rows(pts)
        p = _lstsq([[x * x, x * y, y * y, x, y, 1] for x, y, _ in X], [z for _, _, z in X])
        _within(r.parameters["coefficients"], r.bounds["coefficients"], {"values": p, "scales": [abs(v) for v in p]})
        S = sum((sum(c * q for c, q in zip(p, [x * x, x * y, y * y, x, y, 1])) - z) ** 2 for x, y, z in X)
        assert abs(mp.mpf(r.objective) - S) <= mp.mpf(10) ** -24 * S


def test_a_paraboloid_through_exact_points_is_recovered_exactly():
    # z = 0.25 x² − 0.5 xy + 2 y² + 3 x − y + 0.125 at a grid: the residuals vanish, the coefficients are exact
    P = ["0.25", "-0.5", "2", "3", "-1", "0.125"]
    pts = []
    for x in ("-1", "0", "1.5", "2"):
        for y in ("-2", "0.5", "1"):
            xv, yv = Decimal(x), Decimal(y)
            z = sum(Decimal(c) * q for c, q in zip(P, [xv * xv, xv * yv, yv * yv, xv, yv, 1]))
            pts.append([x, y, str(z)])
    r = fit("paraboloid", pts, criterion="height")
    assert [mp.mpf(v) for v in r.parameters["coefficients"]] == [mp.mpf(c) for c in P]
    assert r.bounds["coefficients"] == ["0"] * 6 and r.objective == "0.0"
    assert r.sigma == 0 and any("residuals vanish" in w for w in r.warnings)


@pytest.mark.parametrize("dim", [2, 3])
def test_squared_lengths_matches_seed_002_eq_49_and_41(dim):
    feature = "circle2d" if dim == 2 else "sphere"
    pts = _arc_points(dim, centre=[410.0, -75.0, 33.0][:dim])
    r = fit(feature, pts, criterion="squared_lengths")
    assert r.status == "certified" and r.certified_digits >= 28 and r.criterion == "squared_lengths"
    with mp.workdps(DPS):
        X = [mp.matrix(p) for p in _mp_rows(pts)]
        n = len(X)
        A = sum(X[1:], X[0]) / n
        Y = [x - A for x in X]
        M = sum((y * y.T for y in Y[1:]), Y[0] * Y[0].T)
        v = sum(((y.T * y)[0] * y for y in Y[1:]), (Y[0].T * Y[0])[0] * Y[0])
        C = A + mp.lu_solve(M, v) / 2                                   # eq. 49
        r2 = sum(((x - C).T * (x - C))[0] for x in X) / n               # eq. 41
        centre = list(C)
        _within(r.parameters["center"], r.bounds["center"],
                {"values": centre, "scales": [max(abs(c) for c in centre)] * dim})
        R = mp.sqrt(r2)
        _within([r.parameters["radius"]], [r.bounds["radius"]], {"values": [R], "scales": [R]})
        E = sum((((x - C).T * (x - C))[0] - r2) ** 2 for x in X)
        assert abs(mp.mpf(r.objective) - E) <= mp.mpf(10) ** -24 * E
    # on a 69° arc the algebraic circle is not the orthogonal one
    o = fit(feature, pts)
    assert abs(float(o.parameters["radius"]) - float(r.parameters["radius"])) > 1e-4


def _shifted(points, shift):
    """The points moved by ``shift`` in exact decimal arithmetic."""
    return [[str(Decimal(v) + Decimal(str(t))) for v, t in zip(p, shift)] for p in points]


@pytest.mark.parametrize("feature, criterion, pts", [
    ("line2d", "height", _line_points()),
    ("plane", "height", _plane_points()),
    ("circle2d", "squared_lengths", _arc_points(2)),
    ("sphere", "squared_lengths", _arc_points(3)),
])
def test_a_translation_moves_positions_and_keeps_directions_and_radii(feature, criterion, pts):
    # height is not rotation invariant (vertical offsets); a translation maps the minimiser to its translate
    shift = (512.25, -1033.5, 77.75)
    a = fit(feature, pts, criterion=criterion)
    b = fit(feature, _shifted(pts, shift), criterion=criterion)
    with mp.workdps(60):
        for name, val in a.parameters.items():
            vals = val if isinstance(val, list) else [val]
            other = b.parameters[name] if isinstance(val, list) else [b.parameters[name]]
            tol = [mp.mpf(x) + mp.mpf(y) for x, y in zip(
                a.bounds[name] if isinstance(val, list) else [a.bounds[name]],
                b.bounds[name] if isinstance(val, list) else [b.bounds[name]])]
            if name == "center":
                for u, v, s, t in zip(vals, other, shift, tol):
                    assert abs(mp.mpf(v) - mp.mpf(u) - mp.mpf(s)) <= t + mp.mpf("1e-25")
            elif name == "point":
                # both points lie on the same translated line/plane: their difference is ⟂ the normal
                key = "normal" if feature == "plane" else "direction"
                d = [mp.mpf(v) - mp.mpf(u) - mp.mpf(s) for u, v, s in zip(vals, other, shift)]
                u = [mp.mpf(x) for x in a.parameters[key]]
                normal = u if feature == "plane" else [-u[1], u[0]]
                assert abs(sum(x * y for x, y in zip(d, normal))) <= mp.mpf("1e-25")
            else:
                for u, v, t in zip(vals, other, tol):
                    assert abs(mp.mpf(v) - mp.mpf(u)) <= t


def test_a_translated_paraboloid_is_the_same_surface():
    shift = (512.25, -1033.5, 77.75)
    a = fit("paraboloid", _paraboloid_points(), criterion="height")
    b = fit("paraboloid", _shifted(_paraboloid_points(), shift), criterion="height")
    with mp.workdps(60):
        p = [mp.mpf(v) for v in a.parameters["coefficients"]]
        q = [mp.mpf(v) for v in b.parameters["coefficients"]]
        for x, y in ((0, 0), (1.5, -2), (-3, 3.25)):
            fa = sum(c * t for c, t in zip(p, [x * x, x * y, y * y, x, y, 1]))
            X, Y = x + mp.mpf(shift[0]), y + mp.mpf(shift[1])
            fb = sum(c * t for c, t in zip(q, [X * X, X * Y, Y * Y, X, Y, 1])) - mp.mpf(shift[2])
            assert abs(fa - fb) <= mp.mpf("1e-20")


def _flat(result, c0=None):
    """The canonical values in one list; a line's point re-taken as the foot of the fixed origin ``c0``.

    (A refit of perturbed points has its own frame origin, the rounded centroid; the covariance is that of
    the foot of the reference's origin.)
    """
    out = []
    for name in result.parameters:
        v = result.parameters[name]
        vals = [mp.mpf(x) for x in (v if isinstance(v, list) else [v])]
        if name == "point":
            u = [mp.mpf(x) for x in result.parameters["direction"]]
            vals = _foot(c0, [-u[1], u[0]], vals)
        out += vals
    return out


@pytest.mark.parametrize("feature, criterion, pts, noisy", [
    ("line2d", "height", _line_points(n=8), [1]),
    ("paraboloid", "height", _paraboloid_points(n=9), [2]),
    ("circle2d", "squared_lengths", _arc_points(2, n=7), [0, 1]),
    ("sphere", "squared_lengths", _arc_points(3, n=7), [0, 1, 2]),
])
def test_the_covariance_is_the_propagated_noise_of_whole_refits(feature, criterion, pts, noisy):
    """σ² Σ_i (∂c/∂x_i)(∂c/∂x_i)ᵀ over the noisy coordinates, by central differences of exact refits."""
    sigma = 0.01
    r = fit(feature, pts, criterion=criterion, sigma=sigma)
    h = mp.mpf("1e-12")
    with mp.workdps(60):
        c0 = _c0(r)
        m = len(_flat(r, c0))
        cov = mp.matrix(m, m)
        for i in range(len(pts)):
            for j in noisy:
                up = [list(p) for p in pts]
                dn = [list(p) for p in pts]
                up[i][j] = mp.nstr(mp.mpf(pts[i][j]) + h, 40)
                dn[i][j] = mp.nstr(mp.mpf(pts[i][j]) - h, 40)
                g = mp.matrix([(u - d) / (2 * h) for u, d in zip(_flat(fit(feature, up, criterion=criterion), c0),
                                                                  _flat(fit(feature, dn, criterion=criterion), c0))])
                cov += g * g.T
        cov *= sigma**2
        for a in range(m):
            for b in range(m):
                scale = mp.sqrt(cov[a, a] * cov[b, b])
                assert abs(r.covariance[a][b] - cov[a, b]) <= mp.mpf("1e-8") * scale + mp.mpf("1e-30"), (a, b)


@pytest.mark.parametrize("feature, criterion, pts, sentence", [
    ("line2d", "height", [["1", "2"], ["1", "3"], ["1", "5"]],
     "all points have the same x, so y as a function of x is not determined"),
    ("plane", "height", [["0", "0", "1"], ["1", "1", "2"], ["2", "2", "0"], ["3", "3", "1"]],
     "the points' (x, y) are collinear, so z as a function of x and y is not determined"),
    ("paraboloid", "height", [["1", "0", "1"], ["0", "1", "2"], ["-1", "0", "0"], ["0", "-1", "5"], ["0.6", "0.8", "1"],
                              ["0.8", "-0.6", "3"], ["-0.6", "0.8", "1"]],
     "the points' (x, y) lie on one conic (or fewer than six are distinct), so the six coefficients of z as a "
     "quadratic in x and y are not determined"),
    ("circle2d", "squared_lengths", [["0", "0"], ["1", "1"], ["2", "2"], ["3", "3"]],
     "the points are collinear, so no circle is defined"),
    ("sphere", "squared_lengths", [["0", "0", "0"], ["1", "0", "0"], ["0", "1", "0"], ["1", "1", "0"], ["2", "1", "0"]],
     "the points are coplanar, so no sphere is defined"),
])
def test_singular_normal_equations_are_one_sentence(feature, criterion, pts, sentence):
    with pytest.raises(DegenerateDataError) as e:
        fit(feature, pts, criterion=criterion)
    assert str(e.value) == sentence


# --- quadratic_coefficients (seed 002 §5.3): the smallest eigenvector of the moment matrix -------------------------
def _eigen_oracle(points):
    """Centre and radius from mpmath's eigsy at the current precision, W built from the decimals directly."""
    X = [mp.matrix(p) for p in _mp_rows(points)]
    n, d = len(X), len(X[0])
    A = sum(X[1:], X[0]) / n
    W = mp.matrix(d + 2, d + 2)
    for x in X:
        y = x - A
        w = mp.matrix([1] + list(y) + [(y.T * y)[0]])
        W += w * w.T
    E, Q = mp.eigsy(W)
    i = min(range(d + 2), key=lambda j: E[j])
    f = [Q[j, i] for j in range(d + 2)]
    f0, f1, f2 = f[0], f[1:-1], f[-1]
    centre = [a - b / (2 * f2) for a, b in zip(A, f1)]
    r = mp.sqrt((sum(b * b for b in f1) - 4 * f0 * f2) / (4 * f2 * f2))
    return centre, r


@pytest.mark.parametrize("dim", [2, 3])
def test_quadratic_coefficients_is_the_smallest_eigenvector_to_its_bounds(dim):
    feature = "circle2d" if dim == 2 else "sphere"
    pts = _arc_points(dim, centre=[410.0, -75.0, 33.0][:dim], seed=8)
    r = fit(feature, pts, criterion="quadratic_coefficients")
    assert r.status == "certified" and r.certified_digits >= 28 and r.criterion == "quadratic_coefficients"
    with mp.workdps(DPS):
        centre, R = _eigen_oracle(pts)
        _within(r.parameters["center"], r.bounds["center"],
                {"values": centre, "scales": [max(abs(c) for c in centre)] * dim})
        _within([r.parameters["radius"]], [r.bounds["radius"]], {"values": [R], "scales": [R]})
    # a third circle on a partial arc: neither the orthogonal nor the squared-lengths one
    for other in ("orthogonal", "squared_lengths"):
        o = fit(feature, pts, criterion=other)
        assert abs(float(o.parameters["radius"]) - float(r.parameters["radius"])) > 1e-4, other


def test_quadratic_coefficients_recovers_a_circle_through_exact_points():
    # centre (1, 2), radius 5 through eight lattice points: the smallest eigenvalue is 0
    pts = [[str(1 + a), str(2 + b)] for a, b in ((3, 4), (-3, 4), (3, -4), (-3, -4), (4, 3), (-4, -3), (5, 0), (0, -5))]
    r = fit("circle2d", pts, criterion="quadratic_coefficients")
    assert r.status == "certified" and r.certified_digits >= 28
    with mp.workdps(60):
        for v, b, x in zip(r.parameters["center"] + [r.parameters["radius"]],
                           r.bounds["center"] + [r.bounds["radius"]], [1, 2, 5]):
            assert abs(mp.mpf(v) - x) <= mp.mpf(b)


def test_quadratic_coefficients_is_translation_invariant_because_it_is_centred_at_the_mean():
    pts = _arc_points(3, seed=9)
    shift = (512.25, -1033.5, 77.75)
    a = fit("sphere", pts, criterion="quadratic_coefficients")
    b = fit("sphere", _shifted(pts, shift), criterion="quadratic_coefficients")
    with mp.workdps(60):
        for u, v, s, p, q in zip(a.parameters["center"], b.parameters["center"], shift, a.bounds["center"],
                                 b.bounds["center"]):
            assert abs(mp.mpf(v) - mp.mpf(u) - mp.mpf(s)) <= mp.mpf(p) + mp.mpf(q)
        assert abs(mp.mpf(a.parameters["radius"]) - mp.mpf(b.parameters["radius"])) <= \
            mp.mpf(a.bounds["radius"]) + mp.mpf(b.bounds["radius"])


@pytest.mark.parametrize("feature, pts", [
    ("circle2d", _arc_points(2, n=7, seed=10)),
    ("sphere", _arc_points(3, n=8, seed=10)),
])
def test_the_quadratic_coefficients_covariance_is_the_propagated_noise_of_whole_refits(feature, pts):
    sigma = 0.01
    r = fit(feature, pts, criterion="quadratic_coefficients", sigma=sigma)
    h = mp.mpf("1e-12")
    with mp.workdps(60):
        m = len(_flat(r))
        cov = mp.matrix(m, m)
        for i in range(len(pts)):
            for j in range(len(pts[0])):
                up = [list(p) for p in pts]
                dn = [list(p) for p in pts]
                up[i][j] = mp.nstr(mp.mpf(pts[i][j]) + h, 40)
                dn[i][j] = mp.nstr(mp.mpf(pts[i][j]) - h, 40)
                g = mp.matrix([(u - d) / (2 * h) for u, d in zip(
                    _flat(fit(feature, up, criterion="quadratic_coefficients")),
                    _flat(fit(feature, dn, criterion="quadratic_coefficients")))])
                cov += g * g.T
        cov *= sigma**2
        for a in range(m):
            for b in range(m):
                scale = mp.sqrt(cov[a, a] * cov[b, b])
                assert abs(r.covariance[a][b] - cov[a, b]) <= mp.mpf("1e-8") * scale, (a, b)


def test_collinear_points_have_no_quadratic_coefficients_circle():
    with pytest.raises(DegenerateDataError) as e:
        fit("circle2d", [["0", "0"], ["1", "1"], ["2", "2"], ["3", "3"]], criterion="quadratic_coefficients")
    assert str(e.value) == ("the smallest eigenvector has no |X|² term (f2 = 0 within its enclosure), so it "
                            "describes a line, not a circle")


def _two_clusters(eta):
    """Four points at (±1, ±0.1) and four at (±1 ± η, 0): the line y = 0 and the circle about 0 compete.

    The line's eigenvalue is Σ y² = 0.04; the circle's grows with η and passes it at η* ≈ 0.0710453849545.
    """
    out = [["1", "0.1"], ["1", "-0.1"], ["-1", "0.1"], ["-1", "-0.1"]]
    for s in ("1", "-1"):
        for t in ("1", "-1"):
            out.append([str(Decimal(s) * (1 + Decimal(t) * Decimal(eta))), "0"])
    return out


def test_nearly_equal_smallest_eigenvalues_are_certified_with_a_warning():
    # η just below η*: the circle is the smallest eigenvector, 1.4e-7 (relative) below the line's
    r = fit("circle2d", _two_clusters("0.07104538"), criterion="quadratic_coefficients")
    assert r.status == "certified" and r.certified_digits >= 28
    assert any("two smallest eigenvalues" in w and "1.4e-07" in w for w in r.warnings)
    with mp.workdps(DPS):
        centre, R = _eigen_oracle(_two_clusters("0.07104538"))
        _within([r.parameters["radius"]], [r.bounds["radius"]], {"values": [R], "scales": [R]})


def test_a_line_below_every_circle_is_refused_in_one_sentence():
    # η above η*: the line y = 0 (f2 = 0) has the smallest eigenvalue
    with pytest.raises(DegenerateDataError, match=r"^the smallest eigenvector has no \|X\|² term"):
        fit("circle2d", _two_clusters("0.08"), criterion="quadratic_coefficients")
