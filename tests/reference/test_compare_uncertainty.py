"""Guaranteed bounds enclose the exact measure; standard uncertainty; verdicts (issue 4, items 3–4)."""
from __future__ import annotations

from decimal import Decimal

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


# --- the measures written from their definitions (docs/conventions.md, "Comparison measures"), not reference.compare

def _dot(a, b):
    return mp.fsum(x * y for x, y in zip(a, b))


def _unit(a):
    n = mp.sqrt(_dot(a, a))
    return [x / n for x in a]


def _dist_to_line(x, a, n):
    """Distance from x to the line through a along unit n: the length of the perpendicular part of x − a."""
    w = [xi - ai for xi, ai in zip(x, a)]
    h = _dot(w, n)
    perp = [wi - h * ni for wi, ni in zip(w, n)]
    return mp.sqrt(_dot(perp, perp))


def _angle(u, v, oriented):
    """The angle between unit u and v: 2·asin(‖u − v‖/2), v turned towards u when the sign is free."""
    if not oriented and _dot(u, v) < 0:
        v = [-x for x in v]
    d = [a - b for a, b in zip(u, v)]
    return 2 * mp.asin(mp.sqrt(_dot(d, d)) / 2)


def _exact_measures(feature, R, T, pts):
    """The comparison measures of T against R over the points, written from their definitions."""
    out = {}
    if feature in ("sphere", "circle2d", "circle3d", "torus"):
        d = [a - b for a, b in zip(T["center"], R["center"])]
        out["separation"] = mp.sqrt(_dot(d, d))
    axis = {k: R[k] for k in ("direction", "normal") if k in R}
    if feature in ("line2d", "line3d", "cylinder", "cone"):
        nR, nT = _unit(R["direction"]), _unit(T["direction"])
        ts = [_dot([p - a for p, a in zip(x, R["point"])], nR) for x in pts]
        ends = [[a + t * n for a, n in zip(R["point"], nR)] for t in (min(ts), max(ts))]
        # the distance to axis T of a point moving along axis R is convex: its maximum is at an end
        out["separation"] = max(_dist_to_line(e, T["point"], nT) for e in ends)
    if feature == "plane":
        nR, nT = _unit(R["normal"]), _unit(T["normal"])
        seps = []
        for x in pts:
            h = _dot([p - a for p, a in zip(x, R["point"])], nR)
            f = [p - h * n for p, n in zip(x, nR)]
            # f + s·nR on plane T: (f + s nR − aT)·nT = 0
            s = -_dot([a - b for a, b in zip(f, T["point"])], nT) / _dot(nR, nT)
            seps.append(abs(s))
        out["separation"] = max(seps)
    if axis:
        k = next(iter(axis))
        out["tilt"] = _angle(_unit(R[k]), _unit(T[k]), oriented=feature == "cone")
    if feature == "cone":
        g = [mp.fsum(x[i] for x in pts) / len(pts) for i in range(3)]

        def r_at(G):
            n = _unit(G["direction"])
            return G["radius"] + _dot([a - b for a, b in zip(g, G["point"])], n) * mp.tan(mp.radians(G["apex_angle_deg"]) / 2)
        out["radius_difference"] = r_at(T) - r_at(R)
        out["apex_angle_difference"] = mp.radians(T["apex_angle_deg"] - R["apex_angle_deg"])
    elif "radius" in R:
        out["radius_difference"] = T["radius"] - R["radius"]
    if feature == "torus":
        out["radius_difference"] = T["major_radius"] - R["major_radius"]
        out["minor_radius_difference"] = T["minor_radius"] - R["minor_radius"]
    return out


def _entries(p):
    """The scalar entries of a parameter set: (name, index or None)."""
    return [(k, i) for k, v in p.items() for i in (range(len(v)) if isinstance(v, list) else [None])]


def _with(p, key, value):
    k, i = key
    q = {n: (list(v) if isinstance(v, list) else v) for n, v in p.items()}
    if i is None:
        q[k] = value
    else:
        q[k][i] = value
    return q


