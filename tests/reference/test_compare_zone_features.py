"""Scoring minimum-zone results for line2d, plane, line3d, cylinder and cone (issue 14, reference.compare.zone).

The zone of a submitted feature is recomputed here independently, at 60 digits, from the canonical
parameters of docs/conventions.md (a line's distance across its direction, a plane's along its normal,
a line in space: twice the largest distance to its axis, a cylinder: the spread of the distances to its
axis, a cone: the spread of the signed normal distances to its surface), and compared with the
enclosure that zone_difference states.
"""
from __future__ import annotations

import json

import pytest
from mpmath import mp

from reference.compare.core import compare_dataset
from reference.datasets.dataset_file import DATASETS_DIR

FEATURES = ("line2d", "plane", "line3d", "cylinder", "cone")


def _doc(feature, level="average", i=3):
    path = DATASETS_DIR / "open" / f"{feature}-minimum-zone-{level}-{i:03d}.json"
    return json.loads(path.read_text(encoding="ascii"))


def _zone60(feature, params, points, convention="fitref"):
    """The zone of the feature given by ``params`` over ``points``, at 60 digits (independent of the package)."""
    with mp.workdps(60):
        X = [[mp.mpf(v) for v in p] for p in points]
        a = [mp.mpf(v) for v in params["point"]]
        n = [mp.mpf(v) for v in params["normal" if feature == "plane" else "direction"]]
        nn = mp.sqrt(sum(v * v for v in n))
        n = [v / nn for v in n]
        if feature == "cone" and convention == "tracim":
            n = [-v for v in n]          # TraCIM's axis points toward the apex
        s = []
        for p in X:
            y = [pi - ai for pi, ai in zip(p, a)]
            if feature == "line2d":
                s.append(y[0] * n[1] - y[1] * n[0])
                continue
            h = sum(yi * ni for yi, ni in zip(y, n))
            if feature == "plane":
                s.append(h)
                continue
            rho = mp.sqrt(max(sum(yi * yi for yi in y) - h * h, mp.zero))
            if feature in ("line3d", "cylinder"):
                s.append(rho)
            else:
                psi = mp.radians(mp.mpf(params["apex_angle_deg"])) / 2
                s.append(rho * mp.cos(psi) - h * mp.sin(psi))
        return 2 * max(s) if feature == "line3d" else max(s) - min(s)


def _perturbed(feature, params, eps):
    """The reference's feature moved by about ``eps`` (point) and tilted by about ``eps``/100 (direction), to 15
    significant digits, without a zone."""
    out = {}
    for k, v in params.items():
        if k == "zone":
            continue
        if isinstance(v, list):
            d = eps if k == "point" else eps / 100
            out[k] = [mp.nstr(mp.mpf(x) + d * (j + 1) * (-1) ** j, 15) for j, x in enumerate(v)]
        else:
            out[k] = mp.nstr(mp.mpf(v) * (1 + eps / 1000), 15)
    return out


@pytest.mark.parametrize("feature", FEATURES)
def test_a_reference_scored_against_itself_has_zero_differences_within_their_bounds(feature):
    doc = _doc(feature)
    c = compare_dataset(doc, {"feature": feature, "parameters": doc["reference"]["parameters"]},
                        mpe_length="0.000001", mpe_angle="0.000001")
    assert c.criterion == "minimum_zone" and "zone_difference" in c.measures
    assert c.measures["zone_difference"].value == 0
    for name, m in c.measures.items():
        assert abs(m.value) <= m.bound, (name, m.value, m.bound)
        assert m.bound < mp.mpf(10) ** -25, name
    assert c.verdict == "conformance" and c.deviation_kind == "numerical error"


@pytest.mark.parametrize("feature", FEATURES)
def test_a_perturbed_result_without_a_zone_is_scored_by_its_own_zone_enclosing_the_exact_value(feature):
    doc = _doc(feature)
    ref = doc["reference"]["parameters"]
    sub = _perturbed(feature, ref, mp.mpf("0.001"))
    c = compare_dataset(doc, {"feature": feature, "parameters": sub})
    z = c.measures["zone_difference"]
    with mp.workdps(60):
        exact = _zone60(feature, sub, doc["points"]) - mp.mpf(ref["zone"])
        assert exact > 0                        # a moved feature's zone is wider than the minimum
        assert abs(exact - z.value) <= z.bound, (exact, z.value, z.bound)
        assert z.bound < abs(exact) * mp.mpf(10) ** -3     # the 15 digits of the result quantize it, no more
    assert any("gives no zone" in w for w in c.warnings)
    assert c.deviation_kind == "different answer"


