"""The objective the excess is measured with: Σd² for points exactly on constructed features."""
from __future__ import annotations

import pytest
from mpmath import mp

from reference.compare import compare

from .compare_cases import ref_block, sub

M = mp.mpf


def _on(feature):
    """Exact canonical parameters and points exactly on the feature (3-4-5 triangles)."""
    mp.dps = 60
    z = [M(0), M(0), M(1)]
    o = [M(0)] * 3
    if feature == "cylinder":
        return {"point": o, "direction": z, "radius": M(5)}, [["3", "4", "0"], ["-5", "0", "7"], ["0", "-5", "2"],
                                                                ["4", "-3", "9"]]
    if feature == "cone":      # apex at the origin, 90° full angle: radius = height
        return ({"point": o, "direction": z, "radius": M(0), "apex_angle_deg": M(90)},
                [["3", "4", "5"], ["-5", "0", "5"], ["0", "2", "2"], ["6", "-8", "10"]])
    if feature == "torus":     # R = 10, r = 5: (ρ − 10)² + h² = 25
        return ({"center": o, "normal": z, "major_radius": M(10), "minor_radius": M(5)},
                [["15", "0", "0"], ["13", "0", "4"], ["5", "12", "4"], ["0", "-10", "-5"], ["-15", "0", "0"]])
    if feature == "circle3d":
        return {"center": o, "normal": z, "radius": M(5)}, [["3", "4", "0"], ["-5", "0", "0"], ["0", "-5", "0"],
                                                              ["4", "-3", "0"]]
    if feature == "sphere":
        return {"center": o, "radius": M(5)}, [["3", "4", "0"], ["0", "3", "-4"], ["-5", "0", "0"], ["0", "0", "5"]]
    raise AssertionError(feature)


def _shifted(feature, p, delta):
    """T moved so that every point's distance becomes exactly ±delta·factor; returns (T, n·d² / n)."""
    T = dict(p)
    if feature in ("cylinder", "sphere"):
        T["radius"] = p["radius"] + delta
        return T, delta**2
    if feature == "torus":
        T["minor_radius"] = p["minor_radius"] + delta
        return T, delta**2
    if feature == "circle3d":
        T["center"] = [M(0), M(0), delta]
        return T, delta**2
    # cone: the apex moved along the axis by δ shifts the generator by δ·sin(45°)
    T["point"] = [M(0), M(0), delta]
    return T, (delta * mp.sin(mp.pi / 4)) ** 2


@pytest.mark.parametrize("feature", ["sphere", "cylinder", "cone", "torus", "circle3d"])
def test_objective_is_zero_on_the_feature_and_n_delta_squared_off_it(feature):
    p, pts = _on(feature)
    delta = M("0.001")
    T, d2 = _shifted(feature, p, delta)
    res = compare(feature, ref_block(p), sub(feature, T), pts)
    assert res.objective_reference < M(10) ** -80
    assert abs(res.objective_submission - len(pts) * d2) < M(10) ** -40
    assert res.objective_excess > 1e20         # relative to a zero (or rounding-level) objective


def test_projected_circle_reports_both_stages():
    p, pts = _on("circle3d")
    pts = pts + [["0", "5", "1"], ["0", "5", "-1"]]   # off the plane by ±1, on the cylinder ρ = 5
    T = dict(p, radius=p["radius"] + M("0.01"))
    res = compare("circle3d", ref_block(p), sub("circle3d", T), pts, criterion="projected")
    # plane stage: Σh² = 2 for both; circle stage: Σ(ρ − r)² = 6·0.01² for T, 0 for R
    assert res.objective_excess_plane == 0
    assert abs(res.objective_submission - 6 * M("0.01") ** 2) < M(10) ** -40
    assert res.objective_reference < M(10) ** -80
    ortho = compare("circle3d", ref_block(p), sub("circle3d", T), pts)
    assert ortho.objective_excess_plane is None
    assert abs(ortho.objective_reference - 2) < M(10) ** -40


@pytest.mark.parametrize("feature", ["sphere", "cylinder", "torus", "plane"])
def test_a_submission_equal_to_the_reference_but_its_last_digit_gets_the_excess_right(feature):
    """T differs from R in the 45th decimal only: the excess (≈1e-60 or less) is still given to its printed digits.

    At 50 digits the two sums differ by less than their rounding; the comparison
    makes them again at a higher precision.  Checked against both sums at 200
    digits, and for the plane against the exact rational excess of the fast path.
    """
    import numpy as np
    from reference.compare import core
    from reference.compare import measures as Mm

    from .compare_cases import geometries
    from .test_compare_uncertainty import _random_feature

    Rx, pts = _random_feature(feature, np.random.default_rng(5))
    ref = ref_block(Rx, bound="1e-40")
    doc = sub(feature, Rx)
    name = sorted(doc["parameters"])[0]
    v = doc["parameters"][name]
    last = (v[0] if isinstance(v, list) else v)
    bumped = last[:-1] + str((int(last[-1]) + 1) % 10)
    doc["parameters"][name] = [bumped] + v[1:] if isinstance(v, list) else bumped
    got = compare(feature, ref, doc, pts)
    slow = compare(feature, ref, doc, pts, exhaustive=True)
    with geometries(feature, ref, doc, pts, 200) as (P, B, Rm, Tm):
        X = P.mp_points()
        ET, ER = Mm.objective(feature, Tm, X, B), Mm.objective(feature, Rm, X, B)
        exact = (ET - ER) / ER
    assert exact != 0 and abs(exact) < mp.mpf(10) ** -40
    for c in (got, slow):
        assert mp.nstr(c.objective_excess, 6) == mp.nstr(exact, 6), feature
    assert core.WORKING_DIGITS < 60


