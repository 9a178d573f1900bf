"""The sphere's and 2D circle's objective excess from per-dataset moments (reference.compare.taylor).

The enclosure is checked against E_T − E_R summed point by point in mpmath at
80 digits, from submissions equal to the reference to 40 digits out to ones
farther off than the data's radius, and the report it gives against the
exhaustive path.
"""
from __future__ import annotations

from decimal import Decimal

import numpy as np
import pytest
from mpmath import mp

from reference.compare import compare, core, prepare
from reference.compare import measures as M
from reference.compare import taylor as TY
from reference.compare.submission import parse_reference, parse_submission

from .compare_cases import ref_block, sub


def _points(k, n, rng, cap=1.0, noise=1e-3, polar=False):
    """n points near the unit-ish sphere (k = 3) or circle (k = 2) centred at (3, −2[, 1]), radius 7, on a cap."""
    c = np.array([3.0, -2.0, 1.0][:k])
    if k == 3:
        v = rng.standard_normal((n, 3))
        v[:, 2] = np.abs(v[:, 2]) + (1 - cap) * 4     # a cap about +z when cap < 1
    else:
        t = rng.uniform(0, 2 * np.pi * cap, n)
        v = np.c_[np.cos(t), np.sin(t)]
    v /= np.linalg.norm(v, axis=1)[:, None]
    X = c + (7 + noise * rng.standard_normal(n))[:, None] * v
    if polar:
        d = np.linalg.norm(X, axis=1)
        return [[f"{a:.6f}", f"{b:.9f}", f"{g:.9f}"]
                for a, b, g in zip(d, np.arctan2(X[:, 1], X[:, 0]), np.arcsin(X[:, 2] / d))]
    return [[f"{x:.5f}" for x in row] for row in X]


def _reference(k):
    return {"center": [mp.mpf("3.0000012"), mp.mpf("-1.9999993"), mp.mpf("0.99999991")][:k], "radius": mp.mpf("7.0000004")}


def _exact_excess(feature, ref, subm, pts, coordinates="cartesian"):
    """E_T − E_R over every point in mpmath at 80 digits."""
    with mp.workdps(80):
        P = prepare(feature, pts, coordinates=coordinates)
        B = M.Arith(mp)
        R = parse_reference(feature, ref)
        T = parse_submission(feature, subm)
        Rm, Tm = M.geometry(R, B, P.c0, False), M.geometry(T, B, P.c0, False)
        X = P.mp_points()
        return M.objective(feature, Tm, X, B) - M.objective(feature, Rm, X, B)


def _enclosure(feature, ref, subm, pts, coordinates="cartesian"):
    P = prepare(feature, pts, coordinates=coordinates)
    with mp.workdps(core.WORKING_DIGITS):
        R = parse_reference(feature, ref)
        T = parse_submission(feature, subm)
        Rm = M.geometry(R, M.Arith(mp), P.c0, False)
        moments = TY.sphere_moments(P.columns(), Rm["pos"], Rm["r"], float(mp.mpf(2) ** (12 - mp.prec)))
        return TY.sphere_excess(moments, *core._sphere_delta(R, T))


def _moved(ref, step, rng, k):
    d = rng.standard_normal(k + 1)
    return {"center": [x + mp.mpf(float(e)) * step for x, e in zip(ref["center"], d[:k])],
            "radius": ref["radius"] + mp.mpf(float(d[k])) * step}


CASES = [("sphere", 3, 1.0, False), ("sphere", 3, 0.15, False), ("circle2d", 2, 1.0, False),
         ("circle2d", 2, 0.05, False), ("sphere", 3, 1.0, True)]


@pytest.mark.parametrize("feature,k,cap,polar", CASES)
def test_the_moment_enclosure_holds_the_exact_excess_near_and_far(feature, k, cap, polar):
    rng = np.random.default_rng(7 + k + int(cap * 10) + polar)
    pts = _points(k, 60, rng, cap=cap, polar=polar)
    coords = "polar" if polar else "cartesian"
    mp.dps = 60
    R = _reference(k)
    ref = ref_block(R, bound="1e-30")
    for step in ("1e-40", "1e-25", "1e-15", "1e-12", "1e-8", "1e-4", "0.01", "0.5"):
        for digits in (45, 17):
            T = _moved(R, mp.mpf(step), rng, k)
            subm = sub(feature, T, digits)
            exact = _exact_excess(feature, ref, subm, pts, coords)
            got = _enclosure(feature, ref, subm, pts, coords)
            assert got is not None, (step, digits)
            value, err = got
            assert abs(value - exact) <= err, (feature, step, digits, value, exact, err)
            if mp.mpf(step) <= mp.mpf("1e-8") and exact != 0:
                # not vacuous: more digits than the report prints; the remainder's share shrinks with the step
                tol = mp.mpf("1e-12") if mp.mpf(step) <= mp.mpf("1e-12") else mp.mpf("1e-8")
                assert err <= tol * abs(exact), (feature, step, digits, err / abs(exact))


