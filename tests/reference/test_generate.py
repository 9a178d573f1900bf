"""The null-space generator: exact stationarity, distances, reproducibility, rounding, design checks."""
from __future__ import annotations

import numpy as np
import pytest
from mpmath import mp

from reference.dataset_file import dump_document
from reference.errors import InputError
from reference.fit import fit
from reference.generate import (
    Design,
    construct,
    generate_document,
    point_strings,
    rounding_budget,
    truth_errors,
)
from reference.generate import GENERATED_PAIRS
from reference.geometry import FEATURES, get_feature
from reference.suites import example_design

PAIRS = list(GENERATED_PAIRS)


def _flat(x):
    return list(x) if isinstance(x, list) else [x]


@pytest.mark.parametrize("feature,criterion", PAIRS)
@pytest.mark.parametrize("extent", [360.0, 20.0])
def test_construction_is_an_exact_stationary_point(feature, criterion, extent):
    design = example_design(feature, criterion, extent_deg=extent, residual=0.01, n_points=25, position=1234.5)
    con = construct(design)
    with mp.workdps(con.dps):
        assert con.stationarity < mp.mpf(10) ** -50
        rms = mp.sqrt(mp.fsum(r**2 for r in con.residuals) / len(con.residuals))
        level = design.size * (design.minor_ratio if feature == "torus" else 1) * design.residual
        # the residuals are scaled to the design's rms level exactly
        assert abs(rms - mp.mpf(repr(level))) < mp.mpf(10) ** -60 * level


@pytest.mark.parametrize("feature,criterion", PAIRS)
def test_points_lie_at_their_residuals_from_the_true_feature(feature, criterion):
    """The distances of the constructed points, by the fitter's own distance function, are the drawn residuals."""
    if criterion != "orthogonal":
        pytest.skip("the two-stage criterion has no single distance function")
    from reference.arith import MP
    from reference.generate import canonical_at, internal_from_canonical

    design = example_design(feature, criterion, residual=0.02, n_points=15)
    con = construct(design)
    feat = get_feature(feature, criterion)
    with mp.workdps(con.dps):
        origin = con.points[0]
        local = {k: ([a - b for a, b in zip(v, origin)] if k in feat.position_entries else v)
                 for k, v in canonical_at(feature, con.truth, origin).items()}
        q, chart = internal_from_canonical(feat, local)
        X = MP.array([[a - b for a, b in zip(p, origin)] for p in con.points])
        d = feat.residuals(q, chart, X, MP)
        for di, ri in zip(d, con.residuals):
            assert abs(di - ri) < mp.mpf(10) ** -60 * design.size


def test_zero_residual_puts_the_points_on_the_feature():
    con = construct(example_design("sphere", residual=0.0, position=0.0))
    with mp.workdps(con.dps):
        for p in con.points:
            assert abs(mp.sqrt(sum((x - c) ** 2 for x, c in zip(p, con.truth["center"]))) - 10) < mp.mpf(10) ** -80


@pytest.mark.parametrize("feature,criterion", PAIRS)
def test_same_design_gives_a_byte_identical_document(feature, criterion):
    design = example_design(feature, criterion, n_points=12, seed=7)
    a = dump_document(generate_document(design, id="x-average-001", suite="open", difficulty="average"))
    b = dump_document(generate_document(design, id="x-average-001", suite="open", difficulty="average"))
    assert a == b
    other = dump_document(generate_document(Design(**{**design.__dict__, "seed": 8}), id="x-average-001",
                                            suite="open", difficulty="average"))
    assert other != a


def test_the_partial_arc_spans_its_extent():
    con = construct(example_design("circle2d", extent_deg=30.0, residual=0.0, position=0.0, n_points=9))
    with mp.workdps(con.dps):
        ang = [mp.atan2(p[1], p[0]) for p in con.points]
        span = max(abs(mp.degrees(a - ang[0])) for a in ang)
        span = min(span, 360 - span)
        assert abs(span - 30) < mp.mpf(10) ** -60


@pytest.mark.skipif("cylinder" not in FEATURES, reason="cylinder not registered yet")
def test_orientations_set_the_axis():
    con = construct(example_design("cylinder", orientation="z", position=0.0))
    assert con.truth["direction"] == [0, 0, 1]
    con = construct(example_design("cylinder", orientation="xy45", position=0.0))
    with mp.workdps(30):
        assert abs(con.truth["direction"][0] - mp.sqrt(2) / 2) < mp.mpf(10) ** -28


