"""Spheres scanned from the origin: directional and orthogonal fits of range data (seed 000).

Checked from several sides: analytic gradients, Hessians and mixed derivatives
against 50-digit numerical differentiation (with points on both sides of the
hit/miss boundary), interval enclosures, noise-free scans with known answers,
rotations about the scanner, sensitivities against numerical differentiation of
refits, and Monte Carlo of range noise for both criteria.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from mpmath import iv, mp

from reference.numerics import fastiv
from reference.fitting import sensitivity
from reference.fitting import fit as fit_module
from reference.numerics.arith import ARB, F64, IV, MP, arb_precision, arb_to_iv, iv_hi, iv_lo
from reference.fitting.certify import FastEvaluators, krawczyk
from reference.errors import DegenerateDataError, InputError, UnknownFeatureError
from reference.fitting.fit import fit
from reference.geometry import Chart, get_feature
from reference.geometry.sphere_directional import SphereDirectional, UndecidedBranch
from reference.geometry.sphere_range import RangeSphereOrthogonal
from reference.fitting.solver import polish

CENTRE = np.array([5000.0, 800.0, 300.0])
RADIUS = 100.0


def ray(phi, theta):
    return np.array([np.cos(phi) * np.cos(theta), np.sin(phi) * np.cos(theta), np.sin(theta)])


def scan(centre=CENTRE, radius=RADIUS, step=0.004, sigma=0.0, seed=0, limb=0.97, sideways=(), edge=0):
    """A raster scan of a sphere from the origin: polar float rows (d, φ, θ).

    Rays that hit within ``limb``·R of the centre get the entry range plus
    noise; each ``sideways`` factor k adds a ray at q = k·R from the centre:
    for k < 1 a hit 0.3 behind its entry point, for k > 1 a miss 0.3 beyond its
    mid-chord point (an edge point past the limb); the
    first ``edge`` rays between limb·R and 1.02 R get their mid-chord range
    plus noise (mixed pixels at the silhouette).
    """
    rng = np.random.default_rng(seed)
    centre = np.asarray(centre, float)
    D = np.linalg.norm(centre)
    phi0, th0 = math.atan2(centre[1], centre[0]), math.asin(centre[2] / D)
    half = math.asin(radius / D)
    rows = []
    for ph in np.arange(phi0 - half, phi0 + half, step):
        for th in np.arange(th0 - half, th0 + half, step):
            A = ray(ph, th)
            p = A @ centre
            q2 = centre @ centre - p * p
            if q2 < (limb * radius) ** 2:
                noise = rng.normal(0, sigma) if sigma else 0.0
                rows.append((p - math.sqrt(radius**2 - q2) + noise, ph, th))
            elif q2 < (1.02 * radius) ** 2 and edge:
                rows.append((p + rng.normal(0, sigma), ph, th))
                edge -= 1
    u = centre / D
    w = np.cross(u, [0.0, 0.0, 1.0])
    w /= np.linalg.norm(w)
    for k in sideways:
        A = centre + k * radius * w
        A /= np.linalg.norm(A)
        p = A @ centre
        depth = math.sqrt(radius**2 - k * k * radius**2) if k < 1 else 0.0
        rows.append((p - depth + 0.3, math.atan2(A[1], A[0]), math.asin(A[2])))
    return np.array(rows)


def decimal_rows(P):
    return [[f"{r[0]:.6f}", f"{r[1]:.10f}", f"{r[2]:.10f}"] for r in P]


def cartesian_rows(P):
    return [[f"{x:.6f}" for x in r[0] * ray(r[1], r[2])] for r in P]


def _features():
    out = []
    for cls in (SphereDirectional, RangeSphereOrthogonal):
        for polar in (True, False):
            for radius in (None, "1.25"):
                f = cls(polar)
                out.append(f if radius is None else f.with_known(radius=radius))
    return out


FEATURES = _features()


def _ids(f):
    return f"{type(f).__name__}-{'polar' if f.polar else 'cartesian'}-{'known' if f.known_radius else 'free'}R"


# --- derivatives against 50-digit numerical differentiation --------------------

def _boundary_data():
    """A small scan of a sphere of radius 1.25 at 50, with rays on both sides of the limb.

    Returns polar rows (as mpf-able strings), and the parameters at which to
    differentiate: hits deep inside, hits at q = 0.999 R, misses at q = 1.001 R
    and far outside.
    """
    U = np.array([50.0, 8.0, 3.0])
    R = 1.25
    D = np.linalg.norm(U)
    u = U / D
    e1 = np.cross(u, [0, 0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    rows = []
    rng = np.random.default_rng(4)
    for k, ang in [(0.0, 0.0), (0.3, 1.0), (0.6, 2.5), (0.9, 4.0), (0.999, 0.5), (0.999, 3.5),
                   (1.001, 1.7), (1.001, 5.0), (1.2, 2.2), (1.6, 0.1), (0.45, 5.5), (0.75, 3.0)]:
        P = U + k * R * (math.cos(ang) * e1 + math.sin(ang) * e2)
        A = P / np.linalg.norm(P)
        p = A @ U
        q2 = U @ U - p * p
        depth = math.sqrt(max(R * R - q2, 0.0))
        d = p - depth + rng.normal(0, 0.02)
        rows.append([repr(float(d)), repr(math.atan2(A[1], A[0])), repr(math.asin(A[2]))])
    return rows, ["50.0", "8.0", "3.0", "1.25"]


def _rows_for(feat, polar_rows):
    if feat.polar:
        return polar_rows
    out = []
    for d, ph, th in polar_rows:
        d, ph, th = mp.mpf(d), mp.mpf(ph), mp.mpf(th)
        out.append([d * mp.cos(ph) * mp.cos(th), d * mp.sin(ph) * mp.cos(th), d * mp.sin(th)])
    return out


def _num_diff(f, x, h):
    return (f(x + h) - f(x - h)) / (2 * h)


@pytest.mark.parametrize("feat", FEATURES, ids=_ids)
def test_gradient_hessian_and_mixed_derivatives_match_numerical_differentiation(feat):
    polar_rows, q_str = _boundary_data()
    with mp.workdps(50):
        X = MP.array(_rows_for(feat, polar_rows))
        q = [mp.mpf(s) for s in q_str[: feat.n_params]]
        _, _, _, p, V, Q, R = feat._geometry(q, X, MP)
        if isinstance(feat, SphereDirectional):
            hit, miss = feat.branches(Q, R, MP)
            gaps = [abs(mp.sqrt(x) / R - 1) for x in Q]
            # both sides of the boundary, and both within 0.2 % of it
            assert any(g < mp.mpf("0.002") for g, h in zip(gaps, hit) if h)
            assert any(g < mp.mpf("0.002") for g, m in zip(gaps, miss) if m)
        E, g, H = feat.objective(q, None, X, MP, 2)
        h = mp.mpf(10) ** -20
        gs = max(abs(x) for x in g) + 1
        hs = max(abs(x) for x in H.flatten()) + 1
        for j in range(feat.n_params):
            def shifted(t, order, j=j):
                qq = list(q)
                qq[j] = qq[j] + t
                return feat.objective(qq, None, X, MP, order)
            assert abs(g[j] - _num_diff(lambda t: shifted(t, 0)[0], 0, h)) < mp.mpf(10) ** -25 * gs
            col = _num_diff(lambda t: shifted(t, 1)[1], 0, h)
            for i in range(feat.n_params):
                assert abs(H[i, j] - col[i]) < mp.mpf(10) ** -25 * hs
        # mixed derivatives ∂∇E/∂(d_i, φ_i, θ_i), every point
        M = feat.mixed(q, None, X, MP)
        ms = max(abs(x) for x in M.flatten()) + 1
        for i in range(len(polar_rows)):
            for k in range(3):
                def grad_at(t, i=i, k=k):
                    rows = [list(map(mp.mpf, r)) for r in polar_rows]
                    rows[i][k] = rows[i][k] + t
                    return feat.objective(q, None, MP.array(_rows_for(feat, rows)), MP, 1)[1]
                num = _num_diff(grad_at, 0, h)
                for j in range(feat.n_params):
                    assert abs(M[i, j, k] - num[j]) < mp.mpf(10) ** -25 * ms, (i, j, k)


@pytest.mark.parametrize("feat", FEATURES[:4], ids=_ids)
def test_float64_and_mpmath_agree(feat):
    polar_rows, q_str = _boundary_data()
    q64 = np.array([float(s) for s in q_str[: feat.n_params]])
    X64 = np.array([[float(x) for x in r] for r in _rows_for(feat, polar_rows)], dtype=float)
    E64, g64, H64 = feat.objective(q64, None, X64, F64, 2)
    M64 = feat.mixed(q64, None, X64)
    with mp.workdps(30):
        X = MP.array(_rows_for(feat, polar_rows))
        E, g, H = feat.objective([mp.mpf(s) for s in q_str[: feat.n_params]], None, X, MP, 2)
        M = feat.mixed([mp.mpf(s) for s in q_str[: feat.n_params]], None, X, MP)
    assert abs(float(E) - E64) <= 1e-9 * abs(E64)
    np.testing.assert_allclose(np.array(H.tolist(), float), H64, rtol=1e-7, atol=1e-7 * np.max(np.abs(H64)))
    np.testing.assert_allclose(np.array(M.tolist(), float), M64, rtol=1e-7, atol=1e-7 * np.max(np.abs(M64)))


# --- interval arithmetic and the hit/miss branch ---------------------------------

def test_interval_enclosures_contain_the_multiprecision_values():
    feat = get_feature("sphere", "directional", "polar")
    polar_rows, q_str = _boundary_data()
    with mp.workdps(40):
        iv.prec = mp.prec
        q = [mp.mpf(s) for s in q_str]
        E, g, H = feat.objective(q, None, MP.array(polar_rows), MP, 2)
        r = mp.mpf(10) ** -30
        box = [iv.mpf([x - r, x + r]) for x in q]
        Ei, gi, Hi = feat.objective(box, None, IV.array(polar_rows), IV, 2)
        assert iv_lo(Ei) <= E <= iv_hi(Ei)
        for a, b in zip(g, gi):
            assert iv_lo(b) <= a <= iv_hi(b)
        for a, b in zip(H.flatten(), Hi.flatten()):
            assert iv_lo(b) <= a <= iv_hi(b)
            assert iv_hi(b) - iv_lo(b) < mp.mpf(10) ** -20 * (1 + abs(a))


def test_a_box_straddling_tangency_encloses_both_branches_and_fails_certification():
    feat = get_feature("sphere", "directional", "polar")
    polar_rows, q_str = _boundary_data()
    with mp.workdps(40):
        iv.prec = mp.prec
        X = MP.array(polar_rows)
        q = [mp.mpf(s) for s in q_str[:3]]
        # the radius at which the ray of point 5 (q = 0.999 R) is exactly tangent
        _, _, _, p, V, Q, _ = feat._geometry(q + [mp.mpf(1)], X, MP)
        q.append(mp.sqrt(Q[4]))
        Xiv = IV.array(polar_rows)
        box = [iv.mpf([x - mp.mpf(10) ** -20, x + mp.mpf(10) ** -20]) for x in q]
        _, _, _, _, _, Qi, Ri = feat._geometry(box, Xiv, IV)
        hit, miss = feat.branches(Qi, Ri, IV)
        assert not hit[4] and not miss[4]
        Ei, gi, Hi = feat.objective(box, None, Xiv, IV, 2)
        # the value is bounded (E is continuous), the slope and curvature are not
        assert math.isfinite(float(iv_hi(Ei)))
        E = feat.objective(q, None, X, MP, 0)[0]
        assert iv_lo(Ei) <= E <= iv_hi(Ei)
        assert any(not math.isfinite(float(iv_hi(x))) for x in Hi.flatten())
        enc = krawczyk(lambda qq, order: feat.system(qq, None, Xiv, IV, order), q, [1.0] * 4, feat.pd_blocks())
        assert not enc.success


def test_the_fast_backends_decide_a_branch_only_over_the_whole_enclosure():
    """Arb and float64 intervals decide every ray of a box clear of the limb, and refuse one that meets it."""
    feat = get_feature("sphere", "directional", "polar")
    polar_rows, q_str = _boundary_data()
    Xf = fastiv.from_decimals(polar_rows)
    with mp.workdps(40):
        iv.prec = mp.prec
        X = MP.array(polar_rows)
        q = [mp.mpf(s) for s in q_str]
        # clear of the limb (the nearest rays at 0.999 R and 1.001 R): the branches of MP at every ray
        _, _, _, _, _, Q, R = feat._geometry(q, X, MP)
        hit_mp, _ = feat.branches(Q, R, MP)
        box = [iv.mpf([x - mp.mpf(10) ** -12, x + mp.mpf(10) ** -12]) for x in q]
        _, _, _, _, _, Qf, Rf = feat._geometry([fastiv.fiv(b) for b in box], Xf, fastiv.FIVB)
        hit, miss = feat.branches(Qf, Rf, fastiv.FIVB)
        assert (hit == hit_mp).all() and (miss == ~hit_mp).all()
        with arb_precision(mp.prec):
            Xa = ARB.array(polar_rows)
            _, _, _, _, _, Qa, Ra = feat._geometry([ARB.number(x) for x in q], Xa, ARB)
            hit, miss = feat.branches(Qa, Ra, ARB)
            assert (hit == hit_mp).all() and (miss == ~hit_mp).all()
        # the radius at which the ray of point 5 is tangent, in a box 1e-20 wide: undecided in both
        _, _, _, _, _, Q1, _ = feat._geometry(q[:3] + [mp.mpf(1)], X, MP)
        q[3] = mp.sqrt(Q1[4])
        box = [iv.mpf([x - mp.mpf(10) ** -20, x + mp.mpf(10) ** -20]) for x in q]
        _, _, _, _, _, Qf, Rf = feat._geometry([fastiv.fiv(b) for b in box], Xf, fastiv.FIVB)
        hit, miss = feat.branches(Qf, Rf, fastiv.FIVB)
        assert not hit[4] and not miss[4]
        with pytest.raises(UndecidedBranch, match="point 5 "):
            feat.system([fastiv.fiv(b) for b in box], None, Xf, fastiv.FIVB, 2)
        with arb_precision(mp.prec):
            ball = [ARB.number(iv_lo(b)).union(ARB.number(iv_hi(b))) for b in box]
            with pytest.raises(UndecidedBranch, match="point 5 "):
                feat.system(ball, None, Xa, ARB, 1)
        # so the fast route cannot decide, and Krawczyk's test runs in mpmath.iv, which fails across the kink
        Xiv = IV.array(polar_rows)

        def gradient(c):
            with arb_precision(iv.prec):
                return [arb_to_iv(f) for f in feat.system([ARB.number(x) for x in c], None, Xa, ARB, 1)[1]]

        def jacobian(b):
            return fastiv.fiv(feat.system([fastiv.fiv(x) for x in b], None, Xf, fastiv.FIVB, 2)[2])

        J = np.array(feat.system(q, None, X, MP, 2)[2].tolist(), dtype=float)
        enc = krawczyk(lambda qq, order: feat.system(qq, None, Xiv, IV, order), q, [1.0] * 4, feat.pd_blocks(),
                       J_approx=J.tolist(), fast=FastEvaluators(gradient, jacobian))
        assert not enc.success and enc.method == "iv"


# --- fits with known answers --------------------------------------------------------

@pytest.mark.parametrize("criterion", ["directional", "orthogonal"])
@pytest.mark.parametrize("radius", [None, "100"])
def test_noise_free_scan_recovers_the_sphere_and_the_bound_is_honest(criterion, radius):
    P = scan(step=0.006)
    res = fit("sphere", decimal_rows(P), criterion=criterion, coordinates="polar", radius=radius, digits=30)
    assert res.status == "certified" and res.certified_digits >= 30
    c = np.array([float(x) for x in res.parameters["center"]])
    # rounding the data to 1e-6 mm and 1e-10 rad (5e-7 mm at 5 m) moves the fit by less than a micrometre
    # (measured: centre 2.7e-7 mm, radius 1.1e-7 mm)
    assert np.max(np.abs(c - CENTRE)) < 1e-6
    assert abs(float(res.parameters["radius"]) - RADIUS) < 1e-6
    assert res.coordinates == "polar"
    assert res.known == ({} if radius is None else {"radius": "100"})
    doc = res.to_dict()
    assert doc["coordinates"] == "polar" and doc["covariance"]["noise_in"] == ["d"]
    # the bound holds against an independent polish at twice the digits
    feat = res.internal["feature"]
    with mp.workdps(70):
        X = MP.array(decimal_rows(P))
        q, ok, _ = polish(feat, X, list(res.internal["q"]), res.internal["chart"], feat.scales(res.internal["q"], 1.0), tol_digits=64)
        assert ok
        for j in range(3):
            err = abs(mp.mpf(res.parameters["center"][j]) - q[j])
            assert err <= mp.mpf(res.bounds["center"][j])


def test_polar_and_cartesian_input_give_the_same_fit():
    P = scan(step=0.006, sigma=0.3, seed=2)
    a = fit("sphere", decimal_rows(P), criterion="directional", coordinates="polar", digits=20)
    b = fit("sphere", cartesian_rows(P), criterion="directional", digits=20)
    assert a.status == b.status == "certified"
    ca = np.array([float(x) for x in a.parameters["center"]])
    cb = np.array([float(x) for x in b.parameters["center"]])
    # the Cartesian rows are the polar ones rounded to 1e-6 mm
    assert np.max(np.abs(ca - cb)) < 1e-5
    np.testing.assert_allclose(np.array(a.covariance), np.array(b.covariance), rtol=1e-4, atol=1e-12)


@pytest.mark.parametrize("criterion", ["directional", "orthogonal"])
def test_rotation_about_the_scanner_rotates_the_centre_exactly(criterion):
    P = scan(step=0.006, sigma=0.3, seed=3, sideways=(1.06,))
    rows = decimal_rows(P)
    alpha = "0.4000000000"
    turned = [[d, _add(ph, alpha), th] for d, ph, th in rows]
    a = fit("sphere", rows, criterion=criterion, coordinates="polar", digits=25)
    b = fit("sphere", turned, criterion=criterion, coordinates="polar", digits=25)
    assert a.status == b.status == "certified"
    with mp.workdps(40):
        ca = [mp.mpf(x) for x in a.parameters["center"]]
        cb = [mp.mpf(x) for x in b.parameters["center"]]
        t = mp.mpf(alpha)
        rot = [mp.cos(t) * ca[0] - mp.sin(t) * ca[1], mp.sin(t) * ca[0] + mp.cos(t) * ca[1], ca[2]]
        for j in range(3):
            tol = mp.mpf(a.bounds["center"][j]) * 8 + mp.mpf(b.bounds["center"][j])
            assert abs(rot[j] - cb[j]) <= tol
        assert abs(mp.mpf(a.parameters["radius"]) - mp.mpf(b.parameters["radius"])) <= (
            mp.mpf(a.bounds["radius"]) + mp.mpf(b.bounds["radius"])
        )


def _add(a: str, b: str) -> str:
    from decimal import Decimal

    return str(Decimal(a) + Decimal(b))


def test_rays_past_the_limb_are_fitted_as_misses():
    P = scan(step=0.006, sigma=0.3, seed=5, sideways=(1.06, 1.1))
    res = fit("sphere", decimal_rows(P), criterion="directional", coordinates="polar", digits=25)
    assert res.status == "certified"
    feat = res.internal["feature"]
    q = np.array([float(x) for x in res.internal["q"]])
    _, _, _, _, _, Q, R = feat._geometry(q, P, F64)
    hit, miss = feat.branches(Q, R, F64)
    assert miss[-2:].all() and hit[:-2].all()


# --- the fast route: MPFR polish, Arb and float64-interval certificate ------------------

def _iv_only(monkeypatch):
    """The fit as it was before the fast route: polish in mpmath, certificate in mpmath.iv throughout."""
    monkeypatch.setattr(SphereDirectional, "fast_intervals", False)


@pytest.mark.parametrize("radius", [None, "100"])
def test_the_directional_fit_takes_the_fast_route_with_the_same_result(radius, monkeypatch):
    # hits and two misses: both branches decided over the box in Arb and float64 intervals
    rows = decimal_rows(scan(step=0.006, sigma=0.3, seed=5, sideways=(1.06, 1.1)))
    fast = fit("sphere", rows, criterion="directional", coordinates="polar", radius=radius, digits=30)
    assert fast.status == "certified", fast.message
    assert fast.internal["certificate"] == "fast"
    _iv_only(monkeypatch)
    slow = fit("sphere", rows, criterion="directional", coordinates="polar", radius=radius, digits=30)
    assert slow.internal["certificate"] == "iv"
    assert fast.to_dict() == slow.to_dict()


def _limb_row(params, offset, d=None):
    """The polar row of a horizontal scan ray at q = (1 + offset) R from the centre of ``params``.

    Its range is 10⁻⁷ in front of the mid-chord point unless ``d`` is given: a
    miss with almost no error, so that it hardly moves the fit.
    """
    U = [mp.mpf(x) for x in params["center"]]
    R = mp.mpf(params["radius"])
    D = mp.sqrt(sum(x * x for x in U))
    sa = R * (1 + offset) / D
    ca = mp.sqrt(1 - sa * sa)
    h = mp.sqrt(U[0] ** 2 + U[1] ** 2)
    w = [U[1] / h, -U[0] / h, 0]
    A = [ca * x / D + sa * y for x, y in zip(U, w)]
    if d is None:
        d = mp.nstr(D * ca - mp.mpf("1e-7"), 30)
    return [d, mp.nstr(mp.atan2(A[1], A[0]), 30), mp.nstr(mp.asin(A[2]), 30)]


def _limb_gap(rows, res):
    """(q − R)/R of the last ray at the published fit."""
    feat = res.internal["feature"]
    with mp.workdps(50):
        q = [mp.mpf(x) for x in res.parameters["center"]] + [mp.mpf(res.parameters["radius"])]
        _, _, _, _, _, Q, R = feat._geometry(q, MP.array(rows), MP)
        return (mp.sqrt(Q[-1]) - R) / R


def test_a_ray_within_float64_rounding_of_the_limb_defers_to_mpmath_with_the_same_result(monkeypatch):
    base = decimal_rows(scan(step=0.006, sigma=0.3, seed=5))
    with mp.workdps(50):
        ref = fit("sphere", base, criterion="directional", coordinates="polar", digits=30).parameters
        d = _limb_row(ref, 0)[0]
        # the added ray moves the fit linearly in its offset: a secant step puts it 1e-15 R past the limb
        o1, o2, target = mp.mpf("1e-9"), mp.mpf("2e-9"), mp.mpf("1e-15")
        t1, t2 = (_limb_gap(r, fit("sphere", r, criterion="directional", coordinates="polar", digits=30))
                  for r in (base + [_limb_row(ref, o, d)] for o in (o1, o2)))
        rows = base + [_limb_row(ref, o1 + (target - t1) * (o2 - o1) / (t2 - t1), d)]
    refused = []
    real = fit_module._fast_evaluators

    def spied(*args):
        ev = real(*args)

        def jacobian(box):
            try:
                return ev.jacobian(box)
            except UndecidedBranch as exc:
                refused.append(str(exc))
                raise

        return FastEvaluators(ev.gradient, jacobian)

    monkeypatch.setattr(fit_module, "_fast_evaluators", spied)
    res = fit("sphere", rows, criterion="directional", coordinates="polar", digits=30)
    assert res.status == "certified", res.message
    # the fast route was tried, and its J(X) refused the ray nearest the limb
    assert refused and all(f"point {len(rows)} " in m for m in refused)
    gap = _limb_gap(rows, res)
    assert mp.mpf("5e-16") < gap < mp.mpf("2e-15")
    # at the certified point mpmath.iv and Arb see a miss, float64 intervals cannot tell
    feat = res.internal["feature"]
    with mp.workdps(res.working_digits):
        iv.prec = mp.prec
        q = [mp.mpf(x) for x in res.internal["q"]]
        box = [iv.mpf([x - mp.mpf(10) ** -40 * abs(x), x + mp.mpf(10) ** -40 * abs(x)]) for x in q]
        _, _, _, _, _, Qi, Ri = feat._geometry(box, IV.array(rows), IV)
        hit, miss = feat.branches(Qi, Ri, IV)
        assert miss[-1] and (hit | miss).all()
        with arb_precision(mp.prec):
            _, _, _, _, _, Qa, Ra = feat._geometry([ARB.number(x) for x in q], ARB.array(rows), ARB)
            hit, miss = feat.branches(Qa, Ra, ARB)
            assert miss[-1] and (hit | miss).all()
        _, _, _, _, _, Qf, Rf = feat._geometry([fastiv.fiv(b) for b in box], fastiv.from_decimals(rows), fastiv.FIVB)
        hit, miss = feat.branches(Qf, Rf, fastiv.FIVB)
        assert not hit[-1] and not miss[-1] and (hit | miss)[:-1].all()
    assert res.internal["certificate"] == "iv"
    _iv_only(monkeypatch)
    slow = fit("sphere", rows, criterion="directional", coordinates="polar", digits=30)
    assert slow.internal["certificate"] == "iv"
    assert res.to_dict() == slow.to_dict()


def test_a_minimum_at_tangency_is_reported_not_certified():
    # rays just past the limb whose points lie beyond their mid-chord pull the
    # sphere until one of them is tangent: E has a cusp there (seed 000 §3.1)
    feat = get_feature("sphere", "directional", "polar")
    P = scan(step=0.004, sigma=0.5, seed=1, edge=5)
    starts = feat.initial_estimates(P)
    sol = feat.solve_float(P, feat.from_canonical(starts[0], Chart()), Chart(), feat.scales([0, 0, 0, 100.0], 1.0))
    _, _, _, p, V, Q, R = feat._geometry(sol.q, P, F64)
    gap = np.abs(np.sqrt(Q) - R)
    i = int(np.argmin(gap))
    assert gap[i] < 1e-6 * R and p[i] < P[i, 0]
    msg = feat.explain_failure(sol.q, None, P)
    assert msg == (
        f"the scan ray of point {i + 1} touches the fitted sphere, where the directional error "
        "is not differentiable, so the minimum is not a stationary point"
    )
    smooth = scan(step=0.006)
    q_ok = np.array(list(CENTRE) + [RADIUS])
    assert feat.explain_failure(q_ok, None, smooth) is None


# --- sensitivities --------------------------------------------------------------------

@pytest.mark.parametrize("criterion", ["directional", "orthogonal"])
@pytest.mark.parametrize("radius", [None, "100"])
def test_sensitivities_match_numerical_differentiation_of_refits(criterion, radius):
    P = scan(step=0.008, sigma=0.3, seed=6, sideways=(0.999, 1.05))
    rows = decimal_rows(P)
    res = fit("sphere", rows, criterion=criterion, coordinates="polar", radius=radius, digits=25)
    assert res.status == "certified"
    feat, chart = res.internal["feature"], res.internal["chart"]
    q0 = list(res.internal["q"])
    with mp.workdps(50):
        X = MP.array(rows)
        scales = feat.scales(q0, 1.0)
        q, ok, _ = polish(feat, X, q0, chart, scales, tol_digits=46)
        _, _, J = feat.system(q, chart, X, MP, 2)
        M = feat.mixed(q, chart, X, MP)
        Jinv = mp.inverse(mp.matrix(J.tolist()))
        _, _, _, _, _, Q, R = feat._geometry(q, X, MP)
        gaps = [abs(mp.sqrt(x) - R) for x in Q]
        if criterion == "directional":
            hit, miss = feat.branches(Q, R, MP)
            assert hit[-2] and miss[-1] and gaps[-2] < R / 100
        # the hit nearest the limb, the miss, and an ordinary point
        for i in (3, len(rows) - 2, len(rows) - 1):
            for k in range(3):
                analytic = -(Jinv * mp.matrix([M[i, j, k] for j in range(feat.n_params)]))
                h = mp.mpf(10) ** -15

                def refit(t):
                    Xp = X.copy()
                    Xp[i, k] = Xp[i, k] + t
                    qq, ok2, _ = polish(feat, Xp, q, chart, scales, tol_digits=46)
                    assert ok2
                    return mp.matrix(qq)

                num = (refit(h) - refit(-h)) / (2 * h)
                scale = max(abs(x) for x in analytic) + mp.mpf(10) ** -10
                for j in range(feat.n_params):
                    assert abs(analytic[j] - num[j]) < mp.mpf(10) ** -18 * scale, (i, k, j)
        # the float64 sensitivities used for the covariance agree
        S = sensitivity.sensitivities(feat, np.array([float(x) for x in q]), chart, P)
        i = 3
        for k in range(3):
            analytic = -(Jinv * mp.matrix([M[i, j, k] for j in range(feat.n_params)]))
            np.testing.assert_allclose(S[i, :, k], [float(x) for x in analytic], rtol=1e-6, atol=1e-9 * float(max(abs(x) for x in analytic)))


@pytest.mark.parametrize("criterion", ["directional", "orthogonal"])
def test_monte_carlo_covariance_of_range_noise_agrees_with_propagated(criterion):
    sigma, trials = 0.5, 300
    P = scan(step=0.008, sideways=(1.08,) if criterion == "directional" else ())
    res = fit("sphere", decimal_rows(P), criterion=criterion, coordinates="polar", digits=15, sigma=sigma)
    assert res.status == "certified" and res.sigma_source == "stated"
    C = np.array(res.covariance)
    feat, chart = res.internal["feature"], res.internal["chart"]
    q_ref = np.array([float(x) for x in res.internal["q"]])
    rng = np.random.default_rng(12)
    samples = []
    for _ in range(trials):
        Pn = P.copy()
        Pn[:, 0] += rng.normal(0, sigma, len(P))
        sol = feat.solve_float(Pn, q_ref, chart, feat.scales(q_ref, 1.0))
        assert sol.converged
        samples.append(sol.q)
    emp = np.cov(np.array(samples).T)
    tol = 5 * np.sqrt(2 / trials)
    for j in range(4):
        assert abs(emp[j, j] / C[j, j] - 1) < tol, (j, emp[j, j], C[j, j])
    sd_e, sd_c = np.sqrt(np.diag(emp)), np.sqrt(np.diag(C))
    np.testing.assert_allclose(emp / np.outer(sd_e, sd_e), C / np.outer(sd_c, sd_c), atol=5 / np.sqrt(trials))


@pytest.mark.parametrize("criterion", ["directional", "orthogonal"])
def test_range_noise_is_estimated_from_the_residuals(criterion):
    sigma = 0.5
    P = scan(step=0.005, sigma=sigma, seed=8)
    res = fit("sphere", decimal_rows(P), criterion=criterion, coordinates="polar", digits=15)
    assert res.sigma_source == "residuals"
    n = len(P)
    # the sample standard deviation of n range errors is known to ~1/sqrt(2n)
    assert abs(res.sigma / sigma - 1) < 4 / math.sqrt(2 * n)
    if criterion == "orthogonal":
        # orthogonal residuals are shorter than the range errors (oblique incidence)
        assert float(res.rms_residual) < 0.95 * res.sigma


def test_known_radius_has_no_covariance_in_the_radius():
    P = scan(step=0.008, sigma=0.3, seed=9)
    res = fit("sphere", decimal_rows(P), criterion="directional", coordinates="polar", radius="100", digits=20)
    C = np.array(res.covariance)
    assert float(res.parameters["radius"]) == 100.0 and res.bounds["radius"] == "0"
    assert np.all(C[3] == 0) and np.all(C[:, 3] == 0) and np.all(np.diag(C)[:3] > 0)


# --- input sentences --------------------------------------------------------------

def test_range_sphere_input_failures():
    good = decimal_rows(scan(step=0.008))
    with pytest.raises(InputError, match=r"^a sphere needs at least 4 points, got 3$"):
        fit("sphere", good[:3], criterion="directional", coordinates="polar")
    with pytest.raises(InputError, match=r"^a sphere of known radius needs at least 3 points, got 2$"):
        fit("sphere", good[:2], criterion="directional", coordinates="polar", radius="100")
    bad = [list(r) for r in good]
    bad[1][0] = "0"
    with pytest.raises(InputError, match=r"^the range of point 2 must be positive, got 0$"):
        fit("sphere", bad, criterion="directional", coordinates="polar")
    with pytest.raises(InputError, match=r"^point 1 is at the scanner's position, the origin$"):
        fit("sphere", [["0", "0", "0"]] + cartesian_rows(scan(step=0.008)), criterion="directional")
    flat = [["5000", str(y), str(z)] for y, z in [(0, 0), (1, 0), (0, 1), (1, 1), (2, 3)]]
    with pytest.raises(DegenerateDataError, match=r"^the points are coplanar, so no sphere is defined$"):
        fit("sphere", flat, criterion="directional")
    line = [[str(5000 + k), str(k), "0"] for k in range(4)]
    with pytest.raises(DegenerateDataError, match=r"^the points are collinear, so no sphere of the given radius is defined$"):
        fit("sphere", line, criterion="directional", radius="100")
    with pytest.raises(InputError, match=r"^the known radius must be positive, got '-1'$"):
        fit("sphere", good, criterion="directional", coordinates="polar", radius="-1")
    with pytest.raises(InputError, match=r"^the known radius must be a number, got 'big'$"):
        fit("sphere", good, criterion="directional", coordinates="polar", radius="big")
    with pytest.raises(InputError, match=r"^a known center is not supported for a sphere; only the radius can be held fixed$"):
        get_feature("sphere", "directional").with_known(center=[0, 0, 0])


def test_options_that_do_not_apply_are_refused():
    with pytest.raises(InputError, match=r"^a known radius is not supported for this sphere fit$"):
        fit("sphere", cartesian_rows(scan(step=0.008)), radius="100")
    with pytest.raises(InputError, match=r"^coordinates must be 'cartesian' or 'polar', got 'spherical'$"):
        fit("sphere", cartesian_rows(scan(step=0.008)), coordinates="spherical")
    with pytest.raises(UnknownFeatureError, match=r"^polar range data are not available for a circle2d fitted by the orthogonal criterion$"):
        fit("circle2d", [["1", "2"], ["2", "1"], ["0", "1"]], coordinates="polar")
