"""When a verdict is undecided, say why next to it: the dominant source per measure and what to do (issue 11)."""
from __future__ import annotations

import json

import pytest
from mpmath import mp

from reference.compare import compare
from reference.compare.explain import REFERENCE_BOUND, dominant_source, why_undecided
from reference.numerics.numbers import JSONNumber

from .compare_cases import ref_block

PTS = [["1", "0", "0"], ["0", "1", "0"], ["-1", "0", "0"], ["0", "-1", "0"], ["2", "2", "0.001"]]


def _ref(bound="1e-30"):
    return ref_block({"point": [mp.mpf(0)] * 3, "normal": [mp.mpf(0), mp.mpf(0), mp.mpf(1)]}, bound=bound)


def _json(text):
    return json.loads(text, parse_float=JSONNumber)


@pytest.mark.parametrize("b_ref, per, expected", [
    (mp.mpf(1), {"point": mp.mpf("0.5"), "normal": mp.mpf("0.25")}, REFERENCE_BOUND),
    (mp.mpf("1e-30"), {"point": mp.mpf("0.5"), "normal": mp.mpf("0.75")}, "quantization of parameters.normal"),
    (mp.mpf("1e-30"), {"point": mp.mpf("0.5")}, "quantization of parameters.point"),
    (mp.zero, {"point": mp.zero}, None),
])
def test_the_dominant_source_is_the_largest_half_width(b_ref, per, expected):
    assert dominant_source(b_ref, per) == expected


def test_a_normal_written_with_few_digits_is_named_with_what_to_do():
    sub = {"parameters": {"point": [0.0, 0.0, 0.0], "normal": ["0.0000", "0.0000", "1.0000"]}}
    res = compare("plane", _ref(), sub, PTS, mpe_angle="1e-6", mpe_length="1e-6")
    for name in ("separation", "tilt"):
        m = res.measures[name]
        assert m.verdict == "undecided" and m.dominant_source == "quantization of parameters.normal"
        assert "U = " in m.why_undecided and "is not below the MPE 0.000001" in m.why_undecided
        assert m.why_undecided.endswith("parameters.normal counts at its written digits: write it with more digits, "
                                        "or send it as JSON numbers (or say \"numbers\": \"binary64\" if its strings "
                                        "are doubles)")
    d = res.to_dict()["measures"]["tilt"]
    assert d["dominant_source"] == "quantization of parameters.normal" and d["why_undecided"] == m.why_undecided


def test_a_short_point_dominates_the_separation_and_not_the_tilt():
    sub = _json('{"parameters": {"point": ["0.0", "0.0", "0.00"], "normal": [0, 0, 1]}}')
    res = compare("plane", _ref(), sub, PTS, mpe_angle="1e-6", mpe_length="1e-3")
    assert res.measures["separation"].dominant_source == "quantization of parameters.point"
    assert res.measures["separation"].verdict == "undecided"
    # [0, 0, 1] as JSON numbers is the normal to ~1e-324: the reference's 1e-30 dominates the tilt
    assert res.measures["tilt"].dominant_source == REFERENCE_BOUND
    assert res.measures["tilt"].verdict == "conformance" and res.measures["tilt"].why_undecided is None


def test_doubles_already_at_half_an_ulp_say_so():
    ref = ref_block({"center": [mp.mpf("0.1"), mp.mpf("0.2"), mp.mpf("0.3")], "radius": mp.mpf(1)}, bound="0")
    sub = _json('{"parameters": {"center": [0.1, 0.2, 0.3], "radius": 1}}')
    res = compare("sphere", ref, sub, PTS, mpe_length="1e-20")
    m = res.measures["separation"]
    assert m.verdict == "undecided" and m.dominant_source == "quantization of parameters.center"
    assert "parameters.center is read as binary64 doubles, known to half an ulp" in m.why_undecided


def test_a_coarse_reference_is_named_as_the_source():
    sub = {"parameters": {"point": ["0"] * 3, "normal": ["0", "0", "1"]}, "numbers": "binary64"}
    res = compare("plane", _ref(bound="1e-4"), sub, PTS, mpe_angle="1e-6", mpe_length="1e-6")
    m = res.measures["separation"]
    assert m.dominant_source == REFERENCE_BOUND and m.verdict == "undecided"
    assert "the reference's certified bound dominates, so no submission can make U smaller" in m.why_undecided


def test_a_value_within_u_of_the_mpe_is_told_apart_from_u_above_it():
    # the plane moved by 1e-6 along its normal, written with 8 decimals: U ≈ 1e-8 below the MPE, |value| at the MPE
    sub = {"parameters": {"point": ["0", "0", "0.00000100"], "normal": [0, 0, 1]}}
    res = compare("plane", _ref(), sub, PTS, mpe_length="0.000001", mpe_angle="1e-6")
    m = res.measures["separation"]
    assert m.verdict == "undecided"
    assert m.why_undecided.startswith("the separation is undecided because |value| = 1.0e-6 lies within U = ")
    assert "of the MPE 0.000001; U comes mostly from the quantization of parameters.point" in m.why_undecided


def test_why_undecided_is_pure():
    s = why_undecided("tilt", mp.mpf("0.5"), mp.mpf(2), 1, None, {}, lambda x: mp.nstr(x, 2))
    assert s == "the tilt is undecided because its expanded uncertainty U = 2.0 is not below the MPE 1, so no value " \
                "could show conformance"


def test_a_float64_plane_names_the_point_once_the_normal_box_is_tight():
    """With the unit normal enclosed by its mean-value form, the normal's last-place rounding (which only scales
    it) no longer passes for the separation's dominant source: the point's does."""
    ref = ref_block({"point": [mp.mpf("0.1"), mp.mpf("0.2"), mp.mpf("0.3")],
                     "normal": [mp.mpf(0), mp.mpf(0), mp.mpf(1)]}, bound="0")
    sub = _json('{"parameters": {"point": [0.1, 0.2, 0.3], "normal": [0, 0, 1]}}')
    res = compare("plane", ref, sub, PTS, mpe_angle="1e-20", mpe_length="1e-20")
    m = res.measures["separation"]
    assert m.verdict == "undecided" and m.dominant_source == "quantization of parameters.point"
    assert m.bound_quantization < mp.mpf("5e-17")       # half an ulp of 0.3 is 2.8e-17
