"""Scoring the n-D features (issue 15, reference/compare/ndim.py): constructed displacements give the measures
they were built with, within the guaranteed bounds; no claimed bound is broken (the measures against a 60-digit
refit lie within the 30-digit reference's bounds); the objective excess is the criterion's, checked at 100 digits;
bad results get one sentence."""
from __future__ import annotations

import pytest
from mpmath import mp

from reference.compare.core import compare_dataset
from reference.datasets.dataset_file import load_dataset
from reference.errors import InputError
from reference.fitting.fit import fit

IDS = ["hyperplane-average-001", "hyperplane-height-higher-002", "hypersphere-higher-002",
       "hypersphere-squared-lengths-average-002", "hypersphere-quadratic-coefficients-lower-001"]


def _float_result(ds):
    return {"feature": ds["feature"], "parameters": {k: ([float(x) for x in v] if isinstance(v, list) else float(v))
                                                     for k, v in ds["reference"]["parameters"].items()}}


@pytest.mark.parametrize("id_", IDS)
def test_the_reference_scored_against_itself_is_exact_and_conforms(id_):
    ds = load_dataset(id_)
    c = compare_dataset(ds, {"feature": ds["feature"], "parameters": ds["reference"]["parameters"]},
                        mpe_length=1e-20, mpe_angle=1e-20)
    assert c.objective_excess == 0 and c.verdict == "conformance"
    for m in c.measures.values():
        assert abs(m.value) <= m.bound < 1e-25


@pytest.mark.parametrize("id_", IDS)
def test_no_claimed_bound_is_broken_against_a_60_digit_refit(id_):
    ds = load_dataset(id_)
    tight = fit(ds["feature"], ds["points"], criterion=ds["criterion"], digits=60).to_dict()
    sub = _float_result(ds)
    loose = compare_dataset(ds, sub)
    exact = compare_dataset({**ds, "reference": tight}, sub)
    for name, m in loose.measures.items():
        t = exact.measures[name]
        assert t.bound_reference < mp.mpf(10) ** -50
        assert abs(m.value - t.value) <= m.bound_reference + t.bound_reference, name
        assert m.bound >= m.bound_reference and m.bound >= m.bound_quantization


def _shifted(values, k, delta):
    return [str(mp.mpf(v) + d) for v, d in zip(values, delta)] if isinstance(values, list) else values


def test_a_hypersphere_moved_by_a_known_vector_is_scored_by_it():
    ds = load_dataset("hypersphere-higher-002")
    p = ds["reference"]["parameters"]
    delta = ["0.003", "-0.004", "0", "0.012", "0"]           # ‖δ‖ = 0.013
    with mp.workdps(60):
        sub = {"feature": "hypersphere", "parameters": {
            "center": [str(mp.mpf(v) + mp.mpf(d)) for v, d in zip(p["center"], delta)],
            "radius": str(mp.mpf(p["radius"]) - mp.mpf("0.25"))}}
        c = compare_dataset(ds, sub, mpe_length=0.01)
        assert abs(c.measures["separation"].value - mp.mpf("0.013")) <= c.measures["separation"].bound
        assert abs(c.measures["radius_difference"].value + mp.mpf("0.25")) <= c.measures["radius_difference"].bound
    assert c.verdict == "non-conformance" and c.deviation_kind == "different answer"


def test_a_hyperplane_turned_by_a_known_angle_and_moved_along_its_normal_is_scored_by_them():
    ds = load_dataset("hyperplane-average-001")
    p = ds["reference"]["parameters"]
    with mp.workdps(60):
        n = [mp.mpf(x) for x in p["normal"]]
        w = [-n[1], n[0], mp.zero, mp.zero]                    # ⊥ n
        wn = mp.sqrt(sum(x * x for x in w))
        w = [x / wn for x in w]
        phi = mp.mpf("0.001")
        nt = [mp.cos(phi) * a + mp.sin(phi) * b for a, b in zip(n, w)]
        sub = {"feature": "hyperplane", "parameters": {"point": p["point"], "normal": [mp.nstr(x, 50) for x in nt]}}
        c = compare_dataset(ds, sub)
        assert abs(c.measures["tilt"].value - phi) <= c.measures["tilt"].bound + mp.mpf(10) ** -45
        d = mp.mpf("0.02")
        moved = {"feature": "hyperplane", "parameters": {
            "point": [mp.nstr(mp.mpf(a) + d * b, 50) for a, b in zip(p["point"], n)], "normal": p["normal"]}}
        c = compare_dataset(ds, moved)
        assert abs(c.measures["separation"].value - d) <= c.measures["separation"].bound + mp.mpf(10) ** -45
        assert c.measures["tilt"].value <= c.measures["tilt"].bound
        # the opposite normal is the same hyperplane
        flipped = {"feature": "hyperplane", "parameters": {"point": p["point"], "normal": [
            str(-mp.mpf(x)) for x in p["normal"]]}}
        c = compare_dataset(ds, flipped)
        assert c.measures["tilt"].value <= c.measures["tilt"].bound and c.objective_excess == 0


