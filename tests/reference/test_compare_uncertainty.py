"""Guaranteed bounds enclose the exact measure; standard uncertainty; verdicts (issue 4, items 3–4)."""
from __future__ import annotations

import numpy as np
import pytest
from mpmath import mp

from reference.compare import compare
from reference.compare.uncertainty import decide, overall

from .compare_cases import ref_block, rot_y, sub

FEATURES = ["sphere", "circle2d", "circle3d", "torus", "line2d", "line3d", "plane", "cylinder", "cone"]


def _random_feature(feature, rng):
    """Exact canonical parameters (mp, 60 digits) and points near the feature."""
    mp.dps = 60
    dim = 2 if feature in ("circle2d", "line2d") else 3
    c = [mp.mpf(float(x)) for x in rng.uniform(-500, 500, dim)]
    d = rng.standard_normal(dim)
    d = [mp.mpf(float(x)) for x in d / np.linalg.norm(d)]
    p = {}
    if feature in ("sphere", "circle2d", "circle3d", "torus"):
        p["center"] = c
    else:
        p["point"] = c
    if feature in ("circle3d", "torus", "plane"):
        p["normal"] = d
    elif feature not in ("sphere", "circle2d"):
        p["direction"] = d
    if feature in ("sphere", "circle2d", "circle3d", "cylinder", "cone"):
        p["radius"] = mp.mpf(float(rng.uniform(5, 50)))
    if feature == "cone":
        p["apex_angle_deg"] = mp.mpf(float(rng.uniform(10, 120)))
    if feature == "torus":
        p["major_radius"], p["minor_radius"] = mp.mpf(40), mp.mpf(float(rng.uniform(1, 10)))
    pts = [[f"{float(x):.5f}" for x in np.array([float(v) for v in c]) + rng.uniform(-60, 60, dim)]
           for _ in range(12)]
    return p, pts


def _perturb(p, rng, scale):
    out = {}
    for k, v in p.items():
        if isinstance(v, list):
            out[k] = [x + mp.mpf(float(rng.standard_normal())) * scale * (1 if k in ("center", "point") else mp.mpf("0.01"))
                      for x in v]
        elif k == "apex_angle_deg":
            out[k] = v + mp.mpf(float(rng.standard_normal())) * scale
        else:
            out[k] = v + mp.mpf(float(rng.standard_normal())) * scale
    return out


def _sig(x, k):
    """x written with k significant digits."""
    return mp.nstr(x, k, strip_zeros=False, min_fixed=-mp.inf, max_fixed=mp.inf)


def _rounded(p, k):
    return {n: ([_sig(x, k) for x in v] if isinstance(v, list) else _sig(v, k)) for n, v in p.items()}


@pytest.mark.parametrize("feature", FEATURES)
def test_bound_encloses_the_exact_measure(feature):
    """Reference published with stated bounds, submission rounded to k digits: exact value inside the bound."""
    rng = np.random.default_rng(FEATURES.index(feature))
    for trial in range(4):
        Rx, pts = _random_feature(feature, rng)
        Tx = _perturb(Rx, rng, mp.mpf(10) ** -int(rng.integers(2, 8)))
        exact = compare(feature, ref_block(Rx), sub(feature, Tx), pts)
        # the reference as published: off the exact values by up to b (here 1e-12), bounds stated as 1e-12
        b = mp.mpf("1e-12")
        Rpub = {n: ([x + b * mp.mpf(float(rng.uniform(-1, 1))) for x in v] if isinstance(v, list)
                    else v + b * mp.mpf(float(rng.uniform(-1, 1)))) for n, v in Rx.items()}
        ref = ref_block(Rpub, bound="1e-12")
        k = int(rng.integers(6, 13))
        got = compare(feature, ref, {"feature": feature, "parameters": _rounded(Tx, k)}, pts)
        for name, m in got.measures.items():
            e = exact.measures[name]
            assert e.bound < mp.mpf(10) ** -35
            assert abs(m.value - e.value) <= m.bound, (feature, trial, name, k)
            # the guaranteed bound is not wildly pessimistic: within 3× the sum of the one-source bounds
            assert m.bound <= 3 * (m.bound_reference + m.bound_quantization) + mp.mpf(10) ** -40
            assert m.bound_reference > 0 and m.bound_quantization > 0


