"""cylinder: constructed fits of known answer, starting values, mode switching, failures."""
from __future__ import annotations

import math

import numpy as np
import pytest
from mpmath import mp

from reference.geometry import axis as hopp
from reference.errors import DegenerateDataError, InputError
from reference.fitting.fit import fit
from reference.geometry.cylinder import direction_search

from .constructed import (FRAMES, assert_within_bound, foot_on_line, mp_unit, radial_distances, same_sign_as,
                          solve_from, symmetric_levels)

C = ("3.5", "-12", "25.25")
R = 4.0


def _levels(frame):
    d, u, w = FRAMES[frame]
    nu, nw = (math.sqrt(sum(x * x for x in v)) for v in (u, w))
    levels = []
    for k, t in enumerate(("-2", "-0.7", "0.6", "1.9")):
        pairs = []
        for j, theta in enumerate((20 + 7 * k, 65 + 5 * k)):
            rad = R * (1 + 0.01 * ((k + 2 * j) % 3 - 1))       # a few per cent of form error
            a = round(rad * math.cos(math.radians(theta)) / nu, 4)
            b = round(rad * math.sin(math.radians(theta)) / nw, 4)
            pairs.append((str(a), str(b)))
        levels.append((t, pairs))
    return levels


@pytest.mark.parametrize("frame", sorted(FRAMES))
def test_symmetric_points_give_the_known_cylinder_with_honest_bounds(frame):
    d = FRAMES[frame][0]
    levels = _levels(frame)
    r = fit("cylinder", symmetric_levels(C, FRAMES[frame], levels))
    assert r.status == "certified"
    assert r.certified_digits >= 30
    with mp.workdps(60):
        _, rhos = radial_distances(FRAMES[frame], levels)
        radius = sum(rhos) / len(rhos)          # with the axis fixed by symmetry, r is the mean distance
        exact_point, _ = foot_on_line(r.internal["c0"], C, d)
        exact_dir = same_sign_as(r.parameters["direction"], mp_unit(d))
        assert_within_bound(r.parameters["radius"], r.bounds["radius"], radius, "radius")
        assert_within_bound(r.parameters["point"], r.bounds["point"], exact_point, "point")
        assert_within_bound(r.parameters["direction"], r.bounds["direction"], exact_dir, "direction")


