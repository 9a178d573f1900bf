"""Scoring the exact criteria and the paraboloid (reference/compare/algebraic.py, issue 15 step 3).

The objectives are checked against direct per-point sums written independently here (fractions, not the
moment matrices of the module), the paraboloid's separation against constructed cases whose maximum is
known (vertex, edge, interior) and against a dense grid.
"""
from __future__ import annotations

from decimal import Context, Decimal, localcontext
from fractions import Fraction

import numpy as np
import pytest
from flint import fmpq
from mpmath import mp

from reference.compare import compare
from reference.compare.algebraic import objective, paraboloid_separation
from reference.compare.points import prepare
from reference.errors import InputError
from reference.fitting.fit import fit


def _F(x) -> Fraction:
    return Fraction(str(x))


def _circle_points(rng, n=30, arc=1.2, c=(120.0, -40.0), r=25.0):
    t = rng.uniform(0, arc, n)
    return [[f"{c[0] + (r + e) * np.cos(a):.4f}", f"{c[1] + (r + e) * np.sin(a):.4f}"]
            for a, e in zip(t, rng.normal(0, 0.05, n))]


def _sphere_points(rng, n=40):
    v = rng.normal(size=(n, 3))
    v[:, 2] = np.abs(v[:, 2])                   # a cap: the algebraic fits differ from the orthogonal one
    v /= np.linalg.norm(v, axis=1)[:, None]
    X = np.array([300.0, 20.0, -5.0]) + (10 + rng.normal(0, 0.02, n))[:, None] * v
    return [[f"{a:.4f}" for a in row] for row in X]


def _kasa(points, C, r):
    return sum((sum((_F(v) - c) ** 2 for v, c in zip(p, C)) - r * r) ** 2 for p in points)


def _rayleigh(points, C, r):
    n = len(points)
    mean = [sum(_F(p[j]) for p in points) / n for j in range(len(C))]
    y = [c - m for c, m in zip(C, mean)]
    f = [sum(v * v for v in y) - r * r] + [-2 * v for v in y] + [Fraction(1)]
    num = 0
    for p in points:
        w = [_F(v) - m for v, m in zip(p, mean)]
        s = f[0] + sum(a * b for a, b in zip(f[1:-1], w)) + f[-1] * sum(v * v for v in w)
        num += s * s
    return num / sum(v * v for v in f)


def _sub(feature, params):
    return {"feature": feature, "parameters": params}


@pytest.mark.parametrize("feature", ["circle2d", "sphere"])
@pytest.mark.parametrize("criterion", ["squared_lengths", "quadratic_coefficients"])
def test_round_objectives_equal_direct_per_point_sums(feature, criterion):
    rng = np.random.default_rng(3)
    pts = _circle_points(rng) if feature == "circle2d" else _sphere_points(rng)
    P = prepare(feature, pts)
    C = ["120.013", "-39.98"] if feature == "circle2d" else ["300.01", "19.99", "-5.02"]
    r = "25.03" if feature == "circle2d" else "10.01"
    got = objective(feature, criterion, P, {"center": [Decimal(c) for c in C], "radius": Decimal(r)})
    direct = (_kasa if criterion == "squared_lengths" else _rayleigh)(pts, [_F(c) for c in C], _F(r))
    assert Fraction(int(got.p), int(got.q)) == direct