def test_an_excess_that_200_digit_sums_cannot_settle_is_said_to_be_not_significant():
    """T equal to R to 195 decimals: no pass settles the excess, and the report says its digits mean nothing.

    Written in R's names the derivatives at R (.expansion) do settle it, and
    give the digits of a 500-digit sum; written with a diameter (where they do
    not apply) the sums over the points are all there is."""
    from decimal import Decimal, localcontext

    import numpy as np
    from reference.compare import measures as Mm

    from .compare_cases import geometries
    from .test_compare_uncertainty import _random_feature

    Rx, pts = _random_feature("cylinder", np.random.default_rng(8))
    ref = ref_block(Rx, bound="1e-40")
    doc = sub("cylinder", Rx)
    doc["parameters"]["radius"] = doc["parameters"]["radius"] + "0" * 150 + "1"      # + 1e-196
    settled = compare("cylinder", ref, doc, pts)
    assert not any("settle" in w for w in settled.warnings)
    with geometries("cylinder", ref, doc, pts, 500) as (P, B, Rm, Tm):
        X = P.mp_points()
        ER = Mm.objective("cylinder", Rm, X, B)
        exact = (Mm.objective("cylinder", Tm, X, B) - ER) / ER
    assert exact != 0 and mp.nstr(settled.objective_excess, 6) == mp.nstr(exact, 6)
    with localcontext() as ctx:
        ctx.prec = 400
        diameter = str(2 * Decimal(doc["parameters"].pop("radius")))
    doc["parameters"]["diameter"] = diameter
    got = compare("cylinder", ref, doc, pts)
    assert any("do not settle the objective excess" in w for w in got.warnings)
    near = sub("cylinder", Rx)
    near["parameters"]["radius"] = near["parameters"]["radius"] + "0" * 40 + "1"     # + 1e-86: 200 digits settle it
    assert not any("settle" in w for w in compare("cylinder", ref, near, pts).warnings)


@pytest.mark.parametrize("path", ["nist/nist-lin2d9.json", "open/circle3d-projected-lower-008.json"])
def test_the_reference_itself_scored_in_mpmath_has_no_excess_and_no_warning(path):
    """Datasets whose E_R the double-double sum does not settle: the very same parameters still give exactly 0."""
    from pathlib import Path

    from reference.compare import compare_dataset
    from reference.datasets.dataset_file import read_document

    doc = read_document(Path(__file__).resolve().parents[2] / "datasets" / path)
    c = compare_dataset(doc, {"feature": doc["feature"], "parameters": doc["reference"]["parameters"]})
    assert c.objective_excess == 0
    assert not any("settle" in w for w in c.warnings)


def test_an_excess_the_bounds_show_below_1e_40_skips_the_50_digit_sums(monkeypatch):
    """A certified cylinder and a result equal to it but its last digit: the sums start at 100 digits.

    The result is written with a diameter, so that the sums over the points are
    what scores it; in R's own names the derivatives at R (.expansion) score it
    with no sum at all, to the same printed digits."""
    from decimal import Decimal, localcontext
    from pathlib import Path

    from reference.compare import compare_dataset, core
    from reference.datasets.dataset_file import read_document

    doc = read_document(Path(__file__).resolve().parents[2] / "datasets" / "open" / "cylinder-average-001.json")
    params = dict(doc["reference"]["parameters"])
    d = Decimal(params["radius"])
    with localcontext() as ctx:
        ctx.prec = 200
        params["radius"] = str(d + Decimal(1).scaleb(d.as_tuple().exponent))
        as_diameter = {k: v for k, v in params.items() if k != "radius"}
        as_diameter["diameter"] = str(2 * Decimal(params["radius"]))
    starts = []
    real = core._objectives_mp
    monkeypatch.setattr(core, "_objectives_mp", lambda *a: starts.append(a[-1]) or real(*a))
    c = compare_dataset(doc, {"feature": "cylinder", "parameters": as_diameter})
    assert starts == [100]
    assert 0 < c.objective_excess < mp.mpf(10) ** -40 and c.warnings == ()
    e = compare_dataset(doc, {"feature": "cylinder", "parameters": params})
    assert starts == [100]
    assert mp.nstr(e.objective_excess, 6) == mp.nstr(c.objective_excess, 6) and e.warnings == ()