def test_sampled_corners_of_the_boxes_stay_inside_the_bound():
    """Any reference and submission inside their boxes gives a measure inside the bound (cylinder)."""
    rng = np.random.default_rng(7)
    Rx, pts = _random_feature("cylinder", rng)
    Tx = _perturb(Rx, rng, mp.mpf("1e-4"))
    ref = ref_block(Rx, bound="1e-9")
    given = _rounded(Tx, 7)
    got = compare("cylinder", ref, {"feature": "cylinder", "parameters": given}, pts)
    mp.dps = 60
    for _ in range(20):
        Rs = {n: ([x + mp.mpf("1e-9") * rng.choice([-1, 1]) for x in v] if isinstance(v, list)
                  else v + mp.mpf("1e-9") * rng.choice([-1, 1])) for n, v in Rx.items()}

        def corner(x):
            from reference.compare.submission import half_ulp
            from decimal import Decimal
            h = half_ulp(Decimal(x))
            return mp.mpf(x) + mp.mpf(str(h)) * float(rng.uniform(-1, 1))

        Ts = {n: ([corner(x) for x in v] if isinstance(v, list) else corner(v)) for n, v in given.items()}
        sample = compare("cylinder", ref_block(Rs), sub("cylinder", Ts), pts)
        for name, m in got.measures.items():
            assert abs(sample.measures[name].value - m.value) <= m.bound, name


def test_quantization_of_a_float_is_half_an_ulp_and_of_a_string_half_a_unit_in_its_last_place():
    mp.dps = 60
    R = {"center": [mp.mpf(0)] * 3, "radius": mp.mpf(1)}
    pts = [["1", "0", "0"], ["0", "1", "0"], ["-1", "0", "0"], ["0", "0", "1"]]
    res = compare("sphere", ref_block(R), {"feature": "sphere", "parameters": {"center": [0.0, 0.0, 0.0],
                                                                             "radius": 1.25}}, pts)
    # a float is the binary64 double it is: 1.25 ± ulp(1.25)/2 = 2⁻⁵³ (1.2e-16 rounded up at two digits), the
    # centre 0.0 ± half the least subnormal (in a frame centred near the points: the rounding of 50 digits)
    assert mp.mpf(2) ** -53 <= res.measures["radius_difference"].bound_quantization <= mp.mpf("1.21e-16")
    assert res.measures["separation"].bound_quantization <= mp.mpf("1e-45")   # the working precision's rounding
    u = res.measures["radius_difference"].uncertainty
    assert abs(u - res.measures["radius_difference"].bound_quantization / mp.sqrt(3)) < mp.mpf(10) ** -30
    # the same as strings: half a unit in the written last place
    res = compare("sphere", ref_block(R), {"feature": "sphere", "parameters": {"center": ["0.0", "0.0", "0.0"],
                                                                             "radius": "1.25"}}, pts)
    assert abs(res.measures["radius_difference"].bound_quantization - mp.mpf("0.005")) < 1e-12
    assert abs(res.measures["separation"].bound_quantization - mp.sqrt(3) * mp.mpf("0.05")) < 1e-12


def test_standard_uncertainty_combines_both_sources_in_quadrature():
    mp.dps = 60
    R = {"center": [mp.mpf(0)] * 3, "radius": mp.mpf(1)}
    pts = [["1", "0", "0"], ["0", "1", "0"], ["-1", "0", "0"], ["0", "0", "1"]]
    ref = ref_block(R, bound="0.003")
    res = compare("sphere", ref, {"feature": "sphere", "parameters": {"center": ["0", "0", "0"], "radius": "1.0001"}}, pts)
    m = res.measures["radius_difference"]
    assert abs(m.bound_reference - mp.mpf("0.003")) < 1e-12
    assert abs(m.bound_quantization - mp.mpf("0.00005")) < 1e-12
    assert abs(m.uncertainty - mp.sqrt(mp.mpf("0.003") ** 2 + mp.mpf("0.00005") ** 2) / mp.sqrt(3)) < 1e-12
    assert abs(m.expanded - 2 * m.uncertainty) < 1e-20
    assert abs(m.bound - mp.mpf("0.00305")) < 1e-12