def test_a_diameter_is_read_as_twice_the_radius():
    rng = np.random.default_rng(5)
    pts = _points(3, 40, rng)
    mp.dps = 60
    R = _reference(3)
    ref = ref_block(R, bound="1e-30")
    T = _moved(R, mp.mpf("1e-9"), rng, 3)
    by_r = sub("sphere", T, 20)
    by_d = {"feature": "sphere", "parameters": {"center": by_r["parameters"]["center"],
                                                "diameter": str(2 * Decimal(by_r["parameters"]["radius"]))}}
    a, b = _enclosure("sphere", ref, by_r, pts), _enclosure("sphere", ref, by_d, pts)
    assert a == b


def test_no_enclosure_when_the_submission_is_farther_off_than_the_nearest_point():
    rng = np.random.default_rng(6)
    pts = _points(3, 40, rng)
    mp.dps = 60
    R = _reference(3)
    far = {"center": [x + 9 for x in R["center"]], "radius": R["radius"]}
    assert _enclosure("sphere", ref_block(R, bound="1e-30"), sub("sphere", far, 20), pts) is None
    # the comparison still reports the excess, from the points
    fast = compare("sphere", ref_block(R, bound="1e-30"), sub("sphere", far, 20), pts)
    slow = compare("sphere", ref_block(R, bound="1e-30"), sub("sphere", far, 20), pts, exhaustive=True)
    assert fast.to_dict() == slow.to_dict()


@pytest.mark.parametrize("feature,k", [("sphere", 3), ("circle2d", 2)])
def test_float64_fits_are_scored_from_the_moments_with_the_exhaustive_report(feature, k, monkeypatch):
    """Submissions as a float64 fitter writes them: no pass over the points for T, the same report as the oracle."""
    rng = np.random.default_rng(11 + k)
    pts = _points(k, 200, rng)
    mp.dps = 60
    R = _reference(k)
    ref = ref_block(R, bound="1e-30")
    P = prepare(feature, pts)
    calls = []
    real = core._dd_objective
    monkeypatch.setattr(core, "_dd_objective", lambda *a: calls.append(a) or real(*a))
    for trial in range(4):
        T = _moved(R, mp.mpf(10) ** -int(rng.integers(9, 14)), rng, k)
        subm = {"feature": feature,
                "parameters": {"center": [float(x) for x in T["center"]], "radius": float(T["radius"])}}
        fast = compare(feature, ref, subm, P)
        slow = compare(feature, ref, subm, pts, exhaustive=True)
        assert fast.to_dict() == slow.to_dict(), trial
    assert len(calls) == 1      # the reference's distances, once; never the submission's


@pytest.mark.parametrize("path", ["open/sphere-average-001.json", "open/circle2d-average-001.json",
                                  "scanned/sphere-orthogonal-scan-average-001.json"])
def test_a_result_equal_to_a_certified_reference_but_its_last_digit_needs_no_pass_over_the_points(path, monkeypatch):
    """At the minimiser the gradient moments nearly vanish: summed exactly once, they settle an excess near 1e-50."""
    from pathlib import Path

    from reference.datasets.dataset_file import read_document

    doc = read_document(Path(__file__).resolve().parents[2] / "datasets" / path)
    ref = doc["reference"]
    params = {k: list(v) if isinstance(v, list) else v for k, v in ref["parameters"].items()}
    d = Decimal(params["radius"])
    params["radius"] = str(d + Decimal(1).scaleb(d.as_tuple().exponent))
    subm = {"feature": doc["feature"], "parameters": params}
    coords = doc.get("coordinates", "cartesian")
    P = prepare(doc["feature"], doc["points"], coordinates=coords)
    calls = []
    real = M.objective
    monkeypatch.setattr(core.M, "objective", lambda *a, **k: calls.append(a) or real(*a, **k))
    monkeypatch.setattr(core, "_dd_objective", lambda *a, real=core._dd_objective: calls.append(a) or real(*a))
    fast = compare(doc["feature"], ref, subm, P, coordinates=coords)
    assert len(calls) == 1          # the reference's own double-double sum, once per dataset
    slow = compare(doc["feature"], ref, subm, doc["points"], coordinates=coords, exhaustive=True)
    assert fast.to_dict() == slow.to_dict()
    assert 0 < fast.objective_excess < mp.mpf(10) ** -40
