"""NIST .fit conventions: conversions to and from canonical parameters, and the comparison."""
from __future__ import annotations

import math
from decimal import Decimal

import pytest
from mpmath import mp

from reference.errors import InputError
from reference.formats.nist import canonical_to_fit, compare, fit_to_canonical, last_digit_unit


def test_sphere_diameter_halved():
    params, extra = fit_to_canonical("sphere", ["1", "2", "3", "7.2457310042345959292"])
    with mp.workdps(60):
        assert params["radius"] == mp.mpf("3.6228655021172979646")
    assert extra == {}


def test_cone_line7_is_distance_to_surface():
    # s = r cos(θ/2): a 90° cone with radius √2 at the axis point has s = 1
    lines = ["0", "0", "0", "0", "0", "1", "1", "90"]
    params, _ = fit_to_canonical("cone", lines)
    with mp.workdps(60):
        assert abs(params["radius"] - mp.sqrt(2)) < mp.mpf(10) ** -55
    back = canonical_to_fit("cone", params)
    assert abs(mp.mpf(back[6]) - 1) < mp.mpf(10) ** -18
    assert back[7] == "90.0"


def test_cone_orthogonal_distance_matches_s():
    # a point on the axis at h = 0 is at orthogonal distance s from the surface:
    # the nearest surface point is at radius r along the generator's normal.
    with mp.workdps(50):
        r, half = mp.mpf("2.5"), mp.radians(30) / 2
        lines = canonical_to_fit("cone", {"point": [0, 0, 0], "direction": [0, 0, 1], "radius": r, "apex_angle_deg": 30})
        assert abs(mp.mpf(lines[6]) - r * mp.cos(half)) < mp.mpf(10) ** -18


def test_line2d_drops_and_restores_the_constant_coordinate():
    lines = ["-476.70427", "95.3292", "848.167", "0", "0.96715335543028082406", "0.25419360157161487775"]
    params, extra = fit_to_canonical("line2d", lines)
    assert extra == {"fixed_column": 0, "fixed_value": "-476.70427"}
    assert [mp.nstr(x, 10) for x in params["point"]] == ["95.3292", "848.167"]
    back = canonical_to_fit("line2d", params, fixed_column=0, fixed_value="-476.70427")
    assert back[0] == "-476.70427" and back[3] == "0"
    assert mp.mpf(back[4]) == mp.mpf(lines[4])


def test_line2d_needs_exactly_one_zero_component():
    with pytest.raises(InputError, match="exactly one direction component equal to 0, got 2"):
        fit_to_canonical("line2d", ["1", "2", "3", "0", "0", "1"])


def test_wrong_number_of_lines():
    with pytest.raises(InputError, match="a NIST plane .fit file has 6 numbers, got 5"):
        fit_to_canonical("plane", ["1"] * 5)


def test_last_digit_unit():
    assert last_digit_unit("95.329233333333333333") == Decimal("1e-18")
    assert last_digit_unit("0.000041287488266413790026") == Decimal("1e-24")
    assert last_digit_unit("0") == 0


def test_compare_moves_the_axis_point_and_the_cone_radius():
    # the same cone stated at two axis points: agreement must be exact
    with mp.workdps(60):
        n = [mp.mpf(1) / 3, mp.mpf(2) / 3, mp.mpf(2) / 3]
        a = [mp.mpf("1.5"), mp.mpf("-2"), mp.mpf("0.25")]
        r, ang = mp.mpf("3"), mp.mpf("40")
        t = mp.mpf("7.5")
        a2 = [x + t * m for x, m in zip(a, n)]
        r2 = r + t * mp.tan(mp.radians(ang) / 2)
        nist = canonical_to_fit("cone", {"point": a2, "direction": n, "radius": r2, "apex_angle_deg": ang}, digits=40)
        ours = {"point": [str(x) for x in a], "direction": [mp.nstr(x, 50) for x in n], "radius": "3", "apex_angle_deg": "40"}
        ag = compare("cone", ours, nist)
    assert len(ag) == 8
    assert all(x.digits > 35 for x in ag)


def test_compare_flips_a_free_direction_and_reports_digits():
    nist = ["0", "0", "0", "0", "0", "1", "2.0000000000000000001"]
    ours = {"point": ["0", "0", "5"], "direction": ["0", "0", "-1"], "radius": "1"}
    ag = compare("cylinder", ours, nist)
    assert [a.name for a in ag] == ["point[0]", "point[1]", "point[2]", "direction[0]", "direction[1]", "direction[2]", "diameter"]
    assert all(math.isinf(a.digits) for a in ag[:6])
    assert ag[6].ulps == pytest.approx(1.0)
    assert ag[6].digits == pytest.approx(19 + math.log10(2), abs=1e-9)
