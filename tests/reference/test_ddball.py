"""Double-double balls (reference.numerics.ddball): every ball encloses the exact value, also on adversarial
inputs, and the radii stay near 2⁻¹⁰⁶ of the magnitudes where nothing cancels; the covariance built on them
is the MPFR route's, and the MPFR route is taken whenever the radii cannot decide a published string.
"""
from __future__ import annotations

import json
from fractions import Fraction

import numpy as np
import pytest
from mpmath import mp

from reference.datasets.dataset_file import DATASETS_DIR
from reference.fitting import sensitivity
from reference.fitting.fit import fit, prepare_points
from reference.numerics import ddball
from reference.numerics.ddball import DDB, DDBall, ddb, dsqrt, from_decimals


def _exact(x: DDBall, i=()):
    return Fraction(float(x.hi[i])) + Fraction(float(x.lo[i])), Fraction(float(x.rad[i]))


def _encloses(x: DDBall, truth) -> bool:
    """Whether every element's ball holds the exact value truth[i] (Fractions)."""
    for i in np.ndindex(x.shape):
        m, r = _exact(x, i)
        if abs(truth[i] - m) > r:
            return False
    return True


def _frac(a):
    return np.vectorize(lambda v: Fraction(v) if not isinstance(v, Fraction) else v, otypes=[object])(a)


def _adversarial(rng, n):
    """Values with cancellation to the last bit, huge and tiny magnitudes, and exact ties."""
    base = rng.standard_normal(n) * 10.0 ** rng.integers(-12, 12, n)
    near = base * (1 + rng.choice([0.0, 2.0**-52, -(2.0**-52), 2.0**-30], n))
    return base, -near


def test_sums_products_and_quotients_enclose_the_exact_values_on_adversarial_inputs():
    rng = np.random.default_rng(16)
    a, b = _adversarial(rng, 400)
    c = rng.standard_normal(400) * 1e-8
    A = ddb(a) + ddb(c)          # a + c as a double-double (c far below a's ulp for many)
    B = ddb(b)
    fa, fb, fc = _frac(a), _frac(b), _frac(c)
    s = A + B                    # cancels a against ≈ −a
    assert _encloses(s, fa + fc + fb)
    p = (A + B) * (A - B) * A
    assert _encloses(p, (fa + fc + fb) * (fa + fc - fb) * (fa + fc))
    q = (A * A + 1) / (B * B + 3)
    assert _encloses(q, ((fa + fc) ** 2 + 1) / (fb ** 2 + 3))


def test_a_long_sum_with_cancellation_is_enclosed():
    rng = np.random.default_rng(5)
    x = rng.standard_normal(10_001) * 1e3
    x = np.concatenate([x, -x[:-1] * (1 + 2.0**-50)])   # cancels to a remainder of ~1e-12 of the terms
    got = ddb(x).sum()
    assert _encloses(got.reshape(1), np.array([sum(_frac(x), Fraction(0))], dtype=object))


def test_square_roots_are_enclosed_and_tight():
    rng = np.random.default_rng(7)
    v = rng.uniform(0, 1e6, 300)
    v[:3] = [0.0, 1e-300, 2.0]
    x = ddb(v) + ddb(rng.uniform(0, 1e-20, 300))
    r = dsqrt(x)
    for i in range(300):
        m, rad = _exact(r, (i,))
        mx, _ = _exact(x, (i,))
        # m − rad ≤ √x ≤ m + rad, checked by squaring (both sides nonnegative)
        assert max(m - rad, 0) ** 2 <= mx <= (m + rad) ** 2
        if mx > 1:
            assert rad <= Fraction(1, 2**100) * m   # tight: about 2⁻¹⁰⁶ of the root


def test_decimals_are_split_exactly_and_long_ones_take_the_decimal_route():
    rows = [["12.34567", "-0.00001"], ["123456789.123456789123456789", "1e-30"], ["0.1", "-7"]]
    X = from_decimals(rows)
    truth = np.array([[Fraction(v) for v in r] for r in rows], dtype=object)
    assert _encloses(X, truth)
    m, r = _exact(X, (0, 0))
    assert r <= Fraction(1, 2**100) * m


def test_trigonometric_functions_enclose_mpmath_at_300_bits():
    x = ddb(np.array([0.0, 1e-8, 1.0, 3.14159, 1e3])) + ddb(np.array([0.0, 1e-30, 1e-20, 0.0, 1e-15]))
    s, c = DDB.sin(x), DDB.cos(x)
    with mp.workprec(300):
        for i in range(5):
            m = ddball.to_mpf(x[i])
            for got, f in ((s, mp.sin), (c, mp.cos)):
                mid, rad = ddball.mid_rad_mpf(got[i])
                assert abs(f(m) - mid) <= rad


