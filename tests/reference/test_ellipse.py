"""The quadratic-form ellipse and ellipsoid (seed 002 §6.1; docs/conventions.md, "Ellipses and ellipsoids")."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from mpmath import mp

from reference.compare.core import compare_dataset
from reference.datasets.dataset_file import DATASETS_DIR
from reference.datasets.generate import Design
from reference.datasets.quadric import construct_quadric, solve_quadratic_form
from reference.errors import InputError
from reference.errors import DegenerateDataError, InputError
from reference.fitting.fit import fit
from reference.geometry import get_feature
from reference.geometry.base import Chart
from reference.geometry.ellipsoid import RotationChart, _integer_quaternion, quaternion_of
from reference.numerics.arith import MP
from reference.numerics.numbers import fixed


def _points(design):
    with mp.workdps(60):
        return [[fixed(x, design.decimals) for x in p] for p in construct_quadric(design, 60)]


def _design(feature, **kw):
    base = dict(feature=feature, criterion="quadratic_form", size=20.0, position=300.0, n_points=40,
                aspect=0.5, residual=1e-3, orientation="random", decimals=5, seed=7)
    if feature == "ellipsoid":
        base.update(minor_ratio=0.75, n_points=60)
    base.update(kw)
    return Design(**base)


def _start(r):
    return {k: (np.array([float(x) for x in v])) for k, v in r.parameters.items()}


CASES = [("ellipse", {}), ("ellipse", {"extent_deg": 100.0, "residual": 1e-4}), ("ellipse", {"aspect": 0.1}),
         ("ellipsoid", {}), ("ellipsoid", {"extent_deg": 150.0, "residual": 1e-4}),
         ("ellipsoid", {"aspect": 0.2, "minor_ratio": 0.5, "position": 5000.0})]


@pytest.mark.parametrize("feature,kw", CASES)
def test_certified_and_within_bounds_of_an_independent_100_digit_solve(feature, kw):
    design = _design(feature, **kw)
    pts = _points(design)
    r = fit(feature, pts, criterion="quadratic_form")
    assert r.status == "certified" and r.certified_digits >= 28
    with mp.workdps(100):
        ind = solve_quadratic_form(pts, 2 if feature == "ellipse" else 3, _start(r))
        for key, vals in r.parameters.items():
            for s, b, x in zip(vals, r.bounds[key], ind[key]):
                assert abs(mp.mpf(s) - x) <= mp.mpf(b), (key, s, x, b)
    assert list(r.parameters) == (["center", "semi_axes", "axis"] if feature == "ellipse"
                                  else ["center", "semi_axes", "axes"])
    semi = [float(x) for x in r.parameters["semi_axes"]]
    assert semi == sorted(semi, reverse=True)


def test_the_certificate_recovers_the_constructed_ellipse_without_noise():
    design = _design("ellipse", residual=0.0, decimals=None, aspect=0.4, seed=3)
    with mp.workdps(60):
        pts = [[mp.nstr(x, 45) for x in p] for p in construct_quadric(design, 60)]
    r = fit("ellipse", pts, criterion="quadratic_form")
    assert r.status == "certified"
    assert abs(float(r.parameters["semi_axes"][0]) - 20.0) < 1e-12
    assert abs(float(r.parameters["semi_axes"][1]) - 8.0) < 1e-12


def test_rigid_motion_moves_the_ellipse_with_its_points():
    pts = _points(_design("ellipse", seed=11))
    r1 = fit("ellipse", pts, criterion="quadratic_form")
    # a quarter turn and a decimal shift are exact on decimal coordinates
    moved = [[str(-mp.mpf(y) + 17), str(mp.mpf(x) - 250)] for x, y in pts]
    moved = [[fixed(mp.mpf(a), 5) for a in p] for p in moved]
    r2 = fit("ellipse", moved, criterion="quadratic_form")
    with mp.workdps(50):
        c1, c2 = [mp.mpf(x) for x in r1.parameters["center"]], [mp.mpf(x) for x in r2.parameters["center"]]
        assert abs(c2[0] - (-c1[1] + 17)) < 1e-28 and abs(c2[1] - (c1[0] - 250)) < 1e-28
        for a, b in zip(r1.parameters["semi_axes"], r2.parameters["semi_axes"]):
            assert abs(mp.mpf(a) - mp.mpf(b)) < 1e-28
        u1, u2 = [mp.mpf(x) for x in r1.parameters["axis"]], [mp.mpf(x) for x in r2.parameters["axis"]]
        turned = [-u1[1], u1[0]]
        assert min(abs(u2[0] - turned[0]) + abs(u2[1] - turned[1]), abs(u2[0] + turned[0]) + abs(u2[1] + turned[1])) < 1e-28


def _q_and_chart(feature):
    if feature == "ellipse":
        return [mp.mpf("0.3"), mp.mpf("-0.2"), mp.mpf("0.7"), mp.mpf("5.1"), mp.mpf("2.3")], Chart(None)
    p0 = _integer_quaternion(quaternion_of(np.array([[0.36, 0.48, -0.8], [-0.8, 0.6, 0], [0.48, 0.64, 0.6]])))
    return ([mp.mpf("0.1"), mp.mpf("0.2"), mp.mpf("-0.3"), mp.mpf("0.05"), mp.mpf("-0.07"), mp.mpf("0.02"),
             mp.mpf("6.1"), mp.mpf("3.2"), mp.mpf("1.7")], RotationChart(None, p0, (1.0, 1.0, -1.0)))


@pytest.mark.parametrize("feature", ["ellipse", "ellipsoid"])
def test_analytic_derivatives_match_numerical_ones_at_50_digits(feature):
    feat = get_feature(feature, "quadratic_form")
    rng = np.random.default_rng(5)
    with mp.workdps(50):
        q, chart = _q_and_chart(feature)
        X = MP.array([[str(round(x, 6)) for x in row] for row in rng.normal(0, 3, (12, feat.dim))])
        E, g, H = feat.system(q, chart, X, MP, 2)
        p = len(q)

        def E_at(*qq):
            return feat.system(list(qq), chart, X, MP, 0)[0]

        for i in range(p):
            gi = mp.diff(E_at, q, tuple(1 if j == i else 0 for j in range(p)))
            assert abs(gi - g[i]) <= mp.mpf(10) ** -35 * (1 + abs(gi))
            for j in range(p):
                hij = mp.diff(lambda *qq: feat.system(list(qq), chart, X, MP, 1)[1][i], q,
                              tuple(1 if k == j else 0 for k in range(p)))
                assert abs(hij - H[i, j]) <= mp.mpf(10) ** -35 * (1 + abs(hij))
        # ∂F/∂x_i (the sensitivities' right-hand side) against differences in one point's coordinates
        B = feat.mixed(q, chart, X, MP)
        for d in range(feat.dim):
            def F_at(t, d=d):
                Y = X.copy()
                Y[3, d] = Y[3, d] + t
                return feat.system(q, chart, Y, MP, 1)[1]
            num = [mp.diff(lambda t: F_at(t)[k], 0) for k in range(p)]
            for k in range(p):
                assert abs(num[k] - B[3, k, d]) <= mp.mpf(10) ** -35 * (1 + abs(num[k]))


def test_degenerate_data_get_one_sentence():
    with pytest.raises(InputError, match="at least 5 points"):
        fit("ellipse", [["0", "0"], ["1", "0"], ["0", "1"], ["2", "3"]], criterion="quadratic_form")
    with pytest.raises(DegenerateDataError, match="collinear"):
        fit("ellipse", [[str(i), str(2 * i)] for i in range(8)], criterion="quadratic_form")
    hyperbola = [[str(t), str(round(1 / t, 6))] for t in (0.5, 0.8, 1, 1.5, 2, 3, -0.5, -1, -2, -3)]
    with pytest.raises(DegenerateDataError, match="not an ellipse"):
        fit("ellipse", hyperbola, criterion="quadratic_form")
    with pytest.raises(DegenerateDataError, match="coplanar"):
        fit("ellipsoid", [[str(math.cos(t)), str(math.sin(t)), "1"] for t in np.linspace(0, 6, 12)],
            criterion="quadratic_form")


def test_a_nearly_circular_ellipse_says_what_is_determined():
    """The exact points' minimiser is certified, but the noise turns the axis of a nearly round ellipse freely."""
    design = _design("ellipse", aspect=0.99999, residual=1e-6, decimals=8, seed=2, n_points=30)
    r = fit("ellipse", _points(design), criterion="quadratic_form")
    assert r.status == "certified"
    assert any("the data hardly determine the major axis" in w for w in r.warnings), r.warnings
    elongated = fit("ellipse", _points(_design("ellipse", seed=2)), criterion="quadratic_form")
    assert not any("hardly determine" in w for w in elongated.warnings)


