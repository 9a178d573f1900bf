"""line2d, line3d and plane from the exact moments of their points (reference.geometry.moments).

The moment route is checked from three sides: against the per-point formulas
(E, F, J, the covariance's Gram sum and the residuals at 50 digits; the
enclosures of every interval backend containing the per-point value at 120
digits), against the fit that never forms the moments (the same published
document), and by rigid motions of the data (the same minimum).
"""
from __future__ import annotations

from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest
from mpmath import iv, mp

from reference.errors import InputError
from reference.fitting import fit as fit_module
from reference.fitting.fit import fit, prepare_points
from reference.geometry import get_feature
from reference.geometry.moments import Moments, point_moments
from reference.numerics import fastiv
from reference.numerics.arith import ARB, GM, IV, MP, arb_precision, arb_to_iv, gm_precision, to_mp
from reference.numerics.ddball import DDB, ddb, mid_rad_mpf

FEATURES = {"line2d": (2, 2), "plane": (3, 3), "line3d": (3, 4)}


def _cloud(name, n=120, seed=3, places=5):
    """Points near the feature, away from the origin, as decimal strings."""
    rng = np.random.default_rng(seed)
    d, _ = FEATURES[name]
    spread = {"line2d": [30, 0.2], "plane": [30, 10, 0.05], "line3d": [30, 0.1, 0.1]}[name]
    R, _ = np.linalg.qr(rng.standard_normal((d, d)))
    x = (rng.standard_normal((n, d)) * spread) @ R.T + rng.uniform(-200, 200, d)
    return [[f"{v:.{places}f}" for v in row] for row in x]


def _setup(name, pts):
    feat = get_feature(name, "orthogonal", "cartesian")
    _, c0, centred, X = prepare_points(pts, feat.dim)
    start = feat.orient(feat.initial_estimates(X)[0])
    chart = feat.chart_for(start)
    return feat, centred, X, chart, feat.from_canonical(start, chart)


def _rel(a, b):
    a = np.asarray(a, dtype=object).ravel()
    b = np.asarray(b, dtype=object).ravel()
    scale = max(abs(mp.mpf(x)) for x in a)
    return max(abs(mp.mpf(x) - mp.mpf(y)) for x, y in zip(a, b)) / scale


def test_exact_moments_are_the_exact_sums_on_every_path():
    cases = [
        [["1.5", "-2.25"], ["0.125", "3"], ["-7", "0.5"]],
        [["1e-30", "2"], ["3", "-1.000000000000000000000000001"]],   # beyond 22 places: the decimal path
        [["123456789012.5", "1"], ["-98765432109.25", "2"]],           # beyond 2^49 at 2 places
        [["1E+3", "2E+2"], ["-5", "7"]],                                  # positive exponents
    ]
    for rows in cases:
        dec = [[Decimal(x) for x in r] for r in rows]
        X = np.array([[float(x) for x in r] for r in dec])
        pm = point_moments(dec, X)
        fr = [[Fraction(x) for x in r] for r in dec]
        den = Fraction(10) ** pm.scale
        assert pm.n == len(rows)
        for j in range(2):
            assert Fraction(pm.first[j]) / den == sum(r[j] for r in fr)
            for k in range(2):
                assert Fraction(pm.second[j][k]) / den**2 == sum(r[j] * r[k] for r in fr)
        assert Fraction(pm.peak) / den == max(abs(x) for r in fr for x in r)


def test_exact_moments_of_many_points_cross_the_int64_blocks():
    rng = np.random.default_rng(11)
    rows = [[f"{v:.6f}" for v in r] for r in rng.uniform(-9e5, 9e5, (9000, 3))]   # |N| near 2^49
    dec = [[Decimal(x) for x in r] for r in rows]
    pm = point_moments(dec, np.array([[float(x) for x in r] for r in dec]))
    ints = [[int(x.scaleb(pm.scale)) for x in r] for r in dec]
    assert pm.scale == 6
    assert list(pm.first) == [sum(r[j] for r in ints) for j in range(3)]
    assert [list(r) for r in pm.second] == [[sum(r[j] * r[k] for r in ints) for k in range(3)] for j in range(3)]