def test_height_objectives_equal_direct_vertical_sums():
    rng = np.random.default_rng(4)
    x = rng.uniform(-10, 30, 25)
    line = [[f"{a:.3f}", f"{0.4 * a + 7 + e:.3f}"] for a, e in zip(x, rng.normal(0, 0.1, 25))]
    got = objective("line2d", "height", prepare("line2d", line),
                    {"point": [Decimal("1"), Decimal("7.5")], "direction": [Decimal("2"), Decimal("0.81")]})
    a = Fraction("0.81") / 2
    direct = sum((a * (_F(p[0]) - 1) + Fraction("7.5") - _F(p[1])) ** 2 for p in line)
    assert Fraction(int(got.p), int(got.q)) == direct
    y = rng.uniform(-5, 5, 25)
    plane = [[f"{u:.3f}", f"{v:.3f}", f"{0.2 * u - 0.1 * v + 3 + e:.3f}"]
             for u, v, e in zip(x, y, rng.normal(0, 0.1, 25))]
    P = prepare("plane", plane)
    n, p0 = [Decimal("-0.2"), Decimal("0.1"), Decimal("1")], [Decimal("0"), Decimal("0"), Decimal("3.01")]
    got = objective("plane", "height", P, {"point": p0, "normal": n})
    direct = sum((Fraction("0.2") * _F(q[0]) - Fraction("0.1") * _F(q[1]) + Fraction("3.01") - _F(q[2])) ** 2
                 for q in plane)
    assert Fraction(int(got.p), int(got.q)) == direct
    # the same plane as coefficients a·x + b·y + c·z + d = 0 (scaled by 2): the same exact objective
    coef = [Decimal(c) for c in ("0.4", "-0.2", "-2", "6.02")]
    assert objective("plane", "height", P, {}, coef) == got


@pytest.mark.parametrize("feature,criterion", [("circle2d", "squared_lengths"), ("circle2d", "quadratic_coefficients"),
                                               ("sphere", "squared_lengths")])
def test_reference_against_itself_and_a_perturbed_result(feature, criterion):
    rng = np.random.default_rng(5)
    pts = _circle_points(rng) if feature == "circle2d" else _sphere_points(rng)
    ref = fit(feature, pts, criterion=criterion).to_dict()
    same = compare(feature, ref, _sub(feature, ref["parameters"]), pts, criterion=criterion)
    assert same.criterion == criterion and same.objective_excess == 0
    assert all(m.value == 0 for m in same.measures.values())
    moved = dict(ref["parameters"], radius=str(Decimal(ref["parameters"]["radius"]).fma(1, Decimal("1e-6"), Context(prec=100))))
    res = compare(feature, ref, _sub(feature, moved), pts, criterion=criterion)
    C = [_F(c) for c in ref["parameters"]["center"]]
    f = _kasa if criterion == "squared_lengths" else _rayleigh
    ET, ER = f(pts, C, _F(moved["radius"])), f(pts, C, _F(ref["parameters"]["radius"]))
    with mp.workdps(50):
        exact = mp.mpf((ET - ER).numerator) / (ET - ER).denominator / (mp.mpf(ER.numerator) / ER.denominator)
        assert abs(res.objective_excess - exact) <= mp.mpf(10) ** -45 * abs(exact)
    assert res.objective_excess > 0
    assert abs(res.measures["radius_difference"].value - mp.mpf("1e-6")) <= mp.mpf("1e-20")
    assert res.deviation_kind is not None


def test_the_orthogonal_fit_scored_under_squared_lengths_has_a_positive_excess_and_no_orthogonal_warning():
    rng = np.random.default_rng(6)
    pts = _circle_points(rng, arc=0.8)                 # a partial arc: the criteria differ
    ref = fit("circle2d", pts, criterion="squared_lengths").to_dict()
    orth = fit("circle2d", pts).to_dict()
    res = compare("circle2d", ref, _sub("circle2d", orth["parameters"]), pts, criterion="squared_lengths")
    assert res.objective_excess > mp.mpf("1e-6")       # the orthogonal fit does not minimise Kåsa's sum
    assert not any("sum of squared distances is smaller" in w for w in res.warnings)
    assert res.to_dict()["criterion"] == "squared_lengths"
    # the geometric comparison alone (criterion orthogonal) rightly warns: the warning was dropped, not absent
    plain = compare("circle2d", ref, _sub("circle2d", orth["parameters"]), pts)
    assert any("sum of squared distances is smaller" in w for w in plain.warnings)
    assert plain.measures["separation"].value == res.measures["separation"].value