def test_points_on_a_circle_are_refused_with_the_reason():
    # twelve points exactly on the circle of radius 5 about (3, 1): the minimiser is that circle, whose axis is free
    on = [(5, 0), (0, 5), (-5, 0), (0, -5)] + [(sx * a, sy * b) for a, b in ((3, 4), (4, 3)) for sx in (1, -1)
                                               for sy in (1, -1)]
    pts = [[str(3 + x), str(1 + y)] for x, y in on]
    r = fit("ellipse", pts, criterion="quadratic_form")
    assert r.status != "certified"
    assert "the points lie on a circle" in r.message


@pytest.mark.parametrize("name", ["ellipse-quadratic-form-higher-003", "ellipsoid-quadratic-form-average-002"])
def test_scoring_the_reference_against_itself_and_a_perturbed_result(name):
    ds = json.loads((DATASETS_DIR / "open" / f"{name}.json").read_text())
    same = compare_dataset(ds, {"feature": ds["feature"], "parameters": ds["reference"]["parameters"]})
    assert all(m.value == 0 for m in same.measures.values()) and same.objective_excess == 0
    params = {k: list(v) for k, v in ds["reference"]["parameters"].items()}
    params["center"][0] = str(mp.mpf(params["center"][0]) + mp.mpf("1e-6"))
    c = compare_dataset(ds, {"feature": ds["feature"], "parameters": params})
    sep = c.measures["separation"]
    assert abs(sep.value - mp.mpf("1e-6")) <= sep.bound
    assert c.objective_excess > 0
    names = {"separation", "tilt", "semi_axis_1", "semi_axis_2"} if ds["feature"] == "ellipse" else \
        {"separation", "tilt_1", "tilt_2", "tilt_3", "semi_axis_1", "semi_axis_2", "semi_axis_3"}
    assert set(c.measures) == names
    assert c.measures["semi_axis_1"].value == 0


