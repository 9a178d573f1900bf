"""Per-point distance differences from the parameters' differences (reference.compare.difference).

The double-double differences are checked against d_T − d_R evaluated point by
point in mpmath at 100 digits, for submissions from a few units in the 15th
digit to a thousandth away (and, for axis features, a point elsewhere on the
axis and the direction reversed); and the report of a submission equal to the
reference in float64 against the exhaustive path, with no mpmath sum over the
points.
"""
from __future__ import annotations

import numpy as np
import pytest
from mpmath import mp

from reference.compare import compare, core, prepare
from reference.compare import difference as D
from reference.compare import measures as M

from .compare_cases import geometries, ref_block, sub
from .test_compare_uncertainty import _perturb, _random_feature

CASES = [(f, "orthogonal") for f in D.FEATURES] + [("circle3d", "projected")]


def _elsewhere_on_the_axis(feature, T):
    """The same feature written with another axis point (30 along the axis) and, where free, the other sign."""
    T = dict(T)
    n = T["direction"]
    norm = mp.sqrt(sum(x * x for x in n))
    T["point"] = [a + 30 * x / norm for a, x in zip(T["point"], n)]
    if feature == "cone":
        T["radius"] = T["radius"] + 30 * mp.tan(T["apex_angle_deg"] * mp.pi / 360)
    else:
        T["direction"] = [-x for x in n]
    return T


def _differences(feature, criterion, ref, subm, pts):
    with geometries(feature, ref, subm, pts, core.WORKING_DIGITS) as (P, B, Rm, Tm):
        return D.distance_differences(feature, criterion, Rm, Tm, P, ("test",), float(mp.mpf(2) ** (12 - mp.prec)))


def _exact(feature, criterion, ref, subm, pts):
    with geometries(feature, ref, subm, pts, 100) as (P, B, Rm, Tm):
        X = P.mp_points()
        dT, dR = M.distances(feature, Tm, X, B, criterion), M.distances(feature, Rm, X, B, criterion)
        if not isinstance(dT, tuple):
            dT, dR = (dT,), (dR,)
        return [[t - r for t, r in zip(a, b)] for a, b in zip(dT, dR)]


@pytest.mark.parametrize("feature,criterion", CASES)
def test_the_differences_enclose_the_exact_ones_and_keep_their_digits(feature, criterion):
    rng = np.random.default_rng(50 + CASES.index((feature, criterion)))
    for scale in ("1e-15", "1e-9", "1e-3", "moved"):
        Rx, pts = _random_feature(feature, rng)
        Tx = _perturb(Rx, rng, mp.mpf("1e-12" if scale == "moved" else scale))
        if scale == "moved":
            if "direction" not in Tx:
                continue
            Tx = _elsewhere_on_the_axis(feature, Tx)
        ref, subm = ref_block(Rx), sub(feature, Tx)
        got = _differences(feature, criterion, ref, subm, pts)
        for stage, exact in zip(got, _exact(feature, criterion, ref, subm, pts)):
            top = max(abs(x) for x in exact)
            for i, x in enumerate(exact):
                v = mp.mpf(float(stage.hi[i])) + mp.mpf(float(stage.lo[i]))
                e = mp.mpf(float(stage.err[i]))
                assert abs(v - x) <= e, (feature, scale, i)
                # 25 digits of the difference itself: subtracting two double-double distances keeps about 16
                assert e <= top * mp.mpf(10) ** -25, (feature, scale, i, e, top)


