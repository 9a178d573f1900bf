"""The float64 interval backend (reference.numerics.fastiv) encloses what mpmath.iv encloses.

Each operation is checked on seeded random intervals — mixed signs, points,
intervals that contain 0, magnitudes from 1e-300 to 1e300 — against
``mpmath.iv`` at 300 bits on the same (exact, binary) endpoints: the float64
result must contain the mpmath interval, hence the exact range.  Then whole
Hessians of every registered feature over a box must contain the mpmath
interval's midpoint and the exact Hessian at points of the box, and the Arb
gradient must contain the exact gradient.
"""
from __future__ import annotations

import math
from decimal import Decimal

import numpy as np
import pytest
from mpmath import iv, libmp, mp

from reference.numerics.arith import ARB, GM, IV, MP, arb_precision, arb_to_iv, gm_precision, iv_hi, iv_lo, to_mp
from reference.numerics.fastiv import FIV, FIVB, fiv, from_decimals, fsqrt, interval_cholesky_pd, to_iv
from reference.geometry import CONTACT_PAIRS, COORDINATES, CRITERIA, FEATURES, get_feature
from reference.errors import UnknownFeatureError

from .samples import SAMPLES, sample_params


def _exact(x: float):
    return mp.mpf(libmp.from_float(float(x)))


def _random_intervals(rng, n, positive=False):
    """n intervals [a, b] with a ≤ b: wide spread of magnitudes and signs, some points."""
    e = rng.uniform(-30, 30, n)
    m = rng.uniform(0.5, 1, n) * 10.0**e
    if not positive:
        m *= rng.choice([-1, 1], n)
    w = np.abs(m) * 10.0 ** rng.uniform(-16, 0, n)
    w[rng.random(n) < 0.25] = 0.0             # points
    lo, hi = m - w * rng.random(n), m + w * rng.random(n)
    if positive:
        lo = np.maximum(lo, 0.0)
    straddle = rng.random(n) < 0.15
    if not positive:
        lo[straddle], hi[straddle] = -np.abs(lo[straddle]), np.abs(hi[straddle])
    return lo, hi


def _iv_of(lo, hi):
    return iv.mpf([_exact(lo), _exact(hi)])


def _encloses(f: FIV, ref) -> bool:
    """The float64 interval contains the mpmath interval ``ref``."""
    return _exact(f.lo) <= iv_lo(ref) and iv_hi(ref) <= _exact(f.hi)


@pytest.fixture
def fine():
    with mp.workprec(300):
        iv.prec = 300
        yield


OPS = {
    "add": (lambda a, b: a + b, lambda a, b: a + b),
    "sub": (lambda a, b: a - b, lambda a, b: a - b),
    "mul": (lambda a, b: a * b, lambda a, b: a * b),
    "div": (lambda a, b: a / b, lambda a, b: a / b),
}


@pytest.mark.parametrize("op", sorted(OPS))
def test_each_binary_operation_encloses_the_exact_range(op, fine):
    f_op, iv_op = OPS[op]
    rng = np.random.default_rng(len(op) + 11)
    alo, ahi = _random_intervals(rng, 400)
    blo, bhi = _random_intervals(rng, 400)
    got = f_op(FIV(alo, ahi), FIV(blo, bhi))
    for i in range(400):
        if op == "div" and blo[i] <= 0 <= bhi[i]:
            assert got.lo[i] == -np.inf and got.hi[i] == np.inf
            continue
        ref = iv_op(_iv_of(alo[i], ahi[i]), _iv_of(blo[i], bhi[i]))
        assert _encloses(got[i], ref), (op, alo[i], ahi[i], blo[i], bhi[i])


@pytest.mark.parametrize("n", [2, 3, 4, -1, -2])
def test_integer_powers_are_tight_and_enclose(n, fine):
    rng = np.random.default_rng(40 + n)
    lo, hi = _random_intervals(rng, 300)
    got = FIV(lo, hi) ** n
    for i in range(300):
        x = _iv_of(lo[i], hi[i])
        if n < 0 and lo[i] <= 0 <= hi[i]:
            assert got.hi[i] == np.inf
            continue
        ref = x**n
        assert _encloses(got[i], ref), (n, lo[i], hi[i])
        if n % 2 == 0:
            assert got.lo[i] >= 0  # the tight square of an interval around 0 starts at 0