# --------------------------------------------------------------------------- the orthogonal criterion

from reference.datasets.generate import construct, point_strings  # noqa: E402


ORTHO = [("ellipse", {}), ("ellipse", {"extent_deg": 100.0}), ("ellipse", {"aspect": 0.1, "position": 5000.0}),
         ("ellipsoid", {}), ("ellipsoid", {"extent_deg": 150.0})]


@pytest.mark.parametrize("feature,kw", ORTHO)
def test_orthogonal_fit_of_unrounded_null_space_data_finds_the_constructed_truth_within_its_bounds(feature, kw):
    """Null-space data: the construction's truth is the exact minimiser of the unrounded points."""
    design = _design(feature, criterion="orthogonal", decimals=None, **kw)
    con = construct(design)
    r = fit(feature, point_strings(con), criterion="orthogonal")
    assert r.status == "certified" and r.certified_digits >= 28
    with mp.workdps(60):
        for key, vals in r.parameters.items():
            truth = con.truth[key]          # the constructed truth is already in the published conventions
            for s, b, x in zip(vals, r.bounds[key], truth):
                assert abs(mp.mpf(s) - x) <= mp.mpf(b) + mp.mpf(10) ** -40, (key, s, x, b)


def test_orthogonal_distances_match_an_independent_parametric_search():
    """d² from the enclosed root t equals min over β of |y − (a cos β, b sin β)|², found by mpmath's findroot."""
    feat = get_feature("ellipse", "orthogonal")
    with mp.workdps(50):
        q = [mp.mpf(0), mp.mpf(0), mp.mpf("0.3"), mp.mpf(7), mp.mpf(3)]
        pts = [["7.5", "1"], ["1", "0.2"], ["-2", "-3.5"], ["0.1", "2.9"], ["-6.9", "0.4"]]
        X = MP.array(pts)
        res = feat.residuals(q, Chart(None), X, MP)
        c, s = mp.cos(q[2]), mp.sin(q[2])
        for (x, y), r in zip(pts, res):
            u, v = c * mp.mpf(x) + s * mp.mpf(y), -s * mp.mpf(x) + c * mp.mpf(y)
            best = None
            for b0 in [k * mp.pi / 8 for k in range(16)]:
                def dd(b):      # d/dβ of |(u, v) − (7 cos β, 3 sin β)|²
                    return 2 * (u - 7 * mp.cos(b)) * 7 * mp.sin(b) - 2 * (v - 3 * mp.sin(b)) * 3 * mp.cos(b)
                try:
                    b = mp.findroot(dd, b0)
                except (ValueError, ZeroDivisionError):
                    continue
                d2 = (u - 7 * mp.cos(b)) ** 2 + (v - 3 * mp.sin(b)) ** 2
                best = d2 if best is None else min(best, d2)
            assert abs(r**2 - best) < mp.mpf(10) ** -40
            inside = (u / 7) ** 2 + (v / 3) ** 2 < 1
            assert (r < 0) == inside


