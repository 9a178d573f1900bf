"""Known-answer tests of the comparison measures, one or more per feature (issue 4, item 6)."""
from __future__ import annotations

import pytest
from mpmath import mp

from reference.compare import compare
from reference.fitting.fit import fit

from .compare_cases import cylinder_points, ref_block, rot_y, sphere_points, sub


def _close(m, exact, rel=mp.mpf(10) ** -30):
    """The reported value equals the exact one to within its bound (and the bound is tiny)."""
    with mp.workdps(60):
        assert abs(m.value - mp.mpf(exact)) <= m.bound + rel
        assert m.bound < mp.mpf(10) ** -25


def test_sphere_centre_moved_by_delta_gives_separation_delta():
    mp.dps = 60
    c = [mp.mpf("100.5"), mp.mpf(-20), mp.mpf(3)]
    u = [mp.mpf(2) / 7, mp.mpf(3) / 7, mp.mpf(6) / 7]   # a unit vector
    delta = mp.mpf("0.0012")
    R = {"center": c, "radius": mp.mpf(25)}
    T = {"center": [a + delta * b for a, b in zip(c, u)], "radius": mp.mpf("25.0003")}
    res = compare("sphere", ref_block(R), sub("sphere", T), sphere_points([100.5, -20, 3], 25))
    _close(res.measures["separation"], delta)
    _close(res.measures["radius_difference"], "0.0003")
    assert list(res.measures) == ["separation", "radius_difference"]


def test_circle2d_centre_and_radius():
    mp.dps = 60
    R = {"center": [mp.mpf(3), mp.mpf(4)], "radius": mp.mpf(10)}
    T = {"center": [mp.mpf("3.0003"), mp.mpf("3.9996")], "radius": mp.mpf("9.999")}
    pts = [["13", "4"], ["3", "14"], ["-7", "4"], ["3", "-6"]]
    res = compare("circle2d", ref_block(R), sub("circle2d", T), pts)
    _close(res.measures["separation"], "0.0005")
    _close(res.measures["radius_difference"], "-0.001")


@pytest.mark.parametrize("feature", ["cylinder", "line3d", "cone"])
def test_axis_tilted_about_the_end_of_the_data_gives_tilt_and_L_sin_alpha(feature):
    mp.dps = 60
    L, alpha = mp.mpf(80), mp.mpf("0.003")
    R = {"point": [mp.mpf(0)] * 3, "direction": [mp.mpf(0), mp.mpf(0), mp.mpf(1)]}
    T = {"point": [mp.mpf(0)] * 3, "direction": rot_y([0, 0, 1], alpha)}
    if feature == "cylinder":
        R["radius"] = T["radius"] = mp.mpf(12)
    if feature == "cone":
        R["radius"] = T["radius"] = mp.mpf(12)
        R["apex_angle_deg"] = T["apex_angle_deg"] = mp.mpf(10)
    pts = cylinder_points(12, 80)
    res = compare(feature, ref_block(R), sub(feature, T), pts)
    _close(res.measures["tilt"], alpha)
    _close(res.measures["separation"], L * mp.sin(alpha))


def test_line2d_turned_and_shifted():
    mp.dps = 60
    L, alpha, delta = mp.mpf(50), mp.mpf("0.01"), mp.mpf("0.002")
    R = {"point": [mp.mpf(0), mp.mpf(0)], "direction": [mp.mpf(1), mp.mpf(0)]}
    T = {"point": [mp.mpf(0), delta], "direction": [mp.cos(alpha), mp.sin(alpha)]}
    pts = [[f"{x}", "0.001"] for x in (0, 10, 25, 50)]
    res = compare("line2d", ref_block(R), sub("line2d", T), pts)
    _close(res.measures["tilt"], alpha)
    _close(res.measures["separation"], L * mp.sin(alpha) + delta * mp.cos(alpha))


def test_plane_shifted_and_tilted_gives_separation_at_the_far_corner():
    mp.dps = 60
    a, delta, alpha = 40, mp.mpf("0.004"), mp.mpf("0.0002")
    R = {"point": [mp.mpf(0)] * 3, "normal": [mp.mpf(0), mp.mpf(0), mp.mpf(1)]}
    T = {"point": [mp.mpf(0), mp.mpf(0), delta], "normal": rot_y([0, 0, 1], alpha)}
    pts = [[str(x), str(y), "0"] for x in (-a, 0, a) for y in (-a, a)]
    res = compare("plane", ref_block(R), sub("plane", T), pts)
    _close(res.measures["tilt"], alpha)
    # along R's normal from the foot (x, y, 0) to T: z = δ − x·tan α, largest at x = −a
    _close(res.measures["separation"], delta + a * mp.tan(alpha))


def test_cone_apex_angle_and_radius_at_the_centroid():
    mp.dps = 60
    R = {"point": [mp.mpf(0)] * 3, "direction": [mp.mpf(0), mp.mpf(0), mp.mpf(1)],
         "radius": mp.mpf(12), "apex_angle_deg": mp.mpf(30)}
    T = dict(R, apex_angle_deg=mp.mpf("30.01"), radius=mp.mpf("12.002"))
    pts = cylinder_points(12, 80)
    zg = sum(mp.mpf(p[2]) for p in pts) / len(pts)
    res = compare("cone", ref_block(R), sub("cone", T), pts)
    rT = mp.mpf("12.002") + zg * mp.tan(mp.mpf("30.01") * mp.pi / 360)
    rR = 12 + zg * mp.tan(mp.mpf(30) * mp.pi / 360)
    _close(res.measures["radius_difference"], rT - rR)
    _close(res.measures["apex_angle_difference"], mp.mpf("0.01") * mp.pi / 180)
    _close(res.measures["separation"], 0)
    _close(res.measures["tilt"], 0)