@pytest.mark.parametrize("feature,criterion", CASES)
def test_a_submission_equal_to_the_reference_in_float64_is_scored_without_an_mpmath_sum(feature, criterion, monkeypatch):
    rng = np.random.default_rng(70 + CASES.index((feature, criterion)))
    Rx, pts = _random_feature(feature, rng)
    ref = ref_block(Rx, bound="1e-30")
    P = prepare(feature, pts)
    calls = []
    real = M.objective
    monkeypatch.setattr(core.M, "objective", lambda *a, **k: calls.append(a) or real(*a, **k))
    floats = {k: [float(x) for x in v] if isinstance(v, list) else float(v) for k, v in Rx.items()}
    fast = compare(feature, ref, {"feature": feature, "parameters": floats}, P, criterion=criterion)
    assert not calls
    slow = compare(feature, ref, {"feature": feature, "parameters": floats}, pts, criterion=criterion, exhaustive=True)
    assert fast.to_dict() == slow.to_dict()
    assert fast.objective_excess != 0


def _scan(rng):
    """Range points on the near side of a sphere 1 m from the scanner, one ray grazing the reference (q = R)."""
    c = [mp.mpf(1000) + mp.mpf(1) / 3, mp.mpf(40), mp.mpf(0)]
    r = mp.mpf(40)
    pts = [[f"{float(c[0]):.6f}", "0", "0"]]       # the ray along x touches the reference (q = R)
    for _ in range(60):
        v = rng.normal(size=3)
        v[0] = -abs(v[0]) - 0.5
        v /= np.linalg.norm(v)
        pts.append([f"{float(c[i]) + (40 + rng.normal(0, 0.05)) * v[i]:.6f}" for i in range(3)])
    return pts, {"center": c, "radius": r}


def test_scan_ray_differences_enclose_the_exact_ones():
    """Range data: ray by ray on the branch both spheres take, the tangent ray in mpmath, all enclosed."""
    rng = np.random.default_rng(91)
    pts, R = _scan(rng)
    ref = ref_block(R)
    P = prepare("sphere", pts)
    mp.dps = 60
    for scale in ("1e-15", "1e-9", "1e-3"):
        T = {"center": [x + mp.mpf(scale) * mp.mpf(float(rng.standard_normal())) for x in R["center"]],
             "radius": R["radius"] + mp.mpf(scale)}
        subm = sub("sphere", T)
        with geometries("sphere", ref, subm, pts, core.WORKING_DIGITS) as (_, B, Rm, Tm):
            origin = [-mp.mpf(str(c)) for c in P.c0]      # the scanner, at the working precision as in compare
            (got,) = D.distance_differences("sphere", "directional", Rm, Tm, P, ("test", scale),
                                            float(mp.mpf(2) ** (12 - mp.prec)), origin)
        with geometries("sphere", ref, subm, pts, 100) as (P100, B, Rm, Tm):
            o = [-mp.mpf(str(c)) for c in P100.c0]
            X = P100.mp_points()
            exact = [t - r for t, r in zip(M.distances("sphere", Tm, X, B, "directional", o),
                                           M.distances("sphere", Rm, X, B, "directional", o))]
        top = max(abs(x) for x in exact)
        for i, x in enumerate(exact):
            v = mp.mpf(float(got.hi[i])) + mp.mpf(float(got.lo[i]))
            assert abs(v - x) <= mp.mpf(float(got.err[i])), (scale, i)
            assert mp.mpf(float(got.err[i])) <= top * mp.mpf(10) ** -25, (scale, i)


def test_a_scan_equal_to_the_reference_in_float64_is_scored_without_an_mpmath_sum(monkeypatch):
    mp.dps = 60
    pts, R = _scan(np.random.default_rng(92))
    ref = ref_block(R, bound="1e-30")
    P = prepare("sphere", pts)
    calls = []
    real = M.objective
    monkeypatch.setattr(core.M, "objective", lambda *a, **k: calls.append(a) or real(*a, **k))
    floats = {"center": [float(x) for x in R["center"]], "radius": float(R["radius"]) + 2.0**-47}
    fast = compare("sphere", ref, {"feature": "sphere", "parameters": floats}, P, criterion="directional")
    assert not calls
    slow = compare("sphere", ref, {"feature": "sphere", "parameters": floats}, pts, criterion="directional",
                   exhaustive=True)
    assert fast.to_dict() == slow.to_dict()
    assert fast.objective_excess != 0
