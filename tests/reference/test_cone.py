"""cone: constructed fits of known answer, conventions, starting values, mode switching, failures."""
from __future__ import annotations

import math

import numpy as np
import pytest
from mpmath import mp

from reference.geometry import axis as hopp
from reference.numerics.arith import F64
from reference.errors import DegenerateDataError, InputError
from reference.fitting.fit import fit
from reference.geometry import get_feature
from reference.geometry.cone import eberly_cone_starts

from .constructed import (FRAMES, assert_within_bound, foot_on_line, mp_unit, radial_distances, solve_from,
                          symmetric_levels)

C = ("-7.25", "4.5", "60")
R0 = 5.0
HALF = 20.0                       # half apex angle, degrees


def _levels(frame, slope_sign=1):
    d, u, w = FRAMES[frame]
    nd, nu, nw = (math.sqrt(sum(x * x for x in v)) for v in (d, u, w))
    levels = []
    for k, t in enumerate(("-1.5", "-0.5", "0.5", "1.5")):
        h = float(t) * nd
        pairs = []
        for j, theta in enumerate((15 + 9 * k, 70 - 6 * k)):
            rad = (R0 + slope_sign * h * math.tan(math.radians(HALF))) * (1 + 0.01 * ((k + 2 * j) % 3 - 1))
            pairs.append((str(round(rad * math.cos(math.radians(theta)) / nu, 4)),
                          str(round(rad * math.sin(math.radians(theta)) / nw, 4))))
        levels.append((t, pairs))
    return levels


def _known_cone(frame, levels, c0):
    """Exact answer: with the axis fixed by symmetry, the orthogonal line fit in the (h, ρ) plane.

    Returns (point, unit direction toward increasing radius, radius at point, apex angle in degrees).
    """
    hs, rhos = radial_distances(FRAMES[frame], levels)
    n = len(hs)
    hm, rm = sum(hs) / n, sum(rhos) / n
    shh = sum((h - hm) ** 2 for h in hs)
    srr = sum((r - rm) ** 2 for r in rhos)
    shr = sum((h - hm) * (r - rm) for h, r in zip(hs, rhos))
    alpha = mp.atan2(2 * shr, shh - srr) / 2                 # the line's slope angle = half apex angle
    s = rm * mp.cos(alpha) - hm * mp.sin(alpha)             # distance from C to the cone along its normal
    d = FRAMES[frame][0]
    point, h0 = foot_on_line(c0, C, d)
    radius = (s + h0 * mp.sin(alpha)) / mp.cos(alpha)
    direction = mp_unit(d)
    if alpha < 0:
        direction, alpha = [-x for x in direction], -alpha
    return point, direction, radius, 2 * alpha * 180 / mp.pi


@pytest.mark.parametrize("frame", sorted(FRAMES))
def test_symmetric_points_give_the_known_cone_with_honest_bounds(frame):
    levels = _levels(frame)
    r = fit("cone", symmetric_levels(C, FRAMES[frame], levels))
    assert r.status == "certified"
    assert r.certified_digits >= 30
    with mp.workdps(60):
        point, direction, radius, apex = _known_cone(frame, levels, r.internal["c0"])
        assert_within_bound(r.parameters["point"], r.bounds["point"], point, "point")
        assert_within_bound(r.parameters["direction"], r.bounds["direction"], direction, "direction")
        assert_within_bound(r.parameters["radius"], r.bounds["radius"], radius, "radius")
        assert_within_bound(r.parameters["apex_angle_deg"], r.bounds["apex_angle_deg"], apex, "apex_angle_deg")


def test_published_direction_points_toward_increasing_radius():
    # the radius shrinks along +d, so the published direction must be −d, whatever its components' signs
    levels = _levels("random", slope_sign=-1)
    r = fit("cone", symmetric_levels(C, FRAMES["random"], levels))
    assert r.status == "certified"
    d = np.array(FRAMES["random"][0], float) / 7
    got = np.array([float(x) for x in r.parameters["direction"]])
    np.testing.assert_allclose(got, -d, atol=1e-12)
    assert 0 < float(r.parameters["apex_angle_deg"]) < 90


def test_canonical_radius_and_angle_follow_from_s_and_alpha():
    feat = get_feature("cone")
    chart = feat.chart_for({"direction": np.array([0.0, 0.0, 1.0])})
    q = np.array([0.4, 1.3, 0.2, -0.1, 3.0, math.radians(25)])
    p = feat.canonical_f64(q, chart)
    assert p["radius"] == pytest.approx(3.0 / math.cos(math.radians(25)), rel=1e-15)
    assert p["apex_angle_deg"] == pytest.approx(50.0, rel=1e-15)


def test_any_point_on_the_axis_gives_the_same_internal_parameters():
    feat = get_feature("cone")
    u = np.array([0.2, 0.3, 0.9]) / np.linalg.norm([0.2, 0.3, 0.9])
    p0 = np.array([0.3, 0.1, -0.1])          # the axis point nearest the origin (p0 · u = 0)
    params = {"point": p0, "direction": u, "radius": 1.5, "apex_angle_deg": 40.0}
    chart = feat.chart_for(params)
    q0 = feat.from_canonical(params, chart)
    for t in (-12.0, 0.7, 30.0):
        moved = dict(params, point=p0 + t * u, radius=1.5 + t * math.tan(math.radians(20)))
        np.testing.assert_allclose(feat.from_canonical(moved, chart), q0, atol=1e-13)
    apex = dict(params, point=p0 - 1.5 / math.tan(math.radians(20)) * u, radius=0.0)
    np.testing.assert_allclose(feat.from_canonical(apex, chart), q0, atol=1e-13)