def _value(p, key):
    k, i = key
    return p[k] if i is None else p[k][i]


def _first_order_worst_case(feature, R, T, pts, hR, hT):
    """Σ_j |∂m/∂x_j|·h_j over every entry of R and of T (80-digit central differences of _exact_measures)."""
    h = mp.mpf(10) ** -30
    W = None
    for side, P, half in (("R", R, hR), ("T", T, hT)):
        for key in _entries(P):
            x = _value(P, key)
            up, down = (_with(P, key, x + h), _with(P, key, x - h))
            mu = _exact_measures(feature, up, T, pts) if side == "R" else _exact_measures(feature, R, up, pts)
            md = _exact_measures(feature, down, T, pts) if side == "R" else _exact_measures(feature, R, down, pts)
            if W is None:
                W = {n: mp.zero for n in mu}
            for n in W:
                W[n] += abs(mu[n] - md[n]) / (2 * h) * half(key)
    return W


def _mpf_params(p):
    return {n: ([mp.mpf(x) for x in v] if isinstance(v, list) else mp.mpf(v)) for n, v in p.items()}


@pytest.mark.parametrize("feature", FEATURES)
def test_bound_encloses_the_exact_measure(feature):
    """Reference published with stated bounds, submission rounded to k digits: exact value inside the bound.

    The exact measure is computed in this test from the definitions (_exact_measures, 80 digits) at
    the unrounded reference and submission; the bound must enclose the reported value's distance to
    it, must not be below the first-order worst case over the two boxes (which a guaranteed bound
    cannot be), and not far above it.
    """
    rng = np.random.default_rng(FEATURES.index(feature))
    for trial in range(4):
        Rx, pts = _random_feature(feature, rng)
        Tx = _perturb(Rx, rng, mp.mpf(10) ** -int(rng.integers(2, 8)))
        at_exact = compare(feature, ref_block(Rx), sub(feature, Tx), pts)
        # the reference as published: off the exact values by up to b (here 1e-12), bounds stated as 1e-12
        b = mp.mpf("1e-12")
        Rpub = {n: ([x + b * mp.mpf(float(rng.uniform(-1, 1))) for x in v] if isinstance(v, list)
                    else v + b * mp.mpf(float(rng.uniform(-1, 1)))) for n, v in Rx.items()}
        ref = ref_block(Rpub, bound="1e-12")
        k = int(rng.integers(6, 13))
        Tk = _rounded(Tx, k)
        got = compare(feature, ref, {"feature": feature, "parameters": Tk}, pts)
        with mp.workdps(80):
            P = [[mp.mpf(x) for x in p] for p in pts]
            exact = _exact_measures(feature, Rx, Tx, P)
            Rw, Tw = _mpf_params(ref["parameters"]), _mpf_params(Tk)
            written = _exact_measures(feature, Rw, Tw, P)
            W = _first_order_worst_case(feature, Rw, Tw, P, lambda key: b,
                                        lambda key: mp.mpf(10) ** Decimal(_value(Tk, key)).as_tuple().exponent / 2)
        assert set(got.measures) == set(exact)
        for name, m in got.measures.items():
            where = (feature, trial, name, k)
            # compare() evaluates the definitions: at the exact inputs (written with 45 decimals) and at
            # the published ones (measured: within 6e-44 and 1.1e-49)
            assert at_exact.measures[name].bound < mp.mpf(10) ** -35
            assert abs(at_exact.measures[name].value - exact[name]) <= mp.mpf(10) ** -40, where
            assert abs(m.value - written[name]) <= mp.mpf(10) ** -45, where
            # the guaranteed bound encloses the exact measure ...
            assert abs(m.value - exact[name]) <= m.bound, where
            # ... covers the first-order worst case over the boxes, and is not much wider
            # (measured: bound / worst case from 1.000 to 1.37)
            assert W[name] * (1 - mp.mpf(10) ** -6) <= m.bound <= mp.mpf("1.5") * W[name], (where, m.bound, W[name])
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