@pytest.mark.parametrize("feature", FEATURES)
def test_a_stated_zone_is_scored_as_written(feature):
    doc = _doc(feature)
    ref = doc["reference"]["parameters"]
    sub = dict(ref, zone=mp.nstr(mp.mpf(ref["zone"]) + mp.mpf("0.00042"), 20))
    z = compare_dataset(doc, {"feature": feature, "parameters": sub}).measures["zone_difference"]
    with mp.workdps(60):
        exact = mp.mpf(sub["zone"]) - mp.mpf(ref["zone"])
        assert abs(exact - z.value) <= z.bound and z.bound < mp.mpf(10) ** -15


@pytest.mark.parametrize("feature", FEATURES)
def test_the_reference_feature_without_its_zone_scores_a_zone_difference_of_zero_within_its_bound(feature):
    doc = _doc(feature)
    ref = doc["reference"]["parameters"]
    sub = {k: v for k, v in ref.items() if k != "zone"}
    z = compare_dataset(doc, {"feature": feature, "parameters": sub}).measures["zone_difference"]
    with mp.workdps(60):
        exact = _zone60(feature, sub, doc["points"]) - mp.mpf(ref["zone"])
        assert abs(exact - z.value) <= z.bound
        assert abs(z.value) <= z.bound < mp.mpf(10) ** -25


@pytest.mark.parametrize("feature", ("line2d", "plane", "line3d", "cylinder"))
def test_a_reversed_direction_or_normal_scores_the_same_zone(feature):
    doc = _doc(feature)
    ref = doc["reference"]["parameters"]
    key = "normal" if feature == "plane" else "direction"
    sub = _perturbed(feature, ref, mp.mpf("0.0005"))
    flipped = dict(sub, **{key: [x[1:] if x.startswith("-") else "-" + x for x in sub[key]]})
    a = compare_dataset(doc, {"feature": feature, "parameters": sub})
    b = compare_dataset(doc, {"feature": feature, "parameters": flipped})
    za, zb = a.measures["zone_difference"], b.measures["zone_difference"]
    with mp.workdps(60):
        exact = _zone60(feature, flipped, doc["points"]) - mp.mpf(ref["zone"])
        assert abs(exact - zb.value) <= zb.bound
    assert abs(za.value - zb.value) <= za.bound + zb.bound
    assert b.measures["tilt"].value == a.measures["tilt"].value


def test_a_cone_given_toward_its_apex_is_scored_as_the_same_cone_only_in_the_tracim_convention():
    doc = _doc("cone")
    ref = doc["reference"]["parameters"]
    sub = {k: v for k, v in ref.items() if k != "zone"}
    flipped = dict(sub, direction=[x[1:] if x.startswith("-") else "-" + x for x in sub["direction"]])
    # with "convention": "tracim" the reversed axis is the reference cone itself
    t = compare_dataset(doc, {"feature": "cone", "parameters": flipped, "convention": "tracim"})
    zt = t.measures["zone_difference"]
    with mp.workdps(60):
        assert abs(_zone60("cone", flipped, doc["points"], "tracim") - mp.mpf(ref["zone"])) < mp.mpf(10) ** -30
    assert abs(zt.value) <= zt.bound < mp.mpf(10) ** -25
    # without it, the reversed axis opens the other way: a different cone, whose (much wider) zone is scored
    f = compare_dataset(doc, {"feature": "cone", "parameters": flipped})
    zf = f.measures["zone_difference"]
    with mp.workdps(60):
        exact = _zone60("cone", flipped, doc["points"]) - mp.mpf(ref["zone"])
        assert exact > 10 * mp.mpf(ref["zone"])
        assert abs(exact - zf.value) <= zf.bound
    assert f.deviation_kind == "different answer"


@pytest.mark.parametrize("feature,optimality", [("plane", "global"), ("cylinder", "local")])
def test_a_zone_better_than_the_reference_is_flagged_with_the_reference_s_own_optimality(feature, optimality):
    doc = _doc(feature)
    ref = doc["reference"]["parameters"]
    assert doc["reference"]["optimality"] == optimality
    sub = dict(ref, zone=mp.nstr(mp.mpf(ref["zone"]) * mp.mpf("0.9"), 20))
    c = compare_dataset(doc, {"feature": feature, "parameters": sub})
    assert c.objective_excess < 0
    assert any(f"which is a certified {optimality} optimum" in w for w in c.warnings), c.warnings