def test_what_a_ball_cannot_decide_raises():
    x = ddb(np.array([1.0, -1.0])) * ddb(np.array([1e-20, 1e-20]))
    with pytest.raises(TypeError):
        bool(x[0] > 0)
    with pytest.raises(ArithmeticError):
        dsqrt(DDBall(np.array([0.0]), np.array([0.0]), np.array([1e-30])) - 1e-31)
    with pytest.raises(ArithmeticError):
        DDBall(np.array([1.0])) / DDBall(np.array([1e-30]), rad=np.array([1e-29]))
    with pytest.raises(ArithmeticError):
        DDBall(np.array([1e300])) * DDBall(np.array([1e300]))


# --- the covariance on balls ----------------------------------------------------------------------------
COV_CASES = ["plane-higher-003", "cylinder-average-002", "torus-lower-001", "circle3d-projected-average-003",
             "line3d-higher-001", "sphere-higher-004"]


def _case(name):
    path = DATASETS_DIR / "open" / f"{name}.json"
    if not path.exists():
        pytest.skip(f"no dataset {name}")
    doc = json.loads(path.read_text())
    res = fit(doc["feature"], doc["points"], criterion=doc["criterion"])
    feat, chart, q = res.internal["feature"], res.internal["chart"], res.internal["q"]
    _, _, centred, _ = prepare_points(doc["points"], feat.dim)
    return res, feat, chart, q, centred


@pytest.mark.parametrize("name", COV_CASES)
def test_the_ball_route_decides_and_gives_the_mpfr_routes_strings(name):
    res, feat, chart, q, centred = _case(name)
    objective = mp.mpf(res.objective)
    with mp.workprec(sensitivity.WORK_BITS):
        fast = sensitivity._ball_covariance(feat, q, chart, centred, None, objective, 0.0)
    assert fast is not None, "the balls should decide every string of a well-conditioned fit"
    slow = sensitivity.canonical_covariance(feat, q, chart, centred, None, objective, balls=False)
    assert [[f"{x:.6e}" for x in r] for r in fast[0]] == [[f"{x:.6e}" for x in r] for r in slow[0]]
    assert f"{fast[2]:.6e}" == f"{slow[2]:.6e}" and fast[3] == slow[3]
    assert f"{fast[4]:.3e}" == f"{slow[4]:.3e}"


def test_wide_balls_fall_back_to_mpfr(monkeypatch):
    """Radii inflated far beyond a printed digit: the ball route declines and the published values are unchanged."""
    res, feat, chart, q, centred = _case("plane-higher-003")
    objective = mp.mpf(res.objective)
    want = sensitivity.canonical_covariance(feat, q, chart, centred, None, objective, balls=False)
    monkeypatch.setattr(ddball, "_ETA", 1e-3)    # every product's radius at least 1e-3
    with mp.workprec(sensitivity.WORK_BITS):
        assert sensitivity._ball_covariance(feat, q, chart, centred, None, objective, 0.0) is None
    assert sensitivity.canonical_covariance(feat, q, chart, centred, None, objective) == want


def test_an_entry_whose_interval_straddles_a_printed_digit_or_the_floor_is_undecided():
    with mp.workprec(128):
        cov = mp.matrix([[mp.mpf("1.2345675"), mp.mpf("1e-30")], [mp.mpf("1e-30"), mp.mpf(1)]])
        tight = mp.matrix([[mp.mpf("1e-20"), mp.mpf("1e-50")], [mp.mpf("1e-50"), mp.mpf("1e-20")]])
        assert sensitivity._decided_entry(cov, tight, 1, 1, mp.mpf(1)) == 1.0
        assert sensitivity._decided_entry(cov, tight, 0, 1, mp.mpf(1)) == 0.0     # far below 1e-24 √(C_ii C_jj)
        # 1.2345675 ± 1e-7 holds both 1.234567e+00 and 1.234568e+00
        wide = mp.matrix([[mp.mpf("1e-7"), mp.mpf("1e-50")], [mp.mpf("1e-50"), mp.mpf("1e-20")]])
        assert sensitivity._decided_entry(cov, wide, 0, 0, mp.mpf(1)) is None
        # a correlation at the floor within its bound
        at_floor = mp.matrix([[mp.mpf(1), mp.mpf("1e-24")], [mp.mpf("1e-24"), mp.mpf(1)]])
        err = mp.matrix([[mp.mpf("1e-40"), mp.mpf("1e-30")], [mp.mpf("1e-30"), mp.mpf("1e-40")]])
        assert sensitivity._decided_entry(at_floor, err, 0, 1, mp.mpf(1)) is None