def test_a_vertical_line_has_no_height_objective():
    rng = np.random.default_rng(7)
    x = rng.uniform(0, 10, 12)
    pts = [[f"{a:.3f}", f"{2 * a + 1 + e:.3f}"] for a, e in zip(x, rng.normal(0, 0.05, 12))]
    ref = fit("line2d", pts, criterion="height").to_dict()
    res = compare("line2d", ref, _sub("line2d", {"point": ["5", "11"], "direction": ["0", "1"]}), pts,
                  criterion="height")
    assert res.objective_excess == mp.inf
    assert any("vertical" in w for w in res.warnings)
    assert res.measures["tilt"].value > 0.4


def test_numpy_lstsq_plane_scored_under_height_is_a_near_minimiser():
    rng = np.random.default_rng(8)
    x, y = rng.uniform(-50, 50, 40), rng.uniform(-20, 20, 40)
    pts = [[f"{u:.4f}", f"{v:.4f}", f"{0.3 * u + 0.05 * v + 800 + e:.4f}"]
           for u, v, e in zip(x, y, rng.normal(0, 0.01, 40))]
    ref = fit("plane", pts, criterion="height").to_dict()
    X = np.array([[float(v) for v in p] for p in pts])
    (a, b, c), *_ = np.linalg.lstsq(np.c_[X[:, :2], np.ones(len(X))], X[:, 2], rcond=None)
    sub = _sub("plane", {"coefficients": [float(a), float(b), -1.0, float(c)]})
    res = compare("plane", ref, sub, pts, criterion="height")
    assert 0 <= res.objective_excess <= mp.mpf("1e-20")
    # the doubles as JSON numbers (their exact binary values) and as decimal strings of their reprs: the
    # objective is that of the numbers as read, so the two differ, both exact
    from reference.numerics.numbers import JSONNumber
    as_json = _sub("plane", {"coefficients": [JSONNumber(repr(float(v))) for v in (a, b, -1.0, c)]})
    as_text = _sub("plane", {"coefficients": [repr(float(v)) for v in (a, b, -1.0, c)]})
    ej = compare("plane", ref, as_json, pts, criterion="height").objective_submission
    et = compare("plane", ref, as_text, pts, criterion="height").objective_submission
    assert ej == res.objective_submission and ej != et
    assert res.deviation_kind == "numerical error"
    assert res.measures["separation"].value <= 1e-10


# ---------------------------------------------------------------------------------------------- the paraboloid

def _fq(*v):
    return [fmpq(Fraction(x).numerator, Fraction(x).denominator) for x in v]


@pytest.mark.parametrize("d,box,expected", [
    # a constant offset: the same everywhere
    (("0", "0", "0", "0", "0", "-0.25"), (("0", "1"), ("0", "1")), "0.25"),
    # linear in x: at a vertex
    (("0", "0", "0", "0.5", "0", "0"), (("-1", "3"), ("0", "1")), "1.5"),
    # 4 − (y − 1)² − x on [0, 1] × [0, 2]: at the edge x = 0, y = 1 (the Hessian is singular)
    (("0", "0", "-1", "-1", "2", "3"), (("0", "1"), ("0", "2")), "4"),
    # 5 − (x − 1)² − (y − 1)² on [0, 3]²: at the interior stationary point (1, 1)
    (("-1", "0", "-1", "2", "2", "3"), (("0", "3"), ("0", "3")), "5"),
])
def test_paraboloid_separation_constructed_maxima(d, box, expected):
    B = tuple(tuple(_fq(*e)) for e in box)
    got = paraboloid_separation(_fq(*d), B)
    assert Fraction(int(got.p), int(got.q)) == Fraction(expected)