@pytest.mark.parametrize("feature", ["ellipse", "ellipsoid"])
def test_orthogonal_analytic_derivatives_match_numerical_ones_at_50_digits(feature):
    feat = get_feature(feature, "orthogonal")
    rng = np.random.default_rng(8)
    with mp.workdps(50):
        q, chart = _q_and_chart(feature)
        X = MP.array([[str(round(x, 6)) for x in row] for row in rng.normal(0, 4, (10, feat.dim))])
        _, g, H = feat.system(q, chart, X, MP, 2)
        p = len(q)
        for i in range(p):
            gi = mp.diff(lambda *qq: feat.system(list(qq), chart, X, MP, 0)[0], q,
                         tuple(1 if j == i else 0 for j in range(p)))
            assert abs(gi - g[i]) <= mp.mpf(10) ** -35 * (1 + abs(gi))
            for j in range(i, p):
                hij = mp.diff(lambda *qq: feat.system(list(qq), chart, X, MP, 1)[1][i], q,
                              tuple(1 if k == j else 0 for k in range(p)))
                assert abs(hij - H[i, j]) <= mp.mpf(10) ** -35 * (1 + abs(hij))
        B = feat.mixed(q, chart, X, MP)
        for d in range(feat.dim):
            def F_at(t, d=d):
                Y = X.copy()
                Y[4, d] = Y[4, d] + t
                return feat.system(q, chart, Y, MP, 1)[1]
            for k in range(p):
                nk = mp.diff(lambda t: F_at(t)[k], 0)
                assert abs(nk - B[4, k, d]) <= mp.mpf(10) ** -35 * (1 + abs(nk))


def test_orthogonal_is_the_default_and_moves_with_the_points():
    pts = _points(_design("ellipse", seed=13))
    r1 = fit("ellipse", pts)
    assert r1.criterion == "orthogonal" and r1.status == "certified"
    moved = [[fixed(-mp.mpf(y) + 17, 5), fixed(mp.mpf(x) - 250, 5)] for x, y in pts]
    r2 = fit("ellipse", moved)
    with mp.workdps(50):
        c1, c2 = [mp.mpf(x) for x in r1.parameters["center"]], [mp.mpf(x) for x in r2.parameters["center"]]
        assert abs(c2[0] - (-c1[1] + 17)) < 1e-28 and abs(c2[1] - (c1[0] - 250)) < 1e-28
        for a, b in zip(r1.parameters["semi_axes"], r2.parameters["semi_axes"]):
            assert abs(mp.mpf(a) - mp.mpf(b)) < 1e-28
    # the two criteria are different problems: their minimisers differ by far more than the bounds
    q = fit("ellipse", pts, criterion="quadratic_form")
    assert abs(mp.mpf(q.parameters["semi_axes"][1]) - mp.mpf(r1.parameters["semi_axes"][1])) > 1e-9