def test_the_squared_lengths_excess_is_the_criterion_s_at_100_digits():
    ds = load_dataset("hypersphere-squared-lengths-average-002")
    sub = _float_result(ds)
    c = compare_dataset(ds, sub)
    with mp.workdps(100):
        X = [[mp.mpf(v) for v in x] for x in ds["points"]]

        def E(params):
            C, r = [mp.mpf(v) for v in params["center"]], mp.mpf(params["radius"])
            return mp.fsum((mp.fsum((a - b) ** 2 for a, b in zip(x, C)) - r * r) ** 2 for x in X)

        ER = E(ds["reference"]["parameters"])
        # a float is read as the double it is, exactly (mp.mpf of a float is exact)
        want = (E(sub["parameters"]) - ER) / ER
        assert abs(c.objective_excess - want) <= mp.mpf(10) ** -40 * abs(want) + mp.mpf(10) ** -60


def test_a_height_result_is_scored_by_its_coefficients():
    ds = load_dataset("hyperplane-height-higher-002")
    sub = _float_result(ds)
    c = compare_dataset(ds, sub)
    assert set(c.digits) == {"coefficients"} and len(c.digits["coefficients"]) == 5
    assert all(float(d) >= 12 for d in c.digits["coefficients"])
    assert c.deviation_kind == "numerical error"


def test_a_result_of_the_wrong_shape_gets_one_sentence():
    ds = load_dataset("hypersphere-higher-002")
    with pytest.raises(InputError, match=r"'center' in the result must be a list of 5 numbers"):
        compare_dataset(ds, {"feature": "hypersphere", "parameters": {"center": [1, 2, 3], "radius": 4}})
    with pytest.raises(InputError, match=r"must be exactly 'center' \(5 numbers\) and 'radius'"):
        compare_dataset(ds, {"feature": "hypersphere", "parameters": {"point": [1] * 5, "radius": 4}})
    with pytest.raises(InputError, match="the result is for a sphere, but the dataset holds a hypersphere"):
        compare_dataset(ds, {"feature": "sphere", "parameters": {}})


def _flat_float(ds):
    p = ds["reference"]["parameters"]
    return {"feature": "flat", "parameters": {"point": [float(x) for x in p["point"]],
                                              "directions": [[float(x) for x in r] for r in p["directions"]]}}


def test_a_flat_scored_against_itself_and_against_a_60_digit_refit():
    ds = load_dataset("flat-average-002")
    c = compare_dataset(ds, {"feature": "flat", "parameters": ds["reference"]["parameters"]},
                        mpe_length=1e-20, mpe_angle=1e-20)
    assert c.objective_excess == 0 and c.verdict == "conformance"
    tight = fit("flat", ds["points"], digits=60, dimension=ds["reference"]["flat_dimension"]).to_dict()
    sub = _flat_float(ds)
    loose, exact = compare_dataset(ds, sub), compare_dataset({**ds, "reference": tight}, sub)
    for name, m in loose.measures.items():
        assert abs(m.value - exact.measures[name].value) <= m.bound_reference + exact.measures[name].bound_reference
    assert loose.deviation_kind == "numerical error"
    assert all(float(d) >= 13 for row in loose.digits["directions"] for d in row)