def test_square_root_encloses_and_refuses_negative_arguments(fine):
    rng = np.random.default_rng(5)
    lo, hi = _random_intervals(rng, 300, positive=True)
    got = fsqrt(FIV(lo, hi))
    for i in range(300):
        assert _encloses(got[i], iv.sqrt(_iv_of(lo[i], hi[i])))
    with pytest.raises(ValueError, match="below zero"):
        fsqrt(FIV(-1e-300, 1.0))


@pytest.mark.parametrize("fn", ["sin", "cos"])
def test_sine_and_cosine_enclose(fn, fine):
    rng = np.random.default_rng(6)
    lo = rng.uniform(-10, 10, 100)
    hi = lo + 10.0 ** rng.uniform(-17, 0, 100)
    got = getattr(FIVB, fn)(FIV(lo, hi))
    for i in range(100):
        assert _encloses(got[i], getattr(iv, fn)(_iv_of(lo[i], hi[i])))


def test_sine_and_cosine_are_the_outward_float_bounds_of_mpmaths_own():
    """fcos_sin (one interval cosine-sine per distinct interval) gives exactly iv.cos and iv.sin at 80 bits, outward."""
    from reference.numerics import fastiv

    rng = np.random.default_rng(16)
    lo = rng.uniform(-10, 10, 60)
    hi = lo + 10.0 ** rng.uniform(-17, 1, 60)
    lo[:4], hi[:4] = [0.0, -0.0, -np.inf, 1e-310], [0.0, 0.0, 1.0, 1e-300]
    # repeated intervals, as the bearings of a raster scan repeat
    x = FIV(np.concatenate([lo, lo[::-1]]).reshape(20, 6), np.concatenate([hi, hi[::-1]]).reshape(20, 6))
    c, s = fastiv.fcos_sin(x)
    assert c.shape == s.shape == x.shape
    with mp.workprec(80):
        iv.prec = 80
        for idx in np.ndindex(x.shape):
            a, b = x.lo[idx], x.hi[idx]
            if not np.isfinite(a) or not np.isfinite(b):
                assert (c.lo[idx], c.hi[idx], s.lo[idx], s.hi[idx]) == (-1.0, 1.0, -1.0, 1.0)
                continue
            for got, ref in ((c, iv.cos(_iv_of(a, b))), (s, iv.sin(_iv_of(a, b)))):
                assert got.lo[idx] == fiv(ref).lo and got.hi[idx] == fiv(ref).hi, (idx, a, b)


def test_a_remembering_backend_encloses_each_bearing_once_and_alike():
    """Range data: the sines and cosines of φ and θ are evaluated on the first J(X) only, to the same bounds."""
    from reference.numerics import fastiv

    feat = get_feature("sphere", "orthogonal", "polar")
    rows, q, chart = _problem("sphere", feat, 29)
    X = from_decimals(rows)
    calls = []
    fresh = fastiv.fcos_sin

    def counted(x):
        calls.append(fiv(x).shape)
        return fresh(x)

    B = FIVB.remembering()
    with pytest.MonkeyPatch.context() as mpatch:
        mpatch.setattr(fastiv, "fcos_sin", counted)
        for rel in (1e-7, 1e-5):
            box = [fiv(x - rel) + FIV(0.0, 2 * rel) for x in q]
            _, _, J_kept = feat.system(box, chart, X, B, 2)
            _, _, J_new = feat.system(box, chart, X, FIVB, 2)
            J_kept, J_new = fiv(J_kept), fiv(J_new)
            assert np.array_equal(J_kept.lo, J_new.lo) and np.array_equal(J_kept.hi, J_new.hi)
    n = len(rows)
    # the remembering backend: φ and θ once each; the plain one: cos and sin of each on every call
    assert len(B.known) == 2
    assert calls.count((n,)) == 2 + 2 * 4
    kept = next(iter(B.known.values()))[0]
    with pytest.raises(ValueError):
        kept.lo[0] = 0.0   # no formula can change what the next call reuses


