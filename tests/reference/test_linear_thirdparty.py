"""Third-party fitters scored against the reference of the criterion they implement (issue 15, the league).

scikit-spatial's ``Sphere.best_fit`` solves the squared-lengths (Kåsa) problem, numpy's ``polyfit`` the
height line; circle-fit's ``kmh`` (Kukush–Markovsky–van Huffel) and ``hyperLSQ`` (Al-Sharadqah–Chernov)
are other algebraic criteria.  The comparison here is direct: the deviation from the exact reference
against the float64 spacing of the data, and the squared-lengths objective evaluated exactly (fmpq)
at the submitted doubles.  Needs the ``thirdparty`` extra.
"""
from __future__ import annotations

import json
from fractions import Fraction

import numpy as np
from flint import fmpq
from mpmath import mp

from reference.datasets.dataset_file import DATASETS_DIR
from reference.fitting.fit import fit

from ..resources import require_module

skspatial_objects = require_module("skspatial.objects", "the thirdparty extra")
circle_fit = require_module("circle_fit", "the thirdparty extra")


def _points(name):
    return json.loads((DATASETS_DIR / "open" / f"{name}.json").read_text())["points"]


def _q(x) -> fmpq:
    f = Fraction(x)          # a double or a decimal string, exactly
    return fmpq(f.numerator, f.denominator)


def _kasa_objective(points, center, r2):
    return sum((sum((_q(v) - c) ** 2 for v, c in zip(p, center)) - r2) ** 2 for p in points)


def _relative_excess(points, reference, center, radius):
    """(E_T − E_R)/E_R of the squared-lengths objective, E_T at the doubles given, E_R at the exact minimiser."""
    theta = reference.internal["theta"]
    c0 = [_q(str(c)) for c in reference.internal["c0"]]
    CR = [t + c for t, c in zip(theta[:-1], c0)]
    ER = _kasa_objective(points, CR, theta[-1] + sum(t * t for t in theta[:-1]))
    ET = _kasa_objective(points, [_q(float(c)) for c in center], _q(float(radius)) ** 2)
    d = (ET - ER) / ER
    return mp.mpf(int(d.p)) / int(d.q)


def _gap(published, values):
    return max(abs(mp.mpf(p) - mp.mpf(float(v))) for p, v in zip(published, values))


def test_scikit_spatial_sphere_computes_the_squared_lengths_fit_to_float64_accuracy():
    pts = _points("sphere-average-001")
    ref = fit("sphere", pts, criterion="squared_lengths")
    X = np.array([[float(v) for v in p] for p in pts])
    s = skspatial_objects.Sphere.best_fit(X)
    ulp = np.spacing(np.abs(X).max())
    with mp.workdps(40):
        # measured: centre 4.2e-13, radius 3.3e-13 (3.7 and 2.9 units of 1.1e-13, the spacing at 531 mm)
        assert _gap(ref.parameters["center"], s.point) <= 8 * ulp
        assert abs(mp.mpf(ref.parameters["radius"]) - mp.mpf(float(s.radius))) <= 8 * ulp
        # measured 5.7e-27: the doubles are the minimiser to their own precision
        assert 0 <= _relative_excess(pts, ref, s.point, s.radius) <= mp.mpf("1e-20")
        # and it is not the orthogonal fit: the 0.46 mm
        orth = fit("sphere", pts)
        assert _gap(orth.parameters["center"], [float(c) for c in ref.parameters["center"]]) > 0.4


def test_circle_fit_kmh_and_hyperlsq_minimise_other_criteria_than_squared_lengths():
    pts = _points("circle2d-average-001")
    ref = fit("circle2d", pts, criterion="squared_lengths")
    X = np.array([[float(v) for v in p] for p in pts])
    with mp.workdps(40):
        for fitter in (circle_fit.kmh, circle_fit.hyperLSQ):
            xc, yc, r = fitter(X)[:3]
            # measured 3.5e-6 (kmh) and 9.5e-7 (hyperLSQ): far above what float64 rounding can cause
            assert _relative_excess(pts, ref, [xc, yc], r) > mp.mpf("1e-8"), fitter.__name__


def test_numpy_polyfit_computes_the_height_line_to_float64_accuracy_far_from_the_origin():
    rng = np.random.default_rng(11)
    x = 5000 + rng.uniform(-100, 100, 50)
    y = 0.37 * x - 120 + rng.normal(0, 0.01, 50)
    pts = [[f"{a:.5f}", f"{b:.5f}"] for a, b in zip(x, y)]
    ref = fit("line2d", pts, criterion="height")
    X = np.array([[float(v) for v in p] for p in pts])
    a, b = np.polyfit(X[:, 0], X[:, 1], 1)
    with mp.workdps(40):
        u = [mp.mpf(v) for v in ref.parameters["direction"]]
        p = [mp.mpf(v) for v in ref.parameters["point"]]
        aR = u[1] / u[0]
        bR = p[1] - aR * p[0]
        # the largest vertical separation of the two lines over the data's x range (at an end of it)
        sep = max(abs((mp.mpf(float(a)) - aR) * t + mp.mpf(float(b)) - bR) for t in (X[:, 0].min(), X[:, 0].max()))
        assert sep <= 8 * np.spacing(np.abs(X).max())     # measured 8.0e-13, 0.88 of the spacing 9.1e-13