@pytest.mark.parametrize("feature,criterion", PAIRS)
def test_rounding_explains_the_distance_between_reference_and_truth(feature, criterion):
    """Re-certified reference of the rounded data vs the construction's truth: within ‖S‖₁·half-unit."""
    design = example_design(feature, criterion, n_points=40, residual=0.002, seed=11)
    con = construct(design)
    pts = point_strings(con)
    res = fit(feature, pts, criterion=criterion)
    assert res.status == "certified"
    worst, typical = rounding_budget(res, pts, 0.5e-5)
    errs = truth_errors(res, con.truth)
    ratios = []
    for k in errs:
        for e, w, t, b in zip(_flat(errs[k]), _flat(worst[k]), _flat(typical[k]), _flat(res.bounds[k])):
            assert e <= 1.05 * w + 2 * mp.mpf(b), (k, e, w)
            if t > 0:
                ratios.append(float(e) / t)
    # and not vastly less: the rounding really moved the minimiser by about its typical amount
    assert 0.02 < np.median(ratios) < 5


def test_unrounded_coordinates_carry_fifty_digits_and_sixty_of_the_size():
    con = construct(example_design("sphere", decimals=None, position=5000.0))
    pts = point_strings(con)
    digits = [len(s.replace("-", "").replace(".", "").lstrip("0")) for row in pts for s in row]
    assert min(digits) >= 50
    # the quantum is 10^-58 for a size of 10: 60 significant digits of the size
    assert all(len(s.split(".")[1]) == 58 for row in pts for s in row)


@pytest.mark.parametrize(
    "kw,sentence",
    [
        ({"feature": "blob"}, "unknown feature 'blob'"),
        ({"feature": "sphere", "criterion": "projected"}, "the criterion 'projected' is not available for a sphere"),
        ({"feature": "sphere", "size": 0.0}, "the size must be positive, got 0.0"),
        ({"feature": "sphere", "position": -1.0}, "the position must be a distance (0 or more), got -1.0"),
        ({"feature": "sphere", "n_points": 3}, "a sphere needs at least 4 points, got 3"),
        ({"feature": "sphere", "residual": 0.5}, "the residual level must be from 0 to 0.2 of the size, got 0.5"),
        ({"feature": "sphere", "orientation": "w"}, "unknown orientation 'w'"),
        ({"feature": "circle2d", "orientation": "z"}, "unknown orientation 'z'; known: x, y, xy45, random"),
        ({"feature": "sphere", "decimals": 30}, "decimals must be from 0 to 20, got 30"),
        ({"feature": "sphere", "extent_deg": 400.0}, "extent_deg must be in (0, 360], got 400.0"),
    ],
)
def test_impossible_designs_are_rejected_with_one_sentence(kw, sentence):
    with pytest.raises(InputError) as exc:
        Design(**kw).validate()
    assert sentence in str(exc.value)


def test_cone_and_torus_designs_need_their_shape():
    if "cone" in FEATURES:
        with pytest.raises(InputError, match=r"a cone's apex angle must be in \(0, 170\) degrees, got None"):
            Design(feature="cone").validate()
    if "torus" in FEATURES:
        with pytest.raises(InputError, match=r"a torus's minor ratio must be in \(0, 0.9\), got 0.95"):
            Design(feature="torus", minor_ratio=0.95).validate()
    if "cone" not in FEATURES and "torus" not in FEATURES:
        pytest.skip("neither cone nor torus is registered yet")


def test_design_round_trips_through_its_json_form():
    d = example_design("cylinder", extent_deg=45.0, decimals=None)
    assert Design.from_dict(d.to_dict()) == d
    assert d.to_dict()["size"] == "10" and d.to_dict()["residual"] == "0.001"


@pytest.mark.skipif("cone" not in FEATURES, reason="cone not registered")
def test_a_cone_whose_solve_passes_a_right_half_angle_is_published_with_its_own_apex_angle():
    """Open dataset cone-average-005: the float64 solve ends at α = 169°, the same cone as (−n, 11°)."""
    from reference.suites import suite_entries

    entry = next(e for e in suite_entries("open") if e.id == "cone-average-005")
    con = construct(entry.design)
    res = fit("cone", point_strings(con))
    assert res.status == "certified"
    assert 0 < float(res.parameters["apex_angle_deg"]) < 180
    errs = truth_errors(res, con.truth)
    assert max(errs["direction"]) < 1e-4 and errs["apex_angle_deg"] < 1e-3


def test_cone_orientation_identities():
    feat = get_feature("cone")
    base = {"point": np.zeros(3), "direction": np.array([0.0, 0.6, 0.8]), "radius": 2.0}
    flipped = feat.orient({**base, "apex_angle_deg": 338.0})
    assert flipped["apex_angle_deg"] == 22.0 and np.allclose(flipped["direction"], [0, -0.6, -0.8])
    negative = feat.orient({**base, "apex_angle_deg": -30.0})
    assert negative["apex_angle_deg"] == 30.0 and np.allclose(negative["direction"], [0, -0.6, -0.8])
    assert feat.orient({**base, "apex_angle_deg": 40.0})["apex_angle_deg"] == 40.0