def test_paraboloid_separation_is_the_maximum_over_a_dense_grid():
    rng = np.random.default_rng(9)
    for _ in range(20):
        d = [round(v, 3) for v in rng.normal(size=6)]
        box = ((-1.0, 2.0), (-0.5, 1.5))
        got = paraboloid_separation(_fq(*map(str, d)), tuple(tuple(_fq(*map(str, e))) for e in box))
        gx, gy = np.meshgrid(np.linspace(*box[0], 601), np.linspace(*box[1], 401))
        grid = np.abs(d[0] * gx**2 + d[1] * gx * gy + d[2] * gy**2 + d[3] * gx + d[4] * gy + d[5]).max()
        value = float(Fraction(int(got.p), int(got.q)))
        assert grid <= value * (1 + 1e-12)
        assert value - grid <= 1e-3 * max(value, 1)     # the grid's spacing is 5e-3: it comes close


def _paraboloid_points(rng, n=60, offset=(1000.0, -500.0)):
    x = offset[0] + rng.uniform(-20, 20, n)
    y = offset[1] + rng.uniform(-10, 10, n)
    u, v = x - offset[0], y - offset[1]
    z = 0.01 * u * u - 0.004 * u * v + 0.02 * v * v + 0.3 * u - 0.2 * v + 40 + rng.normal(0, 0.01, n)
    return [[f"{a:.4f}", f"{b:.4f}", f"{c:.4f}"] for a, b, c in zip(x, y, z)]


def test_paraboloid_against_itself_a_shift_and_numpy_lstsq():
    rng = np.random.default_rng(10)
    pts = _paraboloid_points(rng)
    ref = fit("paraboloid", pts, criterion="height").to_dict()
    sub = _sub("paraboloid", ref["parameters"])
    same = compare("paraboloid", ref, sub, pts, criterion="height")
    assert same.measures["separation"].value == 0 and same.objective_excess == 0
    assert list(same.measures) == ["separation"] and len(same.digits["coefficients"]) == 6
    # a constant shift δ of p6: the separation is |δ| exactly, within its guaranteed bound
    shifted = list(ref["parameters"]["coefficients"])
    with localcontext() as ctx:
        ctx.prec = 100
        shifted[5] = str(Decimal(shifted[5]) + Decimal("0.001"))
    res = compare("paraboloid", ref, _sub("paraboloid", {"coefficients": shifted}), pts, criterion="height",
                  mpe_length="0.01")
    m = res.measures["separation"]
    with mp.workdps(50):
        assert abs(m.value - mp.mpf("0.001")) <= mp.mpf(10) ** -45
    assert m.verdict == "conformance" and res.objective_excess > 0
    dig = [float(x) for x in res.digits["coefficients"]]
    assert min(dig[:5]) >= 28                       # untouched: the digits the reference certifies
    p6 = abs(float(ref["parameters"]["coefficients"][5]))
    assert abs(dig[5] - np.log10(p6 / 0.001)) <= 0.05
    # numpy's least squares in the data's frame, 1000 mm from the origin: a near-minimiser of the same criterion
    X = np.array([[float(v) for v in p] for p in pts])
    x, y = X[:, 0], X[:, 1]
    A = np.c_[x * x, x * y, y * y, x, y, np.ones(len(x))]
    coef, *_ = np.linalg.lstsq(A, X[:, 2], rcond=None)
    res = compare("paraboloid", ref, _sub("paraboloid", {"coefficients": [float(c) for c in coef]}), pts,
                  criterion="height")
    assert res.objective_excess >= -mp.mpf("1e-25")
    assert res.measures["separation"].value < 1e-3


def test_paraboloid_bad_input_is_one_sentence():
    rng = np.random.default_rng(12)
    pts = _paraboloid_points(rng, n=10)
    ref = fit("paraboloid", pts, criterion="height").to_dict()
    with pytest.raises(InputError, match="6 numbers"):
        compare("paraboloid", ref, _sub("paraboloid", {"coefficients": [1, 2, 3]}), pts, criterion="height")
    with pytest.raises(InputError, match="not available for comparing a paraboloid"):
        compare("paraboloid", ref, _sub("paraboloid", ref["parameters"]), pts, criterion="orthogonal")


