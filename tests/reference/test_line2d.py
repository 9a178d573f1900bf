"""line2d: constructed fits of known answer, conversions, failure sentences."""
from __future__ import annotations

import numpy as np
import pytest
from mpmath import mp

from reference.numerics.arith import F64
from reference.errors import DegenerateDataError, InputError
from reference.fitting.fit import fit
from reference.geometry import get_feature

from .constructed import FRAMES_2D, assert_within_bound, combine, foot_on_line, mp_unit, same_sign_as

C = ("-4.5", "20.25")


def _points(frame):
    d, m = FRAMES_2D[frame]
    pts = []
    for t, off in (("-3", "0.02"), ("-1.5", "0.01"), ("0", "0.03"), ("1", "0.005"), ("2.5", "0.015")):
        for s in (1, -1):
            pts.append(combine(C, [(t, d), (s * float(off), m)]))
    return pts


@pytest.mark.parametrize("frame", sorted(FRAMES_2D))
def test_symmetric_points_give_the_known_line_with_honest_bounds(frame):
    # points in pairs mirrored across the line c + t·d: that line is the minimiser
    d = FRAMES_2D[frame][0]
    r = fit("line2d", _points(frame))
    assert r.status == "certified"
    assert r.certified_digits >= 30
    with mp.workdps(60):
        exact_point, _ = foot_on_line(r.internal["c0"], C, d)
        exact_dir = same_sign_as(r.parameters["direction"], mp_unit(d))
        assert_within_bound(r.parameters["point"], r.bounds["point"], exact_point, "point")
        assert_within_bound(r.parameters["direction"], r.bounds["direction"], exact_dir, "direction")


def test_direction_is_the_normal_turned_by_a_right_angle():
    feat = get_feature("line2d")
    params = feat.canonical_f64(np.array([0.3, 2.0]), feat.chart_for({}))
    np.testing.assert_allclose(params["direction"], [-np.sin(0.3), np.cos(0.3)], atol=1e-15)
    np.testing.assert_allclose(params["point"], 2.0 * np.array([np.cos(0.3), np.sin(0.3)]), atol=1e-15)


def test_any_point_on_the_line_gives_the_same_internal_parameters():
    feat = get_feature("line2d")
    chart = feat.chart_for({})
    d = np.array([0.6, 0.8])
    q1 = feat.from_canonical({"point": np.array([1.0, 2.0]), "direction": d}, chart)
    q2 = feat.from_canonical({"point": np.array([1.0, 2.0]) + 7.5 * d, "direction": d}, chart)
    np.testing.assert_allclose(q1, q2, atol=1e-14)


def test_residuals_are_signed_distances_along_the_normal():
    pts = [[0, "0.1"], [0, "-0.1"], [3, "0.1"], [3, "-0.1"], [5, "0.1"], [5, "-0.1"]]
    r = fit("line2d", pts)
    assert float(r.rms_residual) == pytest.approx(0.1, rel=1e-12)
    feat, q, chart = r.internal["feature"], r.internal["q"], r.internal["chart"]
    X = np.array([[float(x) for x in p] for p in pts]) - np.array([float(x) for x in r.internal["c0"]])
    res = feat.residuals(np.array([float(x) for x in q]), chart, X, F64)
    # one sign on each side of the line, of the same size
    np.testing.assert_allclose(np.abs(res), 0.1, rtol=1e-9)
    assert len({np.sign(x) for x in res[0::2]}) == 1 and np.all(np.sign(res[0::2]) == -np.sign(res[1::2]))


def test_too_few_points_is_rejected():
    with pytest.raises(InputError, match=r"^a line2d needs at least 2 points, got 1$"):
        fit("line2d", [[1, 2]])


def test_coincident_points_are_rejected():
    with pytest.raises(DegenerateDataError, match=r"^all points coincide, so no line is defined$"):
        fit("line2d", [["1.5", "2"]] * 4)