def test_a_flat_in_another_basis_turned_and_moved_by_known_amounts():
    ds = load_dataset("flat-average-002")
    p = ds["reference"]["parameters"]
    n = len(p["point"])
    with mp.workdps(60):
        D = [[mp.mpf(x) for x in r] for r in p["directions"]]
        c_, s_ = mp.cos(mp.mpf("0.3")), mp.sin(mp.mpf("0.3"))
        rot = [[c_ * a + s_ * b for a, b in zip(D[0], D[1])], [-s_ * a + c_ * b for a, b in zip(D[0], D[1])]]
        same = compare_dataset(ds, {"feature": "flat", "parameters": {
            "point": p["point"], "directions": [[mp.nstr(x, 50) for x in r] for r in rot]}})
        assert same.objective_excess < mp.mpf(10) ** -25
        for m in same.measures.values():
            assert m.value <= m.bound + mp.mpf(10) ** -45
        assert all(float(d) >= 30 for row in same.digits["directions"] for d in row)
        # a unit normal of the flat: the reference's point set's 3rd principal direction is ⊥ both directions
        w = [mp.mpf(1) if i == 0 else mp.zero for i in range(n)]
        for b in D:
            c = mp.fsum(x * y for x, y in zip(w, b))
            w = [x - c * y for x, y in zip(w, b)]
        nw = mp.sqrt(mp.fsum(x * x for x in w))
        w = [x / nw for x in w]
        phi = mp.mpf("0.002")
        turned = [[mp.cos(phi) * a + mp.sin(phi) * b for a, b in zip(D[0], w)], D[1]]
        c = compare_dataset(ds, {"feature": "flat", "parameters": {
            "point": p["point"], "directions": [[mp.nstr(x, 50) for x in r] for r in turned]}})
        assert abs(c.measures["tilt"].value - phi) <= c.measures["tilt"].bound + mp.mpf(10) ** -40
        d = mp.mpf("0.05")
        moved = compare_dataset(ds, {"feature": "flat", "parameters": {
            "point": [mp.nstr(mp.mpf(a) + d * b, 50) for a, b in zip(p["point"], w)], "directions": p["directions"]}},
            mpe_length=0.01)
        assert abs(moved.measures["separation"].value - d) <= moved.measures["separation"].bound + mp.mpf(10) ** -40
        assert moved.verdict == "non-conformance"


def test_a_flat_result_with_the_wrong_number_of_directions_gets_one_sentence():
    ds = load_dataset("flat-average-002")
    p = ds["reference"]["parameters"]
    with pytest.raises(InputError, match=r"'directions' in the result must have 2 rows \(the flat's dimension\), got 1"):
        compare_dataset(ds, {"feature": "flat", "parameters": {"point": p["point"], "directions": p["directions"][:1]}})


@pytest.mark.parametrize("id_", IDS + ["flat-average-002"])
def test_the_quantization_bound_holds_every_corner_and_is_not_loose(id_):
    """Decimal results at 6 places (each number ±5e-7): the measures at random corners of that box stay within the
    quantization bound of the comparison at its centre, and the bound is within 30 times the spread seen."""
    import random

    ds = load_dataset(id_)
    p = ds["reference"]["parameters"]

    def fmt(v, shift=0):
        return f"{float(v) + shift:.6f}"

    def mapped(f):
        return {k: ([[f(x) for x in r] for r in v] if v and isinstance(v[0], list) else [f(x) for x in v])
                if isinstance(v, list) else f(v) for k, v in p.items()}

    sub = {"feature": ds["feature"], "parameters": mapped(fmt)}
    base = compare_dataset(ds, sub)
    rnd = random.Random(3)
    spread = {k: mp.zero for k in base.measures}
    for _ in range(12):
        corner = {"feature": ds["feature"], "parameters": {
            k: ([[str(mp.mpf(x) + rnd.choice((-1, 1)) * mp.mpf("5e-7")) for x in r] for r in v]
                if isinstance(v, list) and isinstance(v[0], list) else
                [str(mp.mpf(x) + rnd.choice((-1, 1)) * mp.mpf("5e-7")) for x in v] if isinstance(v, list)
                else str(mp.mpf(v) + rnd.choice((-1, 1)) * mp.mpf("5e-7")))
            for k, v in sub["parameters"].items()}}
        c = compare_dataset(ds, corner)
        with mp.workdps(60):
            for k, m in c.measures.items():
                spread[k] = max(spread[k], abs(m.value - base.measures[k].value))
    with mp.workdps(60):
        for k, m in base.measures.items():
            # a hypersphere's separation bound is attained at a corner: equal to 60 digits
            assert spread[k] <= m.bound_quantization * (1 + mp.mpf(10) ** -40), k
            assert m.bound_quantization <= 30 * spread[k], (k, float(m.bound_quantization), float(spread[k]))
