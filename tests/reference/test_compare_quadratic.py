"""The objective excess of planes and lines from the data's exact second moments (reference.compare.quadratic).

The exact rational difference E_T − E_R is checked against the sum over every
point in mpmath at 100 digits, from submissions equal to the reference to 45
digits out to ones tilted by a tenth of a radian, and the report it gives
against the exhaustive path.
"""
from __future__ import annotations

import numpy as np
import pytest
from mpmath import mp

from reference.compare import compare, core, prepare
from reference.compare import measures as M
from reference.compare import quadratic as Q
from reference.compare.submission import parse_reference, parse_submission

from .compare_cases import geometries, ref_block, sub

_KEYS = {"plane": ("point", "normal"), "line2d": ("point", "direction"), "line3d": ("point", "direction")}


def _case(feature, rng, n=120):
    """Noisy points about a plane z ≈ 0.3x − 0.2y + 5 (or a line), written with 5–6 decimals, and a reference."""
    if feature == "line2d":
        t = rng.uniform(-40, 40, n)
        X = np.c_[t, 0.25 * t + 3] + 1e-3 * rng.standard_normal((n, 2))
        R = {"point": [mp.mpf("0.0000013"), mp.mpf("3.0000021")], "direction": [mp.mpf(1), mp.mpf("0.25000003")]}
    elif feature == "line3d":
        t = rng.uniform(-40, 40, n)
        X = np.c_[t, 0.25 * t + 3, -0.5 * t + 1] + 1e-3 * rng.standard_normal((n, 3))
        R = {"point": [mp.mpf("0.0000013"), mp.mpf("3.0000021"), mp.mpf("0.9999987")],
             "direction": [mp.mpf(1), mp.mpf("0.25000003"), mp.mpf("-0.49999996")]}
    else:
        xy = rng.uniform(-40, 40, (n, 2))
        X = np.c_[xy, 0.3 * xy[:, 0] - 0.2 * xy[:, 1] + 5] + 1e-3 * rng.standard_normal((n, 3))
        R = {"point": [mp.mpf(0), mp.mpf(0), mp.mpf("5.0000011")],
             "normal": [mp.mpf("-0.30000002"), mp.mpf("0.19999997"), mp.mpf(1)]}
    return [[f"{x:.6f}" for x in row] for row in X + 1000], {k: [x + 1000 for x in v] if k == "point" else v
                                                            for k, v in R.items()}


def _moved(R, feature, step, rng):
    a, n = _KEYS[feature]
    return {a: [x + step * mp.mpf(rng.standard_normal()) for x in R[a]],
            n: [x + step * mp.mpf(rng.standard_normal()) for x in R[n]]}


def _exact(feature, ref, subm, pts):
    with geometries(feature, ref, subm, pts, 100) as (P, B, Rm, Tm):
        X = P.mp_points()
        return M.objective(feature, Tm, X, B) - M.objective(feature, Rm, X, B)


@pytest.mark.parametrize("feature", ["plane", "line2d", "line3d"])
def test_the_moment_difference_is_the_pointwise_difference(feature):
    rng = np.random.default_rng(31 + len(feature))
    pts, R = _case(feature, rng)
    ref = ref_block(R, bound="1e-30")
    P = prepare(feature, pts)
    mom = Q.second_moments(P.rows)
    for step in ("1e-40", "1e-20", "1e-9", "1e-4", "0.1"):
        subm = sub(feature, _moved(R, feature, mp.mpf(step), rng))
        exact = _exact(feature, ref, subm, pts)
        with mp.workdps(core.WORKING_DIGITS):
            v, e = Q.objective_difference(mom, feature, parse_reference(feature, ref).values,
                                          parse_submission(feature, subm).values, P.c0)
            assert abs(v - exact) <= e + abs(exact) * mp.mpf(10) ** -95, (feature, step)
            # the difference is exact up to the one rounding to a 240-bit ball
            assert e <= abs(exact) * mp.mpf(2) ** -230, (feature, step)


@pytest.mark.parametrize("feature", ["plane", "line2d", "line3d"])
def test_no_pass_over_the_points_for_a_submission(feature, monkeypatch):
    """The objective excess equals the exhaustive path's, and only the reference's distances are summed over the points."""
    rng = np.random.default_rng(7 + len(feature))
    pts, R = _case(feature, rng)
    ref = ref_block(R, bound="1e-30")
    P = prepare(feature, pts)
    calls = []
    real = core._dd_objective
    monkeypatch.setattr(core, "_dd_objective", lambda *a: calls.append(a) or real(*a))
    for step in ("1e-12", "1e-7", "1e-3"):
        T = _moved(R, feature, mp.mpf(step), rng)
        subm = {"feature": feature, "parameters": {k: [float(x) for x in v] for k, v in T.items()}}
        fast = compare(feature, ref, subm, P)
        slow = compare(feature, ref, subm, pts, exhaustive=True)
        a, b = fast.to_dict(), slow.to_dict()
        if feature == "plane":      # the plane's bounds take the screen's affine form (test_compare_fast)
            a, b = ({k: d[k] for k in ("objective", "objective_excess", "warnings")} for d in (a, b))
        assert a == b, (feature, step)
        assert fast.objective_excess != 0       # (R is not the minimiser here: the sign is free)
    assert len(calls) == 1          # the reference's own sum, once per dataset


def test_a_zero_direction_is_left_to_the_other_paths():
    P = prepare("plane", [["0", "0", "1"], ["1", "0", "1"], ["0", "1", "1"]])
    mom = Q.second_moments(P.rows)
    R = {"point": [mp.mpf(0)] * 3, "normal": [mp.mpf(0), mp.mpf(0), mp.mpf(1)]}
    Rv = parse_reference("plane", ref_block(R)).values
    Tv = dict(Rv, normal=[Rv["normal"][0] * 0] * 3)
    assert Q.objective_difference(mom, "plane", Rv, Tv, P.c0) is None