def test_cone_reversed_axis_is_tilted_by_pi():
    mp.dps = 60
    R = {"point": [mp.mpf(0)] * 3, "direction": [mp.mpf(0), mp.mpf(0), mp.mpf(1)],
         "radius": mp.mpf(12), "apex_angle_deg": mp.mpf(30)}
    T = dict(R, direction=[mp.mpf(0), mp.mpf(0), mp.mpf(-1)])
    res = compare("cone", ref_block(R), sub("cone", T), cylinder_points(12, 80))
    _close(res.measures["tilt"], mp.pi)
    assert any("negative radius" in w for w in res.warnings)


@pytest.mark.parametrize("feature", ["circle3d", "torus"])
def test_ring_features_centre_normal_and_radii(feature):
    mp.dps = 60
    alpha = mp.mpf("0.0007")
    R = {"center": [mp.mpf(10), mp.mpf(20), mp.mpf(30)], "normal": [mp.mpf(0), mp.mpf(0), mp.mpf(1)]}
    T = {"center": [mp.mpf(10), mp.mpf("20.0003"), mp.mpf("30.0004")], "normal": rot_y([0, 0, 2], alpha)}
    if feature == "circle3d":
        R["radius"], T["radius"] = mp.mpf(5), mp.mpf("5.0001")
    else:
        R["major_radius"], T["major_radius"] = mp.mpf(5), mp.mpf("5.0001")
        R["minor_radius"], T["minor_radius"] = mp.mpf(1), mp.mpf("0.9998")
    pts = [["15", "20", "30"], ["10", "25", "30"], ["5", "20", "30"], ["10", "15", "30.5"]]
    res = compare(feature, ref_block(R), sub(feature, T), pts)
    _close(res.measures["separation"], "0.0005")
    _close(res.measures["tilt"], alpha)
    _close(res.measures["radius_difference"], "0.0001")
    if feature == "torus":
        _close(res.measures["minor_radius_difference"], "-0.0002")


def test_objective_excess_of_the_reference_itself_is_zero_and_of_a_moved_sphere_positive():
    pts = sphere_points([3, 4, 5], 10, n=15, seed=3)
    res = fit("sphere", pts, digits=30)
    ref = res.to_dict()
    same = compare("sphere", ref, {"feature": "sphere", "parameters": ref["parameters"]}, pts)
    assert same.objective_excess == 0
    moved = dict(ref["parameters"], radius=str(float(ref["parameters"]["radius"]) + 1e-4))
    worse = compare("sphere", ref, {"feature": "sphere", "parameters": moved}, pts)
    # E(r + δ) − E(r) = n δ² at the minimiser in r (∂E/∂r = 0)
    with mp.workdps(30):
        expected = len(pts) * mp.mpf("1e-4") ** 2 / mp.mpf(ref["objective"])
        assert abs(worse.objective_excess / expected - 1) < 1e-6


def test_digits_of_agreement_count_the_agreeing_digits():
    pts = sphere_points([3, 4, 5], 10, n=15, seed=3)
    ref = fit("sphere", pts, digits=30).to_dict()
    p = ref["parameters"]
    # radius wrong in the 8th significant digit (relative error 1e-7 → LRE 7)
    r = mp.mpf(p["radius"]) * (1 + mp.mpf("1e-7"))
    res = compare("sphere", ref, {"feature": "sphere", "parameters": dict(p, radius=mp.nstr(r, 40))}, pts)
    assert res.digits["radius"] == "7.0"
    assert all(float(d) > 30 for d in res.digits["center"])


def test_plane_normal_perpendicular_to_the_reference_has_infinite_separation():
    mp.dps = 60
    R = {"point": [mp.mpf(0)] * 3, "normal": [mp.mpf(0), mp.mpf(0), mp.mpf(1)]}
    T = {"point": [mp.mpf(0)] * 3, "normal": [mp.mpf(1), mp.mpf(0), mp.mpf(0)]}
    res = compare("plane", ref_block(R), sub("plane", T), [["1", "1", "0"], ["-1", "2", "0"], ["0", "-1", "0"]])
    assert res.measures["separation"].value == mp.inf
    assert abs(res.measures["tilt"].value - mp.pi / 2) <= res.measures["tilt"].bound
    assert res.to_dict()["measures"]["separation"]["bound"] == "inf"


def test_decimals_convert_as_mpmath_reads_their_strings():
    """Arith.num / Arith.box skip the string but round exactly as mpmath's own conversion of it does."""
    import random
    from decimal import Decimal

    from mpmath import iv

    from reference.compare import measures as Mm

    rnd = random.Random(4)
    vals = ["0", "-0", "1", "1E+5", "-3.25", "0.1", "1.000000", "-1e-30", "7e-300", "5E+301",
            "12.34567890123456789012345678901234567890123"]
    vals += [repr(rnd.uniform(-1e3, 1e3)) for _ in range(300)]
    vals += [str(Decimal(rnd.randint(-10**40, 10**40)).scaleb(rnd.randint(-60, 20))) for _ in range(300)]
    with mp.workdps(50):
        iv.prec = mp.prec
        B, I = Mm.Arith(mp), Mm.Arith(iv)
        h = Decimal("5e-7")
        for v in vals:
            d = Decimal(v)
            assert B.num(d) == mp.mpf(str(d)), v
            assert I.num(d)._mpi_ == iv.mpf(str(d))._mpi_, v
            lo, hi = Mm._exact_sub(d, h), Mm._exact_sub(d, -h)
            assert I.box(d, h)._mpi_ == iv.mpf([str(lo), str(hi)])._mpi_, v