def test_sums_bound_the_rounding_of_any_summation_order(fine):
    rng = np.random.default_rng(7)
    for trial in range(20):
        m = int(rng.integers(2, 3000))
        # cancelling terms of many magnitudes: the worst case for a float sum
        x = rng.standard_normal(m) * 10.0 ** rng.uniform(-8, 8, m)
        x = np.concatenate([x, -x[: m // 2] * (1 + 1e-15)])
        f = fiv(x).sum()
        exact = mp.fsum(_exact(v) for v in x)
        assert _exact(f.lo) <= exact <= _exact(f.hi)
        X = FIV(x - np.abs(x) * 1e-9, x + np.abs(x) * 1e-9).reshape(-1, 1)
        S = X.sum(axis=0)
        assert _exact(S.lo[0]) <= mp.fsum(_exact(v) for v in X.lo[:, 0])
        assert mp.fsum(_exact(v) for v in X.hi[:, 0]) <= _exact(S.hi[0])


def test_products_of_arrays_enclose_their_exact_values(fine):
    rng = np.random.default_rng(8)
    A = fiv(rng.standard_normal((5, 7)) * 1e3) + FIV(-1e-3, 1e-3)
    B = fiv(rng.standard_normal((7, 4)))
    v = fiv(rng.standard_normal(7))
    T = fiv(rng.standard_normal((5, 3, 2)))
    Aiv = [[_iv_of(A.lo[i, k], A.hi[i, k]) for k in range(7)] for i in range(5)]
    Biv = [[_iv_of(B.lo[k, j], B.hi[k, j]) for j in range(4)] for k in range(7)]
    got = A @ B
    for i in range(5):
        for j in range(4):
            ref = sum((Aiv[i][k] * Biv[k][j] for k in range(7)), iv.mpf(0))
            assert _encloses(got[i, j], ref)
    got = A @ v
    viv = [_iv_of(v.lo[k], v.hi[k]) for k in range(7)]
    for i in range(5):
        assert _encloses(got[i], sum((Aiv[i][k] * viv[k] for k in range(7)), iv.mpf(0)))
    d = np.dot(v, v)
    assert _encloses(d, sum((x * x for x in viv), iv.mpf(0)))
    o = np.outer(v[:3], v[3:5])
    for i in range(3):
        for j in range(2):
            assert _encloses(o[i, j], viv[i] * viv[3 + j])
    w = fiv(rng.standard_normal(5))
    t = np.tensordot(w, T, axes=(0, 0))
    for j in range(3):
        for k in range(2):
            ref = sum((_iv_of(w.lo[i], w.hi[i]) * _iv_of(T.lo[i, j, k], T.hi[i, j, k]) for i in range(5)), iv.mpf(0))
            assert _encloses(t[j, k], ref)


def test_conversions_are_outward(fine):
    rng = np.random.default_rng(9)
    strings = [f"{rng.uniform(-1000, 1000):.{int(rng.integers(0, 12))}f}" for _ in range(200)] + ["0.1", "-0.3", "5"]
    X = from_decimals(strings)
    for s, lo, hi in zip(strings, X.lo, X.hi):
        assert Decimal(float(lo)) <= Decimal(s) <= Decimal(float(hi))
    for _ in range(100):
        x = mp.mpf(rng.standard_normal()) / 3 * mp.mpf(10) ** int(rng.integers(-200, 200))
        f = fiv(x)
        assert _exact(f.lo) <= x <= _exact(f.hi)
        y = iv.mpf([x, x + abs(x) / 7])
        g = fiv(y)
        assert _exact(g.lo) <= iv_lo(y) and iv_hi(y) <= _exact(g.hi)
    big = 2**80 + 1
    f = fiv(big)
    assert _exact(f.lo) <= big <= _exact(f.hi) and f.lo < f.hi
    assert iv_lo(to_iv(f)) == _exact(f.lo)


def test_what_an_interval_cannot_decide_raises():
    x = FIV(0.0, 1.0)
    for cmp in (lambda: x < 0.5, lambda: x == x, lambda: bool(x), lambda: float(x)):
        with pytest.raises(TypeError, match="no order or truth value"):
            cmp()
    with pytest.raises(TypeError, match="integer powers"):
        x**0.5


def test_undefined_results_become_the_whole_line():
    z = FIV(0.0, 0.0) * FIV(np.inf, np.inf)
    assert z.lo == -np.inf and z.hi == np.inf
    big = FIV(1e300, 1e300) * FIV(1e300, 1e300)
    assert big.lo == np.finfo(float).max and big.hi == np.inf


def test_interval_cholesky_decides_positive_definiteness():
    A = FIV(np.array([[3.9, 1.0], [1.0, 2.9]]), np.array([[4.1, 1.0], [1.0, 3.1]]))
    assert interval_cholesky_pd(A)
    assert not interval_cholesky_pd(fiv(np.array([[1.0, 2.0], [2.0, 1.0]])))
    assert not interval_cholesky_pd(FIV(np.array([[-0.1, 0.0], [0.0, 1.0]]), np.array([[1.0, 0.0], [0.0, 1.0]])))


# --- whole features ---------------------------------------------------------------------------------
def _registered():
    out = []
    for name in FEATURES:
        if name in ("ellipse", "ellipsoid"):  # the ellipse and ellipsoid: tests/reference/test_ellipse.py (their own construction, certificate and interval checks)
            continue
        for crit in CRITERIA[name]:
            if (name, crit) in CONTACT_PAIRS:
                continue        # the contact-based criteria have no least-squares feature of their own
            for coords in COORDINATES:
                try:
                    feat = get_feature(name, crit, coords)
                except UnknownFeatureError:
                    continue
                if getattr(feat, "exact_route", None) is not None:
                    continue    # solved exactly (reference.fitting.linear, .eigen): no distance formulas to enclose
                out.append((name, crit, coords, feat))
    return out


REGISTERED = _registered()


def _polar_rows(rng, centre, radius, n):
    """Range rows d φ θ of points near a sphere seen from the origin."""
    rows = []
    for _ in range(n):
        u = rng.standard_normal(3)
        u /= np.linalg.norm(u)
        if u @ centre > 0:
            u = -u
        x = centre + (radius + 0.01 * rng.standard_normal()) * u
        d = np.linalg.norm(x)
        rows.append([f"{d:.6f}", f"{math.atan2(x[1], x[0]):.6f}", f"{math.asin(x[2] / d):.6f}"])
    return rows


def _problem(name, feat, seed):
    """Decimal rows (centred frame), float q and chart for a feature (None if no sample is known)."""
    rng = np.random.default_rng(seed)
    if not feat.centred:
        centre, radius = np.array([3.0, 1.0, 2.0]), 1.0
        rows = _polar_rows(rng, centre, radius, 15)
        if not feat.polar:
            X = feat.cartesian(np.array(rows, dtype=float))
            rows = [[f"{v:.6f}" for v in r] for r in X]
        params = {"center": centre + 0.001, "radius": radius * 1.001}
    else:
        if name not in SAMPLES:
            return None
        params = sample_params(name)
        rows = [[f"{v:.5f}" for v in r] for r in rng.uniform(-2.5, 2.5, size=(15, feat.dim))]
    chart = feat.chart_for(params)
    q = feat.from_canonical(params, chart)
    return rows, np.asarray(q, float), chart


@pytest.mark.parametrize("name,crit,coords,feat", REGISTERED, ids=[f"{a}-{b}-{c}" for a, b, c, _ in REGISTERED])
def test_every_feature_hessian_over_a_box_is_enclosed(name, crit, coords, feat):
    prob = _problem(name, feat, 31)
    if prob is None:
        pytest.skip(f"no sample parameters for {name} in tests/reference/samples.py")
    rows, q, chart = prob
    if not feat.fast_intervals:
        # a feature that opts out branches on intervals; the fast backend refuses it
        with pytest.raises(TypeError):
            feat.system([fiv(x) for x in q], chart, from_decimals(rows), FIVB, 2)
        return
    rel = 1e-7
    with mp.workprec(200):
        iv.prec = 200
        box = [iv.mpf([mp.mpf(x) - rel * (abs(x) + 1), mp.mpf(x) + rel * (abs(x) + 1)]) for x in q]
        _, F_iv, J_iv = feat.system(box, chart, IV.array(rows), IV, 2)
        _, F_f, J_f = feat.system([fiv(b) for b in box], chart, from_decimals(rows), FIVB, 2)
        J_f = fiv(J_f)
        p = len(q)
        for i in range(p):
            for j in range(p):
                mid = (iv_lo(J_iv[i, j]) + iv_hi(J_iv[i, j])) / 2
                assert _exact(J_f.lo[i, j]) <= mid <= _exact(J_f.hi[i, j]), (i, j)
        # the exact Hessian at corners and inner points of the box
        rng = np.random.default_rng(3)
        Xmp = MP.array(rows)
        for t in [np.ones(p), -np.ones(p), rng.uniform(-1, 1, p), rng.uniform(-1, 1, p)]:
            qq = [mp.mpf(x) + mp.mpf(float(s)) * rel * (abs(x) + 1) for x, s in zip(q, t)]
            _, _, H = feat.system(qq, chart, Xmp, MP, 2)
            for i in range(p):
                for j in range(p):
                    assert _exact(J_f.lo[i, j]) <= H[i, j] <= _exact(J_f.hi[i, j]), (t, i, j)


@pytest.mark.parametrize("name,crit,coords,feat", REGISTERED, ids=[f"{a}-{b}-{c}" for a, b, c, _ in REGISTERED])
def test_every_feature_gradient_in_arb_and_mpfr_matches_mpmath(name, crit, coords, feat):
    prob = _problem(name, feat, 47)
    if prob is None:
        pytest.skip(f"no sample parameters for {name} in tests/reference/samples.py")
    rows, q, chart = prob
    if not feat.fast_intervals:
        pytest.skip("the feature keeps mpmath throughout (fast_intervals is False)")
    with mp.workprec(160):
        iv.prec = 160
        c = [mp.mpf(x) for x in q]
        _, F_iv, _ = feat.system([iv.mpf(x) for x in c], chart, IV.array(rows), IV, 1)
        with arb_precision(160):
            _, F_a, _ = feat.system([ARB.number(x) for x in c], chart, ARB.array(rows), ARB, 1)
            F_a = [arb_to_iv(f) for f in F_a]
        with gm_precision(160):
            E_g, F_g, _ = feat.system([GM.number(x) for x in c], chart, GM.array(rows), GM, 1)
            F_g = [to_mp(f) for f in F_g]
        with mp.workprec(400):
            _, F_exact, _ = feat.system(c, chart, MP.array(rows), MP, 1)
        for fa, fi, fg, fe in zip(F_a, F_iv, F_g, F_exact):
            assert iv_lo(fa) <= fe <= iv_hi(fa)            # Arb encloses the exact gradient
            assert iv_lo(fi) <= fe <= iv_hi(fi)
            scale = max(abs(x) for x in F_exact) + 1
            assert abs(fg - fe) < mp.mpf(2) ** -140 * scale  # MPFR is a 160-bit evaluation of it


# --- the certificate's two routes -------------------------------------------------------------------
def _fit_pairs():
    """Every generated pair whose feature takes the fast route."""
    from reference.datasets.generate import GENERATED_PAIRS

    return [(f, c) for f, c in GENERATED_PAIRS if get_feature(f, c).fast_intervals
            and f not in ("ellipse", "ellipsoid")]  # the ellipse and ellipsoid: tests/reference/test_ellipse.py (their own construction, certificate and interval checks)


@pytest.mark.parametrize("feature,criterion", _fit_pairs())
def test_fast_and_mpmath_certificates_agree(feature, criterion, monkeypatch):
    """The fast route certifies every generated feature, and its values lie within the mpmath route's bounds."""
    from reference.fitting.fit import fit
    from reference.datasets.generate import construct, point_strings
    from reference.datasets.suites import example_design

    design = example_design(feature, criterion, decimals=None, seed=5, n_points=12, size=20.0, position=300.0,
                            residual=1e-3)
    pts = point_strings(construct(design))
    fast = fit(feature, pts, criterion=criterion, digits=20)
    assert fast.status == "certified", fast.message
    assert fast.internal["certificate"] == "fast"
    feat = get_feature(feature, criterion)
    monkeypatch.setattr(feat, "fast_intervals", False)
    slow = fit(feature, pts, criterion=criterion, digits=20)
    assert slow.status == "certified" and slow.internal["certificate"] == "iv"
    for k, v in fast.parameters.items():
        vs = v if isinstance(v, list) else [v]
        ws = slow.parameters[k] if isinstance(v, list) else [slow.parameters[k]]
        bf = fast.bounds[k] if isinstance(v, list) else [fast.bounds[k]]
        bs = slow.bounds[k] if isinstance(v, list) else [slow.bounds[k]]
        for a, b, ea, eb in zip(vs, ws, bf, bs):
            assert abs(mp.mpf(a) - mp.mpf(b)) <= mp.mpf(ea) + mp.mpf(eb), (k, a, b)