def test_fused_sums_over_points_enclose_the_exact_sums():
    """pair_sums, outer_sum, @ and einsum (the covariance's sums over points) against exact rational sums."""
    rng = np.random.default_rng(11)
    n, k = 37, 4
    a = rng.standard_normal((n, k)) * 10.0 ** rng.integers(-3, 4, (n, k))
    c = rng.standard_normal((n, k))
    A = ddb(a) * ddb(1 + 2.0**-40) + ddb(a * 1e-20)       # low parts that are not zero
    C = ddb(c) / 3
    fa = _frac(a) * Fraction(1 + 2.0**-40) + _frac(a * 1e-20)
    fc = _frac(c) / 3
    assert _encloses(A, fa) and _encloses(C, fc)
    rows, cols = np.triu_indices(k)
    got = ddball.pair_sums([(A, C)], [(C, A)], k)
    want = [sum(fa[i, r] * fc[i, c_] + fc[i, r] * fa[i, c_] + fc[i, c_] * fa[i, r] for i in range(n))
            for r, c_ in zip(rows, cols)]
    assert _encloses(got, np.array(want, dtype=object))
    outer = ddball.outer_sum(A.T)
    for r in range(k):
        for c_ in range(k):
            assert _encloses(outer[r, c_].reshape(1), np.array([sum(fa[i, r] * fa[i, c_] for i in range(n))],
                                                                 dtype=object))
    mm = A.T @ C
    assert _encloses(mm, np.array([[sum(fa[i, r] * fc[i, c_] for i in range(n)) for c_ in range(k)]
                                   for r in range(k)], dtype=object))
    es = np.einsum("nk,nj->kj", A, C)
    assert _encloses(es, np.array([[sum(fa[i, r] * fc[i, c_] for i in range(n)) for c_ in range(k)]
                                   for r in range(k)], dtype=object))


def test_sliced_products_enclose_the_exact_sum_of_products():
    """ddball._gram by error-free slices and BLAS (the covariance's Gram sums): the ball holds Σ_i a_i c_i exactly."""
    from fractions import Fraction

    from reference.numerics import ddball

    rng = np.random.default_rng(11)
    for m, k, spread in [(300, 5, 0), (5000, 4, 6), (9000, 6, 3)]:
        hi = rng.normal(size=(m, k)) * 10.0 ** rng.integers(-20, 20, size=k) * 10.0 ** rng.integers(-spread, 1, size=(m, k))
        hi[:, 0] *= 0 if m == 300 else 1             # a zero column slices to zero
        hi, lo = ddball._two_sum(hi, hi * rng.uniform(-1, 1, size=hi.shape) * 2.0**-53)
        A = DDBall(hi, lo)
        G = ddball._gram(A, A)
        assert not ddball._slices_cost_more(A, A, k * (k + 1) // 2)      # this size takes the sliced route
        for r in range(k):
            for c in range(r, k):
                exact = sum((Fraction(float(hi[i, r])) + Fraction(float(lo[i, r])))
                            * (Fraction(float(hi[i, c])) + Fraction(float(lo[i, c]))) for i in range(m))
                mid = Fraction(float(G.hi[r, c])) + Fraction(float(G.lo[r, c]))
                assert abs(mid - exact) <= Fraction(float(G.rad[r, c]))
                # and as tight as the ball products' trees: 1e-29 of the sum of magnitudes
                scale = sum(abs(Fraction(float(hi[i, r])) * Fraction(float(hi[i, c]))) for i in range(m))
                assert G.rad[r, c] <= 1e-29 * float(scale) + 1e-290     # (2⁻¹⁰⁰⁰ per point for underflow)


@pytest.mark.parametrize("name", ["cone-lower-012", "torus-lower-001"])
def test_the_ball_route_takes_the_polishs_enclosure_of_j_and_gives_the_mpfr_routes_strings(monkeypatch, name):
    """fit() hands the double-double polish's J (over a box holding the minimiser) to the covariance: only the gram is summed."""
    from reference.geometry.base import Feature
    seen = []
    real = sensitivity._ball_covariance

    def spied(*args, **kwargs):
        got = real(*args, **kwargs)
        seen.append((args[-1] if len(args) > 8 else kwargs.get("hessian"), got))
        return got

    evaluated = []
    real_both = Feature.hessian_and_mixed_gram
    monkeypatch.setattr(sensitivity, "_ball_covariance", spied)
    monkeypatch.setattr(Feature, "hessian_and_mixed_gram",
                        lambda self, *a, **k: evaluated.append(1) or real_both(self, *a, **k))
    res, feat, chart, q, centred = _case(name)
    assert len(seen) == 1
    hessian, fast = seen[0]
    assert hessian is not None and fast is not None
    assert sensitivity._box_holds(hessian[0], hessian[1], q)
    assert evaluated == []
    monkeypatch.undo()
    slow = sensitivity.canonical_covariance(feat, q, chart, centred, None, mp.mpf(res.objective), balls=False)
    assert [[f"{x:.6e}" for x in r] for r in res.covariance] == [[f"{x:.6e}" for x in r] for r in slow[0]]
    assert f"{res.sigma:.6e}" == f"{slow[2]:.6e}" and f"{res.condition:.3e}" == f"{slow[4]:.3e}"


def test_a_box_that_does_not_hold_the_minimiser_is_not_used():
    with mp.workprec(128):
        mid = [mp.mpf(1), mp.mpf(2)]
        assert sensitivity._box_holds(mid, [1e-20, 1e-20], [mp.mpf(1) + mp.mpf("1e-21"), mp.mpf(2)])
        assert not sensitivity._box_holds(mid, [1e-20, 1e-20], [mp.mpf(1), mp.mpf(2) - mp.mpf("2e-20")])
        assert not sensitivity._box_holds(mid, [1e-20], [mp.mpf(1), mp.mpf(2)])