def test_scikit_spatial_sphere_scored_through_compare_against_the_squared_lengths_reference():
    from reference.compare import compare

    pts = _points("sphere-average-001")
    ref = fit("sphere", pts, criterion="squared_lengths").to_dict()
    X = np.array([[float(v) for v in p] for p in pts])
    s = skspatial_objects.Sphere.best_fit(X)
    sub = {"feature": "sphere", "parameters": {"center": [float(c) for c in s.point], "radius": float(s.radius)}}
    res = compare("sphere", ref, sub, pts, criterion="squared_lengths")
    ulp = np.spacing(np.abs(X).max())
    # measured: separation 5.0e-13, radius difference −3.3e-13, excess 5.7e-27, 15 digits per parameter
    assert res.measures["separation"].value <= 8 * ulp
    assert abs(res.measures["radius_difference"].value) <= 8 * ulp
    assert 0 <= res.objective_excess <= mp.mpf("1e-20")
    assert res.deviation_kind == "numerical error"
    assert min(float(d) for d in res.digits["center"]) >= 14


def test_numpy_polyfit_scored_through_compare_against_the_height_reference():
    from reference.compare import compare

    rng = np.random.default_rng(11)
    x = 5000 + rng.uniform(-100, 100, 50)
    y = 0.37 * x - 120 + rng.normal(0, 0.01, 50)
    pts = [[f"{a:.5f}", f"{b:.5f}"] for a, b in zip(x, y)]
    ref = fit("line2d", pts, criterion="height").to_dict()
    X = np.array([[float(v) for v in p] for p in pts])
    a, b = np.polyfit(X[:, 0], X[:, 1], 1)
    sub = {"feature": "line2d", "parameters": {"point": [0.0, float(b)], "direction": [1.0, float(a)]}}
    res = compare("line2d", ref, sub, pts, criterion="height")
    # measured: separation 7.5e-13 (bound 7.6e-13: the doubles' intercept is at x = 0, 5000 mm away), excess 5.9e-21
    assert res.measures["separation"].value <= 8 * np.spacing(np.abs(X).max())
    assert 0 <= res.objective_excess <= mp.mpf("1e-18")
    assert res.deviation_kind == "numerical error"


def _dataset(name):
    return json.loads((DATASETS_DIR / "open" / f"{name}.json").read_text())


def test_numpy_polyfit_on_a_height_dataset_far_from_the_origin_scored_by_compare_dataset():
    from reference.compare import compare_dataset

    ds = _dataset("line2d-height-higher-003")          # 25 points, 88 mm long, 782 mm from the origin
    X = np.array([[float(v) for v in p] for p in ds["points"]])
    a, b = np.polyfit(X[:, 0], X[:, 1], 1)
    sub = {"feature": "line2d", "parameters": {"point": [0.0, float(b)], "direction": [1.0, float(a)]}}
    res = compare_dataset(ds, sub)
    # measured: separation 1.8e-13 (1.6 units of the spacing 1.1e-13 at 782 mm), excess 3.1e-27
    assert res.criterion == "height"
    assert res.measures["separation"].value <= 8 * np.spacing(np.abs(X).max())
    assert 0 <= res.objective_excess <= mp.mpf("1e-20")


def test_numpy_lstsq_paraboloids_lose_digits_on_a_nearly_flat_strip_far_from_the_origin():
    from reference.compare import compare_dataset

    def lstsq(ds):
        x, y, z = np.array([[float(v) for v in p] for p in ds["points"]]).T
        coef, *_ = np.linalg.lstsq(np.c_[x * x, x * y, y * y, x, y, np.ones_like(x)], z, rcond=None)
        return compare_dataset(ds, {"feature": "paraboloid", "parameters": {"coefficients": [float(c) for c in coef]}})

    # a 5.3 mm patch: measured separation 9.0e-13, 11.5–12.2 digits per coefficient
    good = lstsq(_dataset("paraboloid-height-average-001"))
    assert good.measures["separation"].value < 1e-10
    # a 1.9 mm × 0.06 mm strip of curvature 0.033, 700 mm away, in the data's frame: measured separation
    # 1.1e-8 (its bound 4.1e-12), 6.4–6.9 digits: the normal equations' conditioning, not the criterion
    poor = lstsq(_dataset("paraboloid-height-higher-002"))
    assert poor.measures["separation"].value > 1e-10 > 10 * poor.measures["separation"].bound
    assert poor.deviation_kind == "numerical error"