def test_a_float_copy_that_is_not_the_decimals_is_not_trusted():
    dec = [[Decimal("0.1"), Decimal("0.2")], [Decimal("0.3"), Decimal("0.7")]]
    wrong = np.array([[0.1, 0.2], [0.3, 0.7000001]])
    pm = point_moments(dec, wrong)
    assert Fraction(pm.first[1]) / Fraction(10) ** pm.scale == Fraction("0.9")


@pytest.mark.parametrize("name", sorted(FEATURES))
def test_moments_give_the_per_point_objective_equations_jacobian_and_gram(name):
    feat, centred, X, chart, q64 = _setup(name, _cloud(name))
    pm = point_moments(centred, X)
    rng = np.random.default_rng(1)
    with mp.workdps(50):
        q = [mp.mpf(float(x)) + mp.mpf(float(e)) for x, e in zip(q64, 1e-3 * rng.standard_normal(len(q64)))]
        Xp, Xm = MP.array(centred), pm.in_backend(MP)
        E1, F1, J1 = feat.system(q, chart, Xp, MP, 2)
        E2, F2, J2 = feat.system(q, chart, Xm, MP, 2)
        assert abs(E1 - E2) <= mp.mpf(10) ** -45 * E1
        assert _rel(F1, F2) < mp.mpf(10) ** -45        # relative to the largest entry
        assert _rel(J1, J2) < mp.mpf(10) ** -45
        G1, G2 = feat.mixed_gram(q, chart, Xp, MP), feat.mixed_gram(q, chart, Xm, MP)
        assert _rel(G1, G2) < mp.mpf(10) ** -45
        J3, G3 = feat.hessian_and_mixed_gram(q, chart, Xm, MP)
        assert _rel(J3, J2) == 0 and _rel(G3, G2) == 0
        r1 = sum(r**2 for r in feat.residuals(q, chart, Xp, MP))
        r2 = sum(r**2 for r in feat.residuals(q, chart, Xm, MP))
        assert abs(r1 - r2) <= mp.mpf(10) ** -45 * r1
        with gm_precision(mp.prec):
            Eg, Fg, _ = feat.system([GM.number(x) for x in q], chart, pm.in_backend(GM), GM, 1)
        assert to_mp(Eg) == E2                          # exact, rounded once, in both
        assert _rel(F1, [to_mp(x) for x in Fg]) < mp.mpf(10) ** -45


@pytest.mark.parametrize("name", sorted(FEATURES))
def test_every_interval_backend_encloses_the_exact_per_point_values(name):
    feat, centred, X, chart, q64 = _setup(name, _cloud(name, n=60))
    pm = point_moments(centred, X)
    q = [mp.mpf(float(x)) for x in q64]              # exact binaries: every backend takes them exactly
    with mp.workdps(120):
        E9, F9, J9 = feat.system(q, chart, MP.array(centred), MP, 2)
        G9 = feat.mixed_gram(q, chart, MP.array(centred), MP)
    saved = iv.prec
    try:
        iv.prec = 160
        Ei, Fi, Ji = feat.system([iv.mpf(x) for x in q], chart, pm.in_backend(IV), IV, 2)
        assert E9 in Ei
        assert all(a in b for a, b in zip(F9, Fi))
        assert all(a in b for a, b in zip(J9.ravel(), Ji.ravel()))
        with arb_precision(160):
            _, Fa, Ja = feat.system([ARB.number(x) for x in q], chart, pm.in_backend(ARB), ARB, 2)
            assert all(a in arb_to_iv(b) for a, b in zip(F9, Fa))
            assert all(a in arb_to_iv(b) for a, b in zip(J9.ravel(), Ja.ravel()))
    finally:
        iv.prec = saved
    _, _, Jf = feat.system([fastiv.fiv(float(x)) for x in q], chart, pm.in_backend(fastiv.FIVB),
                           fastiv.FIVB.remembering(), 2)
    Jf = fastiv.fiv(Jf)
    assert all(mp.mpf(float(Jf.lo[i, j])) <= J9[i, j] <= mp.mpf(float(Jf.hi[i, j]))
               for i in range(J9.shape[0]) for j in range(J9.shape[1]))
    Jd, Gd = feat.hessian_and_mixed_gram([ddb(x) for x in q], chart, pm.in_backend(DDB), DDB)
    for ball, exact in ((Jd, J9), (Gd, G9)):
        for i in range(exact.shape[0]):
            for j in range(exact.shape[1]):
                m, r = mid_rad_mpf(ball[i, j])
                with mp.workdps(120):
                    assert abs(m - exact[i, j]) <= r