@pytest.mark.parametrize("criterion", ["squared_lengths", "quadratic_coefficients"])
def test_a_translation_of_data_reference_and_result_changes_no_measure_and_no_excess(criterion):
    rng = np.random.default_rng(13)
    pts = _sphere_points(rng, n=30)
    shift = [Decimal("1234.5"), Decimal("-777.25"), Decimal("0.125")]
    moved_pts = [[str(Decimal(v) + s) for v, s in zip(p, shift)] for p in pts]
    ref = fit("sphere", pts, criterion=criterion).to_dict()
    sub = {"center": [str(Decimal(c) + Decimal("0.0021")) for c in ref["parameters"]["center"]],
           "radius": str(Decimal(ref["parameters"]["radius"]) - Decimal("0.0013"))}

    def moved(params):
        with localcontext() as ctx:
            ctx.prec = 100
            return {"center": [str(Decimal(c) + s) for c, s in zip(params["center"], shift)],
                    "radius": params["radius"]}

    ref2 = dict(ref, parameters=moved(ref["parameters"]))
    a = compare("sphere", ref, _sub("sphere", sub), pts, criterion=criterion)
    b = compare("sphere", ref2, _sub("sphere", moved(sub)), moved_pts, criterion=criterion)
    assert a.objective_excess == b.objective_excess and a.objective_excess > 0
    assert a.objective_reference == b.objective_reference
    for name in a.measures:
        assert abs(a.measures[name].value - b.measures[name].value) <= mp.mpf(10) ** -40
    assert "objective exceeds" in a.deviation_assessment


def test_paraboloid_objective_equals_the_direct_vertical_sum():
    rng = np.random.default_rng(14)
    pts = _paraboloid_points(rng, n=30)
    coef = ["0.0101", "-0.0039", "0.0199", "-20.5", "-3.9", "5400.25"]
    got = objective("paraboloid", "height", prepare("paraboloid", pts), {"coefficients": [Decimal(c) for c in coef]})
    p = [Fraction(c) for c in coef]
    direct = sum((p[0] * _F(x) ** 2 + p[1] * _F(x) * _F(y) + p[2] * _F(y) ** 2 + p[3] * _F(x) + p[4] * _F(y) + p[5]
                  - _F(z)) ** 2 for x, y, z in pts)
    assert Fraction(int(got.p), int(got.q)) == direct


def test_paraboloid_separation_bounds_hold_for_coefficients_anywhere_in_their_boxes():
    """Any reference within its certified box, and any value the result's digits stand for, moves the
    separation by no more than bound_reference and bound_quantization say."""
    rng = np.random.default_rng(15)
    pts = _paraboloid_points(rng, n=40)
    ref = fit("paraboloid", pts, criterion="height", digits=12).to_dict()    # wide bounds, to be exercised
    sub_c = ["0.01", "-0.004", "0.02", "-20.3", "-3.99", "5390"]               # decimal strings: ±½ unit each
    res = compare("paraboloid", ref, _sub("paraboloid", {"coefficients": sub_c}), pts, criterion="height")
    m = res.measures["separation"]
    X = [[_F(v) for v in p] for p in pts]
    box = ((min(x[0] for x in X), max(x[0] for x in X)), (min(x[1] for x in X), max(x[1] for x in X)))
    B = tuple(tuple(_fq(*map(str, e))) for e in box)
    half = [Fraction(1, 2) * Fraction(10) ** Decimal(c).as_tuple().exponent for c in sub_c]
    with mp.workdps(50):
        for _ in range(30):
            signs = rng.choice([-1, 1], size=(2, 6))
            r = [_F(v) + s * _F(b) for v, b, s in zip(ref["parameters"]["coefficients"], ref["bounds"]["coefficients"],
                                                      signs[0])]
            t = [_F(v) + s * h for v, h, s in zip(sub_c, half, signs[1])]
            d = [fmpq(x.numerator, x.denominator) for x in (a - b for a, b in zip(t, r))]
            s = paraboloid_separation(d, B)
            exact = mp.mpf(int(s.p)) / int(s.q)
            assert abs(exact - m.value) <= m.bound