@pytest.mark.parametrize("value, U, mpe, verdict", [
    (0.5, 0.1, 1.0, "conformance"),
    (0.9, 0.1, 1.0, "conformance"),        # |v| + U = MPE exactly
    (0.95, 0.1, 1.0, "undecided"),
    (1.05, 0.1, 1.0, "undecided"),
    (1.1, 0.1, 1.0, "undecided"),          # |v| − U = MPE: not beyond it
    (1.2, 0.1, 1.0, "non-conformance"),
    (-1.2, 0.1, 1.0, "non-conformance"),
    (0.5, 0.1, None, None),
])
def test_iso_14253_decision_rule(value, U, mpe, verdict):
    mp.dps = 30
    v, u = mp.mpf(str(value)), mp.mpf(str(U))
    assert decide(v, u, None if mpe is None else mp.mpf(str(mpe))) == verdict


def test_overall_verdict():
    assert overall(["conformance", None, "conformance"]) == "conformance"
    assert overall(["conformance", "undecided"]) == "undecided"
    assert overall(["undecided", "non-conformance"]) == "non-conformance"
    assert overall([None, None]) is None


def _tilted_cylinder(alpha="0.001", digits=45):
    mp.dps = 60
    from .compare_cases import cylinder_points
    R = {"point": [mp.mpf(0)] * 3, "direction": [mp.mpf(0), mp.mpf(0), mp.mpf(1)], "radius": mp.mpf(12)}
    T = {"point": [mp.mpf(0)] * 3, "direction": rot_y([0, 0, 1], mp.mpf(alpha)), "radius": mp.mpf("12.0001")}
    return ref_block(R), sub("cylinder", T, digits), cylinder_points(12, 80)


def test_verdicts_per_measure_kind_and_overall():
    ref, T, pts = _tilted_cylinder()
    ok = compare("cylinder", ref, T, pts, mpe_length="0.1", mpe_angle="0.01")
    assert {m.verdict for m in ok.measures.values()} == {"conformance"} and ok.verdict == "conformance"
    bad = compare("cylinder", ref, T, pts, mpe_length="0.1", mpe_angle="0.0005")
    assert bad.measures["tilt"].verdict == "non-conformance" and bad.verdict == "non-conformance"
    assert bad.measures["separation"].verdict == "conformance"
    only_len = compare("cylinder", ref, T, pts, mpe_length="0.1")
    assert only_len.measures["tilt"].verdict is None and only_len.verdict == "conformance"
    none = compare("cylinder", ref, T, pts)
    assert none.verdict is None


def test_an_mpe_below_the_uncertainty_is_undecided_with_a_warning():
    # direction written with 4 decimals: quantization of the tilt about 7e-5 rad
    ref, T, pts = _tilted_cylinder(alpha="0.00002", digits=4)
    res = compare("cylinder", ref, T, pts, mpe_angle="0.00003")
    m = res.measures["tilt"]
    assert m.expanded >= mp.mpf("0.00003")
    assert m.verdict == "undecided"
    assert any(w.startswith("the angle MPE 0.00003 is not larger than the expanded uncertainty")
               and "conformance cannot be shown whatever the result" in w for w in res.warnings)


def test_enclosure_bound_is_the_larger_distance_to_the_ends_rounded_up():
    import mpmath
    from mpmath import iv

    from reference.compare.uncertainty import enclosure_bound

    rng = np.random.default_rng(9)
    mp.dps = 50
    iv.prec = mp.prec
    for _ in range(300):
        c = mp.mpf(float(rng.standard_normal())) * mp.mpf(10) ** int(rng.integers(-20, 20))
        w = abs(c) * mp.mpf(float(rng.uniform(0, 1e-6))) + mp.mpf(10) ** -60
        e = iv.mpf([c - w * mp.mpf(float(rng.uniform(0, 1))), c + w * mp.mpf(float(rng.uniform(0, 1)))])
        v = c + w * mp.mpf(float(rng.uniform(-0.5, 0.5)))
        lo, hi = mp.mpf(e.a), mp.mpf(e.b)
        want = max(mpmath.fsub(hi, v, prec=mp.prec + 10, rounding="u"),
                   mpmath.fsub(v, lo, prec=mp.prec + 10, rounding="u"), mp.zero)
        assert enclosure_bound(v, e) == want
        assert enclosure_bound(v, e) >= max(hi - v, v - lo)
    assert enclosure_bound(mp.one, iv.mpf([1, mp.inf])) == mp.inf
    assert enclosure_bound(mp.one, iv.mpf([1, 1])) == 0