def _per_point(monkeypatch, feat):
    """Make ``fit`` take the points themselves for this feature (the route before the moments)."""
    monkeypatch.setattr(type(feat), "point_moments", lambda self, centred, X: centred)


@pytest.mark.parametrize("name", sorted(FEATURES))
def test_the_moment_route_publishes_the_per_point_document(name, monkeypatch):
    pts = _cloud(name, n=300, seed=7)
    got = fit(name, pts).to_dict()
    _per_point(monkeypatch, get_feature(name, "orthogonal", "cartesian"))
    want = fit(name, pts).to_dict()
    assert got["status"] == "certified"
    assert got == want


def test_the_moment_route_is_the_one_the_fit_takes(monkeypatch):
    seen = []
    real = fit_module.MomentData

    def spy(moments):
        seen.append(moments)
        return real(moments)

    monkeypatch.setattr(fit_module, "MomentData", spy)
    r = fit("plane", _cloud("plane", n=50))
    assert r.status == "certified" and len(seen) == 1 and seen[0].n == 50


def _rotate(rows, name):
    """An exact rigid motion: a rotation with rational entries (3-4-5 triangles) and a decimal shift."""
    if name == "line2d":
        R = [[Fraction(3, 5), Fraction(-4, 5)], [Fraction(4, 5), Fraction(3, 5)]]
        t = [Fraction("17.25"), Fraction("-3.5")]
    else:
        R = [[Fraction(3, 5), Fraction(-4, 5), 0], [Fraction(16, 25), Fraction(12, 25), Fraction(-3, 5)],
             [Fraction(12, 25), Fraction(9, 25), Fraction(4, 5)]]
        t = [Fraction("17.25"), Fraction("-3.5"), Fraction("250.125")]
    out = []
    for row in rows:
        x = [Fraction(v) for v in row]
        y = [sum(R[i][j] * x[j] for j in range(len(x))) + t[i] for i in range(len(x))]
        out.append([str(Decimal(v.numerator) / Decimal(v.denominator)) for v in y])   # exact: denominators 2^a 5^b
    return out, R


@pytest.mark.parametrize("name", sorted(FEATURES))
def test_a_rigid_motion_of_the_data_moves_the_fit_with_it(name):
    pts = _cloud(name, n=200, seed=5, places=4)
    moved, R = _rotate(pts, name)
    a, b = fit(name, pts), fit(name, moved)
    assert a.status == b.status == "certified"
    assert a.objective == b.objective and a.rms_residual == b.rms_residual
    key = a.internal["feature"].direction_entry
    with mp.workdps(50):
        da = [mp.mpf(x) for x in a.parameters[key]]
        db = [mp.mpf(x) for x in b.parameters[key]]
        turned = [sum(mp.mpf(R[i][j].numerator) / R[i][j].denominator * da[j] for j in range(len(da)))
                  for i in range(len(da))]
        sign = 1 if sum(x * y for x, y in zip(turned, db)) > 0 else -1
        bound = max(mp.mpf(x) for x in a.bounds[key]) + max(mp.mpf(x) for x in b.bounds[key])
        assert max(abs(sign * x - y) for x, y in zip(turned, db)) <= 3 * bound


def test_per_point_sensitivities_refuse_moments():
    feat, centred, X, chart, q64 = _setup("line2d", _cloud("line2d", n=10))
    pm = point_moments(centred, X)
    with pytest.raises(InputError, match="needs the points one by one"):
        feat.mixed(q64, chart, pm.in_backend(MP), MP)
    assert isinstance(pm.in_backend(MP), Moments)
