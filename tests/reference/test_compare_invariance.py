"""The same geometry in any accepted representation gives the same measures (issue 4, item 2)."""
from __future__ import annotations

import pytest
from mpmath import mp

from reference.compare import compare

from .compare_cases import cylinder_points, ref_block, sub

Z = [mp.mpf(0), mp.mpf(0), mp.mpf(1)]


def _R(feature):
    mp.dps = 60
    base = {"point": [mp.mpf(1), mp.mpf(2), mp.mpf(3)], "direction": Z}
    if feature == "plane":
        return {"point": base["point"], "normal": Z}
    if feature in ("cylinder", "cone"):
        base["radius"] = mp.mpf(12)
    if feature == "cone":
        base["apex_angle_deg"] = mp.mpf(30)
    return base


def _T(feature):
    """A test fit a little off the reference, in canonical form (mp, 60 digits)."""
    mp.dps = 60
    d = [mp.mpf("0.001"), mp.mpf("-0.0004"), mp.mpf(1)]
    T = {"point": [mp.mpf("1.002"), mp.mpf("1.999"), mp.mpf(3)], "direction": d}
    if feature == "plane":
        return {"point": [mp.mpf(1), mp.mpf(2), mp.mpf("3.001")], "normal": d}
    if feature in ("cylinder", "cone"):
        T["radius"] = mp.mpf("12.003")
    if feature == "cone":
        T["apex_angle_deg"] = mp.mpf("30.02")
    return T


def _unit(d):
    n = mp.sqrt(sum(x**2 for x in d))
    return [x / n for x in d]


def _along(T, s):
    """T with its axis point moved by s along its unit axis (a cone's radius follows)."""
    n = _unit(T["direction"])
    out = dict(T, point=[a + s * b for a, b in zip(T["point"], n)])
    if "apex_angle_deg" in T:
        out["radius"] = T["radius"] + s * mp.tan(T["apex_angle_deg"] * mp.pi / 360)
    return out


def _variants(feature):
    T = _T(feature)
    key = "normal" if feature == "plane" else "direction"
    out = {"scaled": dict(T, **{key: [mp.mpf("0.37") * x for x in T[key]]})}
    if feature != "cone":
        out["negated"] = dict(T, **{key: [-x for x in T[key]]})
    if feature in ("line3d", "cylinder", "cone"):
        out["other axis point"] = _along(T, mp.mpf("-37.25"))
    if feature == "plane":
        n = _unit(T["normal"])
        # another point in the same plane: move within it (perpendicular to n)
        w = [mp.mpf(3), mp.mpf(-1), mp.mpf(0)]
        w = [a - sum(x * y for x, y in zip(w, n)) * b for a, b in zip(w, n)]
        out["other plane point"] = dict(T, point=[a + b for a, b in zip(T["point"], w)])
    if feature == "cylinder":
        out["diameter"] = {"point": T["point"], "direction": T["direction"], "diameter": 2 * T["radius"]}
    if feature == "cone":
        beta = T["apex_angle_deg"] * mp.pi / 360
        apex = _along(T, -T["radius"] / mp.tan(beta))
        out["apex"] = {"apex": apex["point"], "direction": T["direction"], "apex_angle_deg": T["apex_angle_deg"]}
        out["nist distance"] = {"point": T["point"], "direction": T["direction"],
                                "distance": T["radius"] * mp.cos(beta), "apex_angle_deg": T["apex_angle_deg"]}
    return out


def _check_same(a, b):
    for name, m in a.measures.items():
        n = b.measures[name]
        assert abs(m.value - n.value) <= m.bound + n.bound, name
        assert m.bound < mp.mpf(10) ** -30
    for name, d in a.digits.items():
        e = b.digits[name]
        for x, y in zip(d if isinstance(d, list) else [d], e if isinstance(e, list) else [e]):
            assert abs(float(x) - float(y)) <= 0.1, name


@pytest.mark.parametrize("feature", ["line3d", "plane", "cylinder", "cone"])
def test_representations_give_the_same_measures(feature):
    pts = cylinder_points(12, 80, offset=(1, 2, -10))
    ref = ref_block(_R(feature))
    base = compare(feature, ref, sub(feature, _T(feature)), pts)
    assert base.measures["tilt"].value > 1e-4        # the test fit is really off
    for label, T in _variants(feature).items():
        other = compare(feature, ref, sub(feature, T), pts)
        _check_same(base, other)


def test_tracim_cone_by_apex_with_axis_toward_the_apex():
    pts = cylinder_points(12, 80, offset=(1, 2, -10))
    T = _T("cone")
    beta = T["apex_angle_deg"] * mp.pi / 360
    apex = _along(T, -T["radius"] / mp.tan(beta))["point"]
    tracim = {"apex": apex, "direction": [-x for x in T["direction"]], "apex_angle_deg": T["apex_angle_deg"]}
    ref = ref_block(_R("cone"))
    base = compare("cone", ref, sub("cone", T), pts)
    other = compare("cone", ref, sub("cone", tracim, convention="tracim"), pts)
    _check_same(base, other)
    assert not other.warnings
    # without the convention the axis is taken as pointing toward increasing radius: tilt ≈ π, and a warning
    wrong = compare("cone", ref, sub("cone", tracim), pts)
    assert wrong.measures["tilt"].value > 3
    assert any("tracim" in w for w in wrong.warnings)


@pytest.mark.parametrize("feature", ["sphere", "circle3d"])
def test_diameter_and_negated_normal(feature):
    mp.dps = 60
    R = {"center": [mp.mpf(1), mp.mpf(2), mp.mpf(3)], "radius": mp.mpf(7)}
    T = {"center": [mp.mpf("1.001"), mp.mpf(2), mp.mpf(3)], "radius": mp.mpf("7.002")}
    if feature == "circle3d":
        R = {"center": R["center"], "normal": Z, "radius": R["radius"]}
        T = {"center": T["center"], "normal": [mp.mpf("0.001"), mp.mpf(0), mp.mpf(1)], "radius": T["radius"]}
    pts = [["8", "2", "3"], ["1", "9", "3"], ["-6", "2", "3"], ["1", "-5", "3"]]
    base = compare(feature, ref_block(R), sub(feature, T), pts)
    D = {k: v for k, v in T.items() if k != "radius"}
    D["diameter"] = 2 * T["radius"]
    if feature == "circle3d":
        D["normal"] = [-3 * x for x in T["normal"]]
    _check_same(base, compare(feature, ref_block(R), sub(feature, D), pts))


def test_json_numbers_and_decimal_strings_give_the_same_values():
    pts = cylinder_points(12, 80)
    ref = ref_block(_R("cylinder"))
    T = {"point": [1.002, 1.999, 3.0], "direction": [0.001, -0.0004, 1.0], "radius": 12.003}
    as_strings = {k: ([repr(x) for x in v] if isinstance(v, list) else repr(v)) for k, v in T.items()}
    a = compare("cylinder", ref, {"feature": "cylinder", "parameters": T}, pts)
    # the strings declared binary64 are the same doubles (issue 11); as plain strings, the written decimals (within
    # an ulp of the doubles) at their written digits, so wider bounds
    b = compare("cylinder", ref, {"feature": "cylinder", "parameters": as_strings, "numbers": "binary64"}, pts)
    c = compare("cylinder", ref, {"feature": "cylinder", "parameters": as_strings}, pts)
    for name in a.measures:
        assert a.measures[name].value == b.measures[name].value
        assert abs(a.measures[name].value - c.measures[name].value) <= c.measures[name].bound
        assert a.measures[name].bound == b.measures[name].bound < c.measures[name].bound