def test_flipping_direction_and_angle_describes_the_same_cone():
    feat = get_feature("cone")
    params = {"point": np.array([0.3, 0.1, -0.1]), "direction": np.array([0.2, 0.3, 0.9]), "radius": 1.5,
              "apex_angle_deg": -40.0}
    flipped = feat.orient(params)
    np.testing.assert_allclose(flipped["direction"], -params["direction"])
    assert flipped["apex_angle_deg"] == 40.0 and flipped["radius"] == 1.5
    X = np.random.default_rng(3).uniform(-3, 3, (10, 3))
    E = [feat.objective(feat.from_canonical(p, feat.chart_for(p)), feat.chart_for(p), X, F64, 0)[0]
         for p in (params, flipped)]
    assert E[0] == pytest.approx(E[1], rel=1e-12)


def _frustum(n_h, n_phi, apex, u, half_deg, h0, h1, arc_deg=360.0):
    u = np.asarray(u, float) / np.linalg.norm(u)
    a = np.cross(u, [1.0, 0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(u, a)
    H, P = np.meshgrid(np.linspace(h0, h1, n_h), math.radians(arc_deg) * np.arange(n_phi) / n_phi)
    H, P = H.ravel(), P.ravel()
    rad = H * math.tan(math.radians(half_deg))
    return np.asarray(apex) + H[:, None] * u + rad[:, None] * (np.cos(P)[:, None] * a + np.sin(P)[:, None] * b), u


def test_eberly_moment_start_recovers_a_sampled_frustum():
    # seed 002 §8.1, Listing 16 (fewer points): vertex (3, 2, 1), axis (1, 2, 3)/√14, θ = 45°, h in [1, 2]
    X, u = _frustum(32, 32, [3.0, 2.0, 1.0], [1, 2, 3], 45.0, 1.0, 2.0)
    c = X.mean(axis=0)
    starts = eberly_cone_starts(X - c)
    best = next(s for s in starts if s["direction"] @ u > 0)
    np.testing.assert_allclose(best["direction"], u, atol=1e-9)
    np.testing.assert_allclose(best["point"] + c, [3.0, 2.0, 1.0], atol=1e-8)
    assert best["apex_angle_deg"] == pytest.approx(90.0, abs=1e-7)


@pytest.mark.parametrize("arc_deg, half_deg", [(60, 15.0), (90, 40.0), (360, 0.5), (120, 60.0)])
def test_partial_and_nearly_cylindrical_cones_reach_the_true_cone(arc_deg, half_deg):
    # points exactly on the cone (up to float rounding), far from its apex
    X, u = _frustum(5, 6, [40.0, -10.0, 20.0], [0.5, -0.2, 0.7], half_deg, 30.0, 45.0, arc_deg)
    r = fit("cone", X.tolist())
    assert r.status == "certified", r.message
    got = np.array([float(x) for x in r.parameters["direction"]])
    np.testing.assert_allclose(got, u, atol=1e-8)
    assert float(r.parameters["apex_angle_deg"]) == pytest.approx(2 * half_deg, rel=1e-8)
    # the radius at the published point, from the apex
    p = np.array([float(x) for x in r.parameters["point"]])
    h = (p - [40.0, -10.0, 20.0]) @ u
    assert float(r.parameters["radius"]) == pytest.approx(h * math.tan(math.radians(half_deg)), rel=1e-8)


def test_iteration_crosses_the_mode_threshold_and_reaches_the_certified_cone():
    # the answer's axis is z, the pole of φ-θ mode; the start is 50° away and so in φ-θ mode
    levels = _levels("z")
    pts = symmetric_levels(C, FRAMES["z"], levels)
    start = {"point": [-7.25, 4.5, 60], "direction": [math.sin(math.radians(50)), 0, math.cos(math.radians(50))],
             "radius": 5.0, "apex_angle_deg": 30.0}
    sol, feat, X, _ = solve_from("cone", pts, start)
    assert "mode-switch" in [s.phase for s in sol.trace]
    assert sol.trace[0].mode == hopp.PHI_THETA and sol.chart.mode == hopp.XI_ETA
    assert sol.converged
    r = fit("cone", pts)
    assert r.status == "certified"
    got = feat.orient(feat.canonical_f64(sol.q, sol.chart))
    np.testing.assert_allclose(got["direction"], [float(x) for x in r.parameters["direction"]], atol=1e-9)
    assert got["apex_angle_deg"] == pytest.approx(float(r.parameters["apex_angle_deg"]), rel=1e-9)


def test_too_few_points_is_rejected():
    with pytest.raises(InputError, match=r"^a cone needs at least 6 points, got 5$"):
        fit("cone", [[1, 0, 0], [0, 1, 0], [-1, 0, 1], [0, -1, 1], [2, 0, 2]])


def test_collinear_points_are_rejected():
    with pytest.raises(DegenerateDataError, match=r"^the points are collinear, so no cone is defined$"):
        fit("cone", [[k, 2 * k, -k] for k in range(7)])


def test_coplanar_points_are_rejected():
    with pytest.raises(DegenerateDataError, match=r"^the points are coplanar, so no cone is defined$"):
        fit("cone", [[math.cos(t), 2.5, math.sin(t)] for t in np.linspace(0, 6, 9)])


def test_an_apex_angle_past_180_degrees_is_wrapped_to_the_same_cone():
    # (α, s) and (α − π, −s) give the same distances: 300° is the 60° cone opening the other way
    import numpy as np

    from reference.geometry import get_feature

    cone = get_feature("cone")
    d = np.array([0.6, 0.0, 0.8])
    p = cone.orient({"point": np.zeros(3), "direction": d, "radius": 2.0, "apex_angle_deg": 300.0})
    assert p["apex_angle_deg"] == 60.0
    np.testing.assert_array_equal(p["direction"], -d)
    assert p["radius"] == 2.0