def test_scoring_an_orthogonal_reference_uses_sum_of_squared_distances():
    pts = _points(_design("ellipse", seed=21))
    r = fit("ellipse", pts)
    ds = {"feature": "ellipse", "criterion": "orthogonal", "points": pts, "reference": r.to_dict()}
    same = compare_dataset(ds, {"feature": "ellipse", "parameters": r.parameters})
    assert same.objective_excess == 0 and all(m.value == 0 for m in same.measures.values())
    q = fit("ellipse", pts, criterion="quadratic_form")
    other = compare_dataset(ds, {"feature": "ellipse", "parameters": q.parameters})
    assert other.objective_excess > 0
    with mp.workdps(50):
        assert abs(other.objective_reference - mp.mpf(r.objective)) < mp.mpf(10) ** -20 * mp.mpf(r.objective)


@pytest.mark.parametrize("feature", ["ellipse", "ellipsoid"])
def test_every_interval_route_encloses_the_point_evaluation(feature):
    """mpmath.iv over a small box and Arb at a point (the certificate's fallback and fast routes) hold MP's values."""
    from mpmath import iv

    from reference.numerics.arith import ARB, IV, arb_precision, arb_to_iv, iv_hi, iv_lo

    feat = get_feature(feature, "orthogonal")
    rng = np.random.default_rng(9)
    with mp.workdps(40):
        q, chart = _q_and_chart(feature)
        rows = [[str(round(x, 6)) for x in row] for row in rng.normal(0, 4, (8, feat.dim))]
        E, g, H = feat.system(q, chart, MP.array(rows), MP, 2)
        saved = iv.prec
        try:
            iv.prec = mp.prec
            box = [iv.mpf([x - mp.mpf(10) ** -30, x + mp.mpf(10) ** -30]) for x in q]
            Ei, gi, Hi = feat.system(box, chart, IV.array(rows), IV, 2)
            assert iv_lo(Ei) <= E <= iv_hi(Ei)
            assert all(iv_lo(a) <= b <= iv_hi(a) for a, b in zip(gi, g))
            assert all(iv_lo(Hi[r, c]) <= H[r, c] <= iv_hi(Hi[r, c]) for r in range(len(q)) for c in range(len(q)))
            with arb_precision(mp.prec):
                _, ga, _ = feat.system([ARB.number(x) for x in q], chart, ARB.array(rows), ARB, 1)
                assert all(iv_lo(arb_to_iv(a)) <= b <= iv_hi(arb_to_iv(a)) for a, b in zip(ga, g))
        finally:
            iv.prec = saved


def test_an_ellipsoid_result_may_give_its_axes_as_three_rows():
    ds = json.loads((DATASETS_DIR / "open" / "ellipsoid-quadratic-form-average-002.json").read_text())
    params = {k: list(v) for k, v in ds["reference"]["parameters"].items()}
    flat = params["axes"]
    params["axes"] = [flat[0:3], flat[3:6], flat[6:9]]
    rows = compare_dataset(ds, {"feature": "ellipsoid", "parameters": params})
    same = compare_dataset(ds, {"feature": "ellipsoid", "parameters": ds["reference"]["parameters"]})
    assert {k: m.value for k, m in rows.measures.items()} == {k: m.value for k, m in same.measures.items()}
    params["axes"] = [flat[0:3], flat[3:6]]
    with pytest.raises(InputError, match="three rows of three"):
        compare_dataset(ds, {"feature": "ellipsoid", "parameters": params})