def _on_cylinder(rng, n, arc_deg, length, radius, direction, point):
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    u = np.cross(d, [1.0, 0, 0] if abs(d[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    th = rng.uniform(0, math.radians(arc_deg), n)
    z = rng.uniform(-length / 2, length / 2, n)
    return np.asarray(point) + z[:, None] * d + radius * (np.cos(th)[:, None] * u + np.sin(th)[:, None] * v), d


@pytest.mark.parametrize("arc_deg, length", [(30, 40.0), (45, 20.0), (60, 4.0), (360, 1.0)])
def test_partial_arcs_and_short_cylinders_reach_the_true_cylinder(arc_deg, length):
    # points exactly on the cylinder (up to float rounding): the minimum is the true cylinder
    rng = np.random.default_rng(arc_deg)
    pts, d = _on_cylinder(rng, 30, arc_deg, length, 20.0, [0.3, -0.4, 0.5], [150.0, -20.0, 5.0])
    r = fit("cylinder", pts.tolist())
    assert r.status == "certified", r.message
    got = np.array([float(x) for x in r.parameters["direction"]])
    assert min(np.linalg.norm(got - d), np.linalg.norm(got + d)) < 1e-9
    assert float(r.parameters["radius"]) == pytest.approx(20.0, rel=1e-9)


def test_direction_search_finds_the_axis_of_eberlys_skewed_cut():
    # seed 002 §7.7, second experiment: the scatter's main axis is badly tilted, G's minimum is not
    th = 2 * np.pi * np.arange(32) / 32
    i = np.arange(0, 65, 4)
    T, I = np.meshgrid(th, i)
    b = 0.25
    X = np.stack([np.cos(T), np.sin(T), -b + np.cos(T) + 2 * b * I / 64], axis=-1).reshape(-1, 3)
    X = X - X.mean(axis=0)
    w, V = np.linalg.eigh(X.T @ X)
    assert abs(V[:, -1] @ [0, 0, 1]) < 0.8        # the scatter direction is no good here
    starts = direction_search(X)
    best = starts[0]
    assert abs(best["direction"] @ [0, 0, 1]) > 1 - 1e-6
    assert best["radius"] == pytest.approx(1.0, rel=1e-6)


def test_iteration_crosses_the_mode_threshold_and_reaches_the_certified_cylinder():
    # the answer is the z axis, the pole of φ-θ mode; the start is 50° away and so in φ-θ mode
    pts = symmetric_levels(C, FRAMES["z"], _levels("z"))
    start = {"point": [3.5, -12, 25.25], "direction": [math.sin(math.radians(50)), 0, math.cos(math.radians(50))],
             "radius": 5.0}
    sol, feat, X, _ = solve_from("cylinder", pts, start)
    assert "mode-switch" in [s.phase for s in sol.trace]
    assert sol.trace[0].mode == hopp.PHI_THETA and sol.chart.mode == hopp.XI_ETA
    assert sol.converged
    r = fit("cylinder", pts)
    assert r.status == "certified"
    got = feat.orient(feat.canonical_f64(sol.q, sol.chart))
    # float64 convergence is to ~1e-11 on this problem; the certified fit is the reference
    np.testing.assert_allclose(got["direction"], [float(x) for x in r.parameters["direction"]], atol=1e-9)
    assert got["radius"] == pytest.approx(float(r.parameters["radius"]), rel=1e-9)


def test_too_few_points_is_rejected():
    with pytest.raises(InputError, match=r"^a cylinder needs at least 5 points, got 4$"):
        fit("cylinder", [[1, 0, 0], [0, 1, 0], [-1, 0, 1], [0, -1, 1]])


def test_collinear_points_are_rejected():
    with pytest.raises(DegenerateDataError, match=r"^the points are collinear, so no cylinder is defined$"):
        fit("cylinder", [[k, 2 * k, -k] for k in range(6)])


def test_coplanar_points_are_rejected():
    with pytest.raises(DegenerateDataError, match=r"^the points are coplanar, so no cylinder is defined$"):
        fit("cylinder", [[math.cos(t), math.sin(t), 2.5] for t in np.linspace(0, 6, 8)])


def test_noisy_short_partial_arc_reaches_the_lowest_minimum():
    # 30° of arc, height 0.3 r, 3 % noise: Eberly's G prefers a small-radius cylinder here, and
    # the starts from G and the scatter alone end in a higher minimum (this seed was picked so);
    # the profile of the orthogonal criterion over the direction grid finds the basin of the truth
    rng = np.random.default_rng(37)
    d = np.array([0.3, -0.4, 0.5]) / np.linalg.norm([0.3, -0.4, 0.5])
    u = np.cross(d, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    th = rng.uniform(0, math.radians(30), 40)
    z = rng.uniform(-1.5, 1.5, 40)
    radial = np.cos(th)[:, None] * u + np.sin(th)[:, None] * v
    pts = np.round(np.array([150.0, -20.0, 5.0]) + z[:, None] * d + (10 + 0.3 * rng.standard_normal(40))[:, None] * radial, 4)
    from_truth, _, _, _ = solve_from("cylinder", pts.tolist(), {"point": [150.0, -20.0, 5.0], "direction": d, "radius": 10.0})
    r = fit("cylinder", pts.tolist())
    assert r.status == "certified"
    assert float(r.objective) <= from_truth.objective * (1 + 1e-9)


def _trap_arc():
    """The noisy short partial arc above (30° of arc, height 0.3 r, 3 % noise, 40 points; seed 37)."""
    rng = np.random.default_rng(37)
    d = np.array([0.3, -0.4, 0.5]) / np.linalg.norm([0.3, -0.4, 0.5])
    u = np.cross(d, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    th = rng.uniform(0, math.radians(30), 40)
    z = rng.uniform(-1.5, 1.5, 40)
    radial = np.cos(th)[:, None] * u + np.sin(th)[:, None] * v
    pts = np.round(np.array([150.0, -20.0, 5.0]) + z[:, None] * d + (10 + 0.3 * rng.standard_normal(40))[:, None] * radial, 4)
    return pts, d


def test_subsampled_search_reaches_the_lowest_minimum_of_the_noisy_short_arc():
    # the trap above, every point taken 110 times (4400 points): the same minima, but past 4000 points the
    # starts are solved on a subsample first, the direction grid's profile is staged (125, then 500 points)
    # and starts that reach one minimum of the subsample share its solve on all points
    pts, d = _trap_arc()
    many = np.tile(pts, (110, 1))
    assert many.shape[0] > 2 * 2000
    from_truth, _, _, _ = solve_from("cylinder", many.tolist(), {"point": [150.0, -20.0, 5.0], "direction": d, "radius": 10.0})
    r = fit("cylinder", many.tolist())
    assert r.status == "certified"
    assert float(r.objective) <= from_truth.objective * (1 + 1e-9)
    assert r.starts == 9


def test_starts_solved_together_are_the_starts_solved_one_by_one():
    # solve_starts keeps one solution per start, and the lowest minimum and the minima told apart are those
    # of solving every start on the subsample and then on all points
    from reference.fitting.fit import _distinct
    from reference.fitting.solver import solve_from as solve_one, solve_starts, subsample
    from reference.geometry import get_feature

    pts, _ = _trap_arc()
    X = np.tile(pts - pts.mean(axis=0), (110, 1))
    feat = get_feature("cylinder", "orthogonal", "cartesian")
    size = float(np.max(np.abs(X)))
    starts = feat.initial_estimates(X)
    Xs = subsample(X)
    together = solve_starts(feat, X, starts, size, Xs)
    alone = [solve_one(feat, X, p, size, Xs) for p in starts]
    assert len(together) == len(alone) == len(starts)
    best_t = min(together, key=lambda s: s.objective)
    best_a = min(alone, key=lambda s: s.objective)
    assert best_t.converged
    assert best_t.objective == pytest.approx(best_a.objective, rel=1e-12)
    np.testing.assert_allclose(feat.comparable(best_t.q, best_t.chart), feat.comparable(best_a.q, best_a.chart),
                               rtol=0, atol=1e-9 * size)
    assert _distinct(feat, together, best_t, X) == _distinct(feat, alone, best_a, X)
