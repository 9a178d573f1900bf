"""The double-double polish and the certificate centred at its point (reference.fitting.fit._ddb_route).

The fast route may only save time: on the committed datasets it publishes the
references byte for byte, it falls back to the MPFR route whenever it is not
as good, and its pieces (the polish, the enclosure of J over the polish's box,
the decided strings, the gradient by moments in Arb) are each checked here.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from mpmath import iv, mp

from reference.datasets.dataset_file import DATASETS_DIR
from reference.fitting import fit as fit_module
from reference.fitting.certify import fiv_of_balls, krawczyk_balls
from reference.fitting.fit import _decided_string, fit, prepare_points
from reference.fitting.solver import polish, polish_ddb
from reference.geometry import base as base_module
from reference.geometry import get_feature
from reference.numerics.arith import ARB, GM, arb_precision, arb_to_iv, gm_precision, iv_hi, iv_lo, to_mp
from reference.numerics.ddball import DDB, DDBall, ddb

PUBLISHED = ("parameters", "bounds", "certified_digits", "rms_residual", "objective", "condition", "status",
             "message", "covariance", "working_digits", "starts", "distinct_minima", "ill_conditioned", "warnings")


def _dataset(name):
    return json.loads((DATASETS_DIR / "open" / f"{name}.json").read_text(encoding="ascii"))


def _spy_route(monkeypatch):
    taken = []
    real = fit_module._ddb_route

    def spied(*args):
        got = real(*args)
        taken.append(got is not None)
        return got

    monkeypatch.setattr(fit_module, "_ddb_route", spied)
    return taken


@pytest.mark.parametrize("name", ["circle2d-average-010", "sphere-lower-005", "circle3d-average-010",
                                  "circle3d-projected-lower-012", "cylinder-lower-003", "cone-lower-012",
                                  "torus-higher-004"])
def test_the_double_double_route_publishes_the_committed_reference(monkeypatch, name):
    doc = _dataset(name)
    taken = _spy_route(monkeypatch)
    res = fit(doc["feature"], doc["points"], criterion=doc["criterion"])
    assert taken == [True]
    got = res.to_dict()
    for key in PUBLISHED:
        assert got[key] == doc["reference"][key], key


def test_an_ill_conditioned_fit_keeps_the_mpfr_route(monkeypatch):
    # scaled condition 1.4e9: two double-double steps would stop far from the working precision,
    # so the route is not tried, and the MPFR polish publishes as before
    doc = _dataset("cone-higher-006")
    taken = _spy_route(monkeypatch)
    res = fit(doc["feature"], doc["points"], criterion=doc["criterion"])
    assert taken == []
    assert {k: res.to_dict()[k] for k in PUBLISHED} == {k: doc["reference"][k] for k in PUBLISHED}


def test_a_bound_that_is_the_box_width_keeps_the_mpfr_route(monkeypatch):
    # the normal is exactly (1, 0, 0): its strings are exact, its bounds are the box's half-widths (2.8e-50),
    # which only the MPFR route's own box prints (the double-double one is as narrow, not the same)
    doc = _dataset("circle3d-lower-008")
    taken = _spy_route(monkeypatch)
    res = fit(doc["feature"], doc["points"], criterion=doc["criterion"])
    assert taken == [False]
    assert res.to_dict()["bounds"] == doc["reference"]["bounds"]


def test_a_polish_that_does_not_settle_falls_back_to_the_same_result(monkeypatch):
    doc = _dataset("cylinder-lower-003")
    fast = fit(doc["feature"], doc["points"]).to_dict()
    real = fit_module.polish_ddb

    def unsettled(*args):
        got = real(*args)
        return type(got)(got.q, False, got.trace, got.box_mid, [], None)

    monkeypatch.setattr(fit_module, "polish_ddb", unsettled)
    taken = _spy_route(monkeypatch)
    slow = fit(doc["feature"], doc["points"]).to_dict()
    assert taken == [False]
    assert fast == slow


def _polished(name):
    doc = _dataset(name)
    feat = get_feature(doc["feature"], doc["criterion"], "cartesian")
    res = fit(doc["feature"], doc["points"], criterion=doc["criterion"])
    _, _, centred, X = prepare_points(doc["points"], feat.dim)
    return res, res.internal["feature"], res.internal["chart"], centred, X


def test_the_polish_reaches_the_mpfr_minimiser_and_encloses_j_over_its_box():
    res, feat, chart, centred, X = _polished("cone-lower-012")
    q_ref = list(res.internal["q"])
    q64 = np.array([float(x) for x in q_ref]) * (1 + 4e-16)       # about a float64 solution's accuracy
    size = float(np.max(np.abs(X)))
    scales = feat.scales(q64, size)
    H64 = np.asarray(feat.system(q64, chart, X, fit_module.F64, 2)[2], dtype=float)
    with mp.workdps(res.working_digits):
        got = polish_ddb(feat, DDB.array(centred), q64, chart, scales, H64)
        assert got.converged and [s.phase for s in got.trace] == ["newton-dd", "newton-dd"]
        err = max(abs(a - b) / (abs(b) + s) for a, b, s in zip(got.q, q_ref, scales))
        assert err < mp.mpf(10) ** -28
        # J over the box contains the Hessian at the certified point, evaluated in MPFR
        with gm_precision(mp.prec):
            Xg = GM.array(centred)
            H = feat.system([GM.number(x) for x in q_ref], chart, Xg, GM, 2)[2]
        JX = fiv_of_balls(got.J)
        for i in range(len(q_ref)):
            assert all(mp.mpf(JX.lo[i, j]) <= to_mp(H[i][j]) <= mp.mpf(JX.hi[i, j]) for j in range(len(q_ref)))
        # and the box holds the certified point
        for m, r, x in zip(got.box_mid, got.box_rad, q_ref):
            assert abs(x - m) < r


def test_the_certificate_is_as_narrow_as_from_the_mpfr_centre(monkeypatch):
    """The box centred at the ~32-digit point is as narrow as the one centred at the working-precision point."""
    doc = _dataset("torus-higher-004")
    widths = {}

    def spy(name):
        real = getattr(fit_module, name)

        def spied(*args, **kwargs):
            enc = real(*args, **kwargs)
            widths[name] = max((hi - lo) / (abs(lo) + s) for lo, hi, s in zip(enc.lo, enc.hi, args[2]))
            return enc

        monkeypatch.setattr(fit_module, name, spied)

    spy("krawczyk_balls")
    spy("krawczyk")
    fit(doc["feature"], doc["points"])
    monkeypatch.setattr(fit_module, "_ddb_route", lambda *args: None)
    fit(doc["feature"], doc["points"])
    fast, slow = widths["krawczyk_balls"], widths["krawczyk"]
    assert fast < 3 * slow


def test_balls_become_float64_intervals_that_contain_them():
    rng = np.random.default_rng(3)
    hi = rng.standard_normal(50) * 10.0 ** rng.integers(-30, 30, 50)
    lo = hi * 2.0**-54 * rng.uniform(-1, 1, 50)
    rad = np.abs(hi) * 2.0**-100 * rng.uniform(0, 1, 50)
    F = fiv_of_balls(DDBall(hi, lo, rad))
    for h, l, r, a, b in zip(hi, lo, rad, F.lo, F.hi):
        with mp.workprec(2200):             # hi + lo − rad exactly
            mid = mp.mpf(h) + mp.mpf(l)
            assert mp.mpf(a) <= mid - mp.mpf(r) and mid + mp.mpf(r) <= mp.mpf(b)
    with pytest.raises(ArithmeticError):
        fiv_of_balls(DDBall(np.array([1e308]), np.array([0.0]), np.array([1e308])))


def test_a_string_is_decided_only_when_the_whole_enclosure_prints_it():
    with mp.workdps(40):
        assert _decided_string(mp.mpf("1.2345678901"), mp.mpf("1.2345678902"), 5, 100) == "1.2346"
        assert _decided_string(mp.mpf("1.23454999"), mp.mpf("1.23455001"), 5, 100) is None
        # the widening: 16 times the width, and 16 ulps per term of the sum
        assert _decided_string(mp.mpf("1.234549"), mp.mpf("1.2345491"), 5, 100) is None
        # just below the point where the printed string turns (mpmath's own rounding, found by bisection)
        a, b = mp.mpf("1.2345"), mp.mpf("1.2346")
        for _ in range(200):
            m = (a + b) / 2
            a, b = (m, b) if mp.nstr(m, 5) == "1.2345" else (a, m)
        x = a - mp.mpf(10) ** -37
        assert _decided_string(x, x, 5, 1) == "1.2345" and _decided_string(x, x, 5, 10**6) is None
        assert _decided_string(mp.mpf("-1e-30"), mp.mpf("1e-30"), 5, 100) is None
        assert _decided_string(mp.mpf(2), mp.mpf(1), 5, 100) is None


def test_the_ball_test_says_when_it_cannot_decide():
    # F = x² − 2 near √2 with J enclosed over a box that the test's boxes leave: undecided, not failed
    gradient = lambda c: [iv.mpf(c[0]) ** 2 - 2]
    with mp.workdps(30):
        iv.prec = mp.prec
        try:
            c = [mp.sqrt(2) + mp.mpf(10) ** -20]
            J = DDBall(np.array([[2 * 2**0.5]]), np.zeros((1, 1)), np.array([[1e-10]]))
            narrow = [(c[0] - mp.mpf(10) ** -25, c[0] + mp.mpf(10) ** -25)]
            enc = krawczyk_balls(gradient, c, [1], [[0]], J, narrow, [[2 * 2**0.5]])
            assert not enc.success and enc.method == "undecided"
            wide = [(c[0] - mp.mpf(10) ** -10, c[0] + mp.mpf(10) ** -10)]
            enc = krawczyk_balls(gradient, c, [1], [[0]], J, wide, [[2 * 2**0.5]])
            assert enc.success and enc.positive_definite and enc.lo[0] <= mp.sqrt(2) <= enc.hi[0]
            assert enc.hi[0] - enc.lo[0] < mp.mpf(10) ** -28
        finally:
            iv.prec = 53


@pytest.mark.parametrize("name", ["cone-lower-012", "torus-higher-004", "circle3d-average-010"])
def test_the_gradient_by_moments_encloses_the_per_point_sum(monkeypatch, name):
    res, feat, chart, centred, X = _polished(name)
    q = list(res.internal["q"])
    with mp.workdps(res.working_digits):
        iv.prec = mp.prec
        try:
            with gm_precision(mp.prec):
                F_gm = [to_mp(x) for x in feat.system([GM.number(x) for x in q], chart, GM.array(centred), GM, 1)[1]]
            with arb_precision(iv.prec):
                Xa = ARB.array(centred)
                qa = [ARB.number(x) for x in q]
                by_moments = [arb_to_iv(f) for f in feat.system(qa, chart, Xa, ARB, 1)[1]]
                monkeypatch.setattr(base_module, "ENCLOSING_BACKENDS", ())
                per_point = [arb_to_iv(f) for f in feat.system(qa, chart, Xa, ARB, 1)[1]]
        finally:
            iv.prec = 53
    for a, b, g in zip(by_moments, per_point, F_gm):
        # the same number: the enclosures overlap, and each holds MPFR's value up to its rounding
        assert iv_lo(a) <= iv_hi(b) and iv_lo(b) <= iv_hi(a)
        tol = (iv_hi(b) - iv_lo(b)) * 1000
        assert iv_lo(a) - tol <= g <= iv_hi(a) + tol
