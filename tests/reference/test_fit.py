"""The fit() entry point: input checks, the result record, near-degenerate data."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from reference.errors import DegenerateDataError, InputError, UnknownFeatureError
from reference.fitting.fit import fit

from .test_sensitivity import _circle_points, _sphere_points


def _rows(X, places=5):
    return [[f"{x:.{places}f}" for x in p] for p in X]


SPHERE4 = [["1", "0", "0"], ["0", "1", "0"], ["0", "0", "1"], ["-1", "0", "0"], ["0", "-1", "0"]]


@pytest.mark.parametrize(
    "kwargs, points, exc, sentence",
    [
        ({"feature": "blob"}, SPHERE4, UnknownFeatureError, "unknown feature 'blob'"),
        ({"feature": "sphere", "criterion": "chebyshev"}, SPHERE4, UnknownFeatureError,
         "the criterion 'chebyshev' is not available for a sphere"),
        ({"feature": "sphere", "digits": 0}, SPHERE4, InputError, "digits must be an integer from 1 to 200, got 0"),
        ({"feature": "sphere", "sigma": -1.0}, SPHERE4, InputError, "sigma must be a positive number, got -1.0"),
        ({"feature": "sphere"}, SPHERE4[:3], InputError, "a sphere needs at least 4 points, got 3"),
        ({"feature": "sphere"}, [["1", "0"]] * 5, InputError, "point 1 has 2 coordinates, expected 3"),
        ({"feature": "sphere"}, [["1", "0", "nan"]] + SPHERE4, InputError, "coordinate 3 of point 1 must be finite"),
        ({"feature": "sphere"}, [[1.0, 0.0, math.inf]] + SPHERE4, InputError, "coordinate 3 of point 1 must be finite"),
        ({"feature": "sphere"}, [["1", "x", "0"]] + SPHERE4, InputError, "coordinate 2 of point 1 must be a number"),
        ({"feature": "sphere"}, [], InputError, "there are no points"),
        ({"feature": "sphere"}, [["1", "0", "0"], ["0", "1", "0"], ["-1", "0", "0"], ["0", "-1", "0"]],
         DegenerateDataError, "the points are coplanar, so no sphere is defined"),
        ({"feature": "circle2d"}, [["0", "0"], ["1", "1"], ["2", "2"]], DegenerateDataError,
         "the points are collinear, so no circle is defined"),
    ],
)
def test_bad_input_is_rejected_with_one_sentence(kwargs, points, exc, sentence):
    with pytest.raises(exc, match=sentence):
        fit(points=points, **kwargs)


def test_result_is_immutable_and_serialisable():
    res = fit("sphere", SPHERE4, digits=20)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.status = "x"
    d = res.to_dict()
    assert d["status"] == "certified" and d["certified_digits"] >= 20
    assert set(d["parameters"]) == set(d["bounds"]) == {"center", "radius"}
    assert all(isinstance(s, str) for s in d["parameters"]["center"])


def test_exact_points_give_the_exact_sphere():
    res = fit("sphere", SPHERE4 + [["0", "0", "-1"]])
    for v, b in zip(res.parameters["center"], res.bounds["center"]):
        assert abs(float(v)) <= float(b)
    assert abs(float(res.parameters["radius"]) - 1) <= float(res.bounds["radius"])


def test_five_degree_cap_is_certified_and_flagged_when_ill_conditioned():
    rng = np.random.default_rng(2)
    foot, u = _sphere_points(rng, 40, cap_deg=2)
    X = foot + rng.normal(0, 0.001, (40, 1)) * u
    res = fit("sphere", _rows(X))
    assert res.status == "certified" and res.certified_digits >= 30
    assert res.ill_conditioned
    assert any("ill-conditioned" in w for w in res.warnings)
    assert res.starts > 2  # extra starts were tried around the best minimum
    assert res.working_digits > 45  # precision raised with the conditioning


def test_short_arc_circle_is_certified():
    rng = np.random.default_rng(4)
    foot, u = _circle_points(rng, 20, arc_deg=5)
    X = foot + rng.normal(0, 0.0001, (20, 1)) * u
    res = fit("circle2d", _rows(X, 6))
    assert res.status == "certified" and res.certified_digits >= 30


def test_digits_setting_is_honoured():
    res = fit("sphere", SPHERE4 + [["0.1", "0.2", "1.1"]], digits=50)
    assert res.certified_digits >= 50
    assert len(res.parameters["radius"].replace(".", "").lstrip("0")) >= 50


def test_a_fit_whose_objective_keeps_falling_says_so():
    """A 5.9° sliver of a cone (0.6 mm wide, 39 points 538 mm out): no minimum near any start, and the sentence says so."""
    from reference.datasets.generate import construct, point_strings
    from reference.datasets.suites import _design

    rng = np.random.default_rng(1020)
    design = _design("cone", "orthogonal", "higher", int(rng.integers(0, 2**31 - 1)), rng)
    assert design.extent_deg == 5.9 and design.n_points == 39
    res = fit("cone", point_strings(construct(design)), digits=30)
    assert res.status == "not-converged"
    assert "the objective was still falling after" in res.message
    assert "may have no minimum near any start (a nearly degenerate cone)" in res.message


def test_the_points_become_mpmath_intervals_only_when_a_minimum_check_asks(monkeypatch):
    """verify_minimum gets the points on demand: a fast certificate with nothing more to check never converts them."""
    from mpmath import iv

    from reference.fitting import fit as fit_module
    from reference.geometry import get_feature

    built = []
    to_iv = fit_module._Data.iv

    def counted(self):
        built.append(iv.prec)
        return to_iv(self)

    monkeypatch.setattr(fit_module._Data, "iv", counted)
    rng = np.random.default_rng(8)
    foot, u = _sphere_points(rng, 30)
    rows = _rows(foot + rng.normal(0, 0.001, (30, 1)) * u)
    res = fit("sphere", rows, digits=20)
    assert res.status == "certified" and res.internal["certificate"] == "fast"
    assert built == []

    # a check that needs the points gets them at the certificate's precision
    seen = []

    def check(self, box, chart, points_iv):
        X = points_iv()
        seen.append((X.shape, iv.prec))
        return None

    monkeypatch.setattr(type(get_feature("sphere")), "verify_minimum", check)
    again = fit("sphere", rows, digits=20)
    assert again.to_dict() == res.to_dict()
    assert seen == [((30, 3), built[0])] and len(built) == 1


def _read_value_by_value(points, dim, centre):
    """prepare_points' reading of every value as a Decimal, then the Decimal centroid and shift (the reference)."""
    from decimal import Decimal, Inexact, localcontext

    from reference.fitting import fit as fit_module
    from reference.numerics.numbers import centroid

    dec = fit_module._read_decimals([list(r) for r in points], dim)
    c0 = centroid(dec) if centre else [Decimal(0)] * dim
    with localcontext() as ctx:
        ctx.prec = 10000
        ctx.traps[Inexact] = True
        centred = [[x - c for x, c in zip(p, c0)] for p in dec]
    return dec, c0, centred, np.array([[float(x) for x in p] for p in centred])


def test_scaled_integer_reading_gives_the_same_exact_points_in_every_arithmetic():
    """Plain decimal strings read as scaled integers: the same Decimals, c0, floats, MPFR, Arb, intervals and balls."""
    from mpmath import iv, mp

    from reference.fitting import fit as fit_module
    from reference.numerics import ddball
    from reference.numerics.numbers import ScaledRows

    rng = np.random.default_rng(7)
    cases = [[[f"{v:.{k}f}" for v in row] for row in rng.normal(3 * s, s, (40, d))]
             for k, s, d in [(0, 1e3, 2), (3, 1.0, 3), (5, 1e3, 3), (7, 1e-3, 2), (10, 1.0, 3)]]
    cases += [[["0.000", "-1.500"], ["2.000", "0.000"]], [["1", "2"], ["3", "4"], ["5", "7"]]]
    fallbacks = [[["-0.000", "-1.500"], ["2.000", "0.000"]],           # a negative zero keeps its sign
                 [["1.5", "2"], ["3", "4"]], [[" 1.5", "2.5"], ["3.5", "4.5"]],
                 [["99999999999999", "1"], ["-9999999999999", "2"]]]  # more digits than the integers take
    for points in cases + fallbacks:
        dim = len(points[0])
        for centre in (True, False):
            want = _read_value_by_value(points, dim, centre)
            got = fit_module.prepare_points(points, dim, centre)
            _, c0, centred, X = fit_module._prepare(points, dim, centre)
            assert isinstance(centred, ScaledRows) == (points in cases)
            for a, b in [(want[0], got[0]), (want[2], got[2]), (want[2], list(centred))]:
                assert [[str(x) for x in r] for r in a] == [[str(x) for x in r] for r in b]
            assert [str(x) for x in want[1]] == [str(x) for x in got[1]] == [str(x) for x in c0]
            assert np.array_equal(want[3], X) and np.array_equal(np.signbit(want[3]), np.signbit(X))
            slow, fast = fit_module._Data(want[2]), fit_module._Data(centred)
            saved = iv.prec
            try:
                with mp.workdps(50):
                    iv.prec = mp.prec
                    assert all(x == y and x.precision == y.precision for x, y in zip(slow.gm().ravel(), fast.gm().ravel()))
                    assert all(x.mid() == y.mid() and x.rad() == y.rad() for x, y in zip(slow.arb().ravel(), fast.arb().ravel()))
                    assert [str(x) for x in slow.iv().ravel()] == [str(x) for x in fast.iv().ravel()]
            finally:
                iv.prec = saved
            assert np.array_equal(slow.fiv().lo, fast.fiv().lo) and np.array_equal(slow.fiv().hi, fast.fiv().hi)
            b1, b2 = ddball.from_decimals(want[2]), ddball.from_decimals(centred)
            assert all(np.array_equal(getattr(b1, c), getattr(b2, c)) for c in ("hi", "lo", "rad"))


def test_bad_points_get_the_same_sentence_whichever_reading():
    """A bad value or row after good plain strings raises the sentence of the value-by-value reading."""
    good = [["1.50", "2.50"], ["3.50", "4.50"]]
    for bad, message in [(good + [["1.50", "x"]], "coordinate 2 of point 3 must be a number"),
                         (good + [["1.50"]], "point 3 has 1 coordinates, expected 2"),
                         ([["1.50", "nan"]] + good + [["1.50"]], "coordinate 2 of point 1 must be finite"),
                         (good + [5], "point 3 is not a list of coordinates")]:
        with pytest.raises(InputError, match=message):
            fit("line2d", bad)


def test_an_ellipse_is_named_with_its_article_in_errors():
    """A sentence about an ellipse says "an ellipse", not "a ellipse"."""
    with pytest.raises(InputError) as err:
        fit("ellipse", [["0", "1"], ["1", "0"], ["2", "3"], ["1", "5"], ["3", "3"]], criterion="height")
    assert str(err.value) == ("the criterion 'height' is not available for an ellipse; available: orthogonal, "
                              "quadratic_form")
