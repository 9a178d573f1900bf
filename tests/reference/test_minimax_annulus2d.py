"""The global certificate of the minimum-zone circle (reference/fitting/minimax/_annulus2d.py).

Checked from several sides: constructed rings come out global; a point set with two separated local minima gets
the better one certified global and the worse one refused; a nearly straight profile stays local with the
warning; an exact enumeration of every vertex of the nearest/farthest Voronoi overlay (every centre fixed by four
points, 2+2, 3+1, 1+3) and a dense grid of centres agree with the certified value on small sets, both ways; the
inequalities of the ball about the centre and of the far region hold at sampled centres in 50-digit arithmetic;
rigid motions of the data change neither the optimality nor the zone.
"""
from __future__ import annotations

from decimal import Decimal
from itertools import combinations

import numpy as np
import pytest
from flint import arb, fmpq
from mpmath import mp

from reference.datasets.contacts.circle2d import CONSTRUCTIONS
from reference.fitting.fit import fit
from reference.fitting.minimax import _annulus2d, circle2d
from reference.fitting.minimax._annulus2d import global_certificate, minimum_width_lower
from reference.fitting.minimax.exact import circumcentre, read_points, sq_dist
from reference.fitting.minimax.radial import _prove, exact_centre
from reference.numerics.arith import arb_precision

# two separated local minima of the annulus (found by a search from many starts): the better one has the outer
# contacts [1, 5] and inner [6, 7], zone ≈ 0.5324; the worse one outer [0, 5], inner [2, 7], zone ≈ 0.5682
TWO_MINIMA = [["-0.951", "0.347"], ["0.838", "0.654"], ["0.771", "0.321"], ["-0.509", "0.537"], ["-0.577", "0.663"],
              ["-0.875", "0.651"], ["-0.671", "-0.250"], ["-0.367", "0.383"]]


def _construct(level, k, n=None):
    rng = np.random.default_rng([14, 2, k, ("lower", "average", "higher").index(level)])
    return CONSTRUCTIONS["minimum_zone"](rng, level, n or int(rng.integers(8, 80)), 6)


@pytest.mark.parametrize("level", ["lower", "average", "higher"])
@pytest.mark.parametrize("k", range(3))
def test_constructed_rings_are_certified_global_with_the_sentence_saying_how(level, k):
    con = _construct(level, k)
    sol = circle2d.minimum_zone([list(p) for p in con.points])
    assert sorted(sol.contacts) == sorted(con.contacts)
    assert sol.optimality == "global", sol.warnings
    assert "global: every centre farther than" in sol.certificate and "boxes of centres" in sol.certificate
    assert not any("global certificate failed" in w for w in sol.warnings)


def _proven(pts, outer, inner):
    P = read_points(pts, 2, 4, "circle")
    got = _prove(P, outer, inner, 256)
    assert got is not None
    return P, got


def test_of_two_separated_local_minima_the_worse_is_refused_and_the_better_certified_global():
    P, (c, R2, r2, *_), = _proven(TWO_MINIMA, [1, 5], [6, 7])
    failure, sentence, figures = global_certificate(P.q, c, R2, r2, [1, 5], [6, 7])
    assert failure is None and sentence.startswith("global:") and figures["boxes"] > 0
    P, (c2, R2b, r2b, *_), = _proven(TWO_MINIMA, [0, 5], [2, 7])
    with arb_precision(128):
        assert (arb(R2b).sqrt() - arb(r2b).sqrt()) > (arb(R2).sqrt() - arb(r2).sqrt())   # a worse strict local minimum
    failure, sentence, _ = global_certificate(P.q, c2, R2b, r2b, [0, 5], [2, 7])
    assert sentence is None and "narrower zone" in failure
    # and the solver, left to itself, publishes the better one as global
    sol = circle2d.minimum_zone(TWO_MINIMA)
    assert sol.optimality == "global" and sorted(sol.contacts) == [1, 5, 6, 7]


def test_the_solver_publishes_local_with_the_warning_when_handed_the_worse_minimum(monkeypatch):
    from reference.fitting.minimax import radial

    real = radial._prove

    def worse_only(pts, outer, inner, bits):
        return real(pts, outer, inner, bits) if (sorted(outer), sorted(inner)) == ([0, 5], [2, 7]) else None
    monkeypatch.setattr(radial, "_prove", worse_only)
    monkeypatch.setattr(radial, "NEAR_ACTIVE", 8)
    monkeypatch.setattr(radial, "PROVED", 10_000)
    sol = circle2d.minimum_zone(TWO_MINIMA)
    assert sol.optimality == "local"
    assert any("global certificate failed" in w and "narrower zone" in w for w in sol.warnings)


def test_a_nearly_straight_short_arc_stays_local_with_the_warning():
    # 30 points on a 2° arc of radius 1000 with radial noise of ±0.05: a certified local minimum, but the points'
    # minimum width exceeds the zone so little that the far region reaches millions of radii out and the boxes
    # between cannot all be excluded within the budget
    rng = np.random.default_rng(0)
    t = np.radians(np.linspace(-1, 1, 30))
    r = 1000 + rng.uniform(-0.05, 0.05, 30)
    pts = [[f"{a:.4f}", f"{b:.4f}"] for a, b in zip(r * np.cos(t) - 1000, r * np.sin(t))]
    sol = circle2d.minimum_zone(pts)
    assert sol.optimality == "local"
    assert any(w.startswith("the global certificate failed (") and w.endswith("certified local only")
               for w in sol.warnings)
    assert "global:" not in sol.certificate and "strict local minimum" in sol.certificate


def test_over_the_box_budget_the_certificate_fails_and_says_so(monkeypatch):
    con = _construct("higher", 1)
    monkeypatch.setattr(_annulus2d, "BOX_BUDGET", 10)
    monkeypatch.setattr(circle2d, "global_certificate",
                        lambda *a: global_certificate(*a, budget=_annulus2d.BOX_BUDGET))
    sol = circle2d.minimum_zone([list(p) for p in con.points])
    assert sol.optimality == "local"
    assert any("needed more than 10 boxes" in w for w in sol.warnings)


# ---------------------------------------------------------------- brute force on small sets

def _zone_at(Q, c, bits=200):
    with arb_precision(bits):
        d = [arb(sq_dist(p, c)).sqrt() for p in Q]
        hi = max(d, key=lambda v: float(v.mid()))
        lo = min(d, key=lambda v: float(v.mid()))
        return hi - lo


def _overlay_vertices(Q):
    """Every centre four points fix: circumcentres of triples (3+1, 1+3) and crossings of two bisectors (2+2)."""
    n = len(Q)
    out = []
    for t in combinations(range(n), 3):
        c = circumcentre([Q[i] for i in t])
        if c is not None:
            out.append(c)
    for a in combinations(range(n), 2):
        for b in combinations(range(n), 2):
            if a < b and not set(a) & set(b):
                c = exact_centre(Q, list(a), list(b))
                if c is not None:
                    out.append(c)
    return out


@pytest.mark.parametrize("seed", range(6))
def test_an_exact_enumeration_of_the_overlay_vertices_and_a_dense_grid_agree_with_the_certificate(seed):
    rng = np.random.default_rng([14, 77, seed])
    n = int(rng.integers(6, 11))
    if seed % 2:     # a noisy ring
        t = rng.uniform(0, 2 * np.pi, n)
        r = 3 + rng.uniform(-0.3, 0.3, n)
        x = np.column_stack([r * np.cos(t), r * np.sin(t)])
    else:            # scattered points: several local minima
        x = rng.uniform(-1, 1, (n, 2))
    pts = [[f"{v:.3f}" for v in p] for p in x]
    x = np.array(pts, dtype=float)
    sol = circle2d.minimum_zone(pts)
    P = read_points(pts, 2, 4, "circle")
    c = [fmpq(*Decimal(v).as_integer_ratio()) for v in sol.parameters["center"]]
    best = min((_zone_at(P.q, v) for v in _overlay_vertices(P.q)), key=lambda v: float(v.mid()))
    width = minimum_width_lower(P.q)
    with mp.workdps(50):
        zone, zb = mp.mpf(sol.parameters["zone"]), mp.mpf(sol.bounds["zone"])
        lowest = mp.mpf(best.mid().str(40, radius=False))
        if sol.optimality == "global":
            # no vertex of the overlay (where the optimum of a finite problem lies) does better
            assert lowest >= zone - zb - mp.mpf(10) ** -25
            assert abs(lowest - zone) <= zb + mp.mpf(10) ** -25
            # a dense grid of centres about the published one: none below the zone
            xc = np.array([float(v) for v in sol.parameters["center"]])
            g = np.linspace(-1, 1, 81) * float(sol.parameters["radius"])
            X, Y = np.meshgrid(g, g)
            d = np.sqrt((x[:, 0, None, None] - xc[0] - X) ** 2 + (x[:, 1, None, None] - xc[1] - Y) ** 2)
            F = d.max(axis=0) - d.min(axis=0)
            assert F.min() >= float(zone) * (1 - 1e-12)
        else:
            # refused: either a better vertex exists, or the far region was not closed (the width is the bound)
            assert lowest < zone - zb or width <= float(zone) * 1.01 or any("boxes" in w for w in sol.warnings)
    assert sol.optimality == "global" or any("global certificate failed" in w for w in sol.warnings)


def test_the_brute_force_finds_a_better_vertex_exactly_when_the_worse_minimum_is_refused():
    P = read_points(TWO_MINIMA, 2, 4, "circle")
    best = min((_zone_at(P.q, v) for v in _overlay_vertices(P.q)), key=lambda v: float(v.mid()))
    _, (c, R2, r2, *_) = _proven(TWO_MINIMA, [0, 5], [2, 7])
    with arb_precision(200):
        worse = arb(R2).sqrt() - arb(r2).sqrt()
        assert best < worse
    _, (c, R2, r2, *_) = _proven(TWO_MINIMA, [1, 5], [6, 7])
    with arb_precision(200):
        better = arb(R2).sqrt() - arb(r2).sqrt()
        assert abs(float((best - better).mid())) < 1e-30


# ---------------------------------------------------------------- the inequalities themselves

@pytest.mark.parametrize("level", ["average", "higher"])
def test_the_ball_about_the_centre_and_the_far_region_hold_at_sampled_centres_in_50_digits(level):
    for k in range(3):
        con = _construct(level, k)
        pts = [list(p) for p in con.points]
        P = read_points(pts, 2, 4, "circle")
        # the construction's two outer and two inner contacts, told apart by their distance from the true centre
        xc = np.array([float(v) for v in con.truth["center"]])
        by = sorted(con.contacts, key=lambda j: -np.hypot(*(P.x[j] - xc)))
        outer, inner = sorted(by[:2]), sorted(by[2:])
        got = _prove(P, outer, inner, 256)
        assert got is not None
        c, R2, r2, *_ = got
        failure, _, fig = global_certificate(P.q, c, R2, r2, outer, inner)
        assert failure is None
        rng = np.random.default_rng(k)
        with mp.workdps(50):
            Y = [[mp.mpf(int(v.p)) / int(v.q) for v in row] for row in P.q]
            cx, cy = (mp.mpf(int(v.p)) / int(v.q) for v in c)
            w = mp.sqrt(mp.mpf(int(R2.p)) / int(R2.q)) - mp.sqrt(mp.mpf(int(r2.p)) / int(r2.q))

            def F(h):
                d = [mp.sqrt((p[0] - cx - h[0]) ** 2 + (p[1] - cy - h[1]) ** 2) for p in Y]
                return max(d) - min(d)
            for _ in range(40):
                u = rng.normal(size=2)
                u /= np.linalg.norm(u)
                inside = u * fig["rho0"] * rng.uniform(0, 1)
                assert F([mp.mpf(inside[0]), mp.mpf(inside[1])]) >= w
                outside = u * fig["rho_far"] * rng.uniform(1, 5)
                assert F([mp.mpf(outside[0]), mp.mpf(outside[1])]) > w


def test_the_minimum_width_bound_is_the_exact_width_of_a_known_polygon():
    # a 4 × 1 rectangle with interior points: minimum width 1
    Q = [[fmpq(x), fmpq(y)] for x, y in ((0, 0), (4, 0), (4, 1), (0, 1), (1, fmpq(1, 2)), (3, fmpq(1, 3)))]
    w = minimum_width_lower(Q)
    assert 1 - 1e-15 <= w <= 1


# ---------------------------------------------------------------- rigid motions

@pytest.mark.parametrize("level", ["lower", "higher"])
def test_a_rigid_motion_of_the_data_keeps_the_optimality_and_the_zone(level):
    con = _construct(level, 2)
    moved = [[str(Decimal("0.6") * Decimal(a) - Decimal("0.8") * Decimal(b) + Decimal("-31.5")),
              str(Decimal("0.8") * Decimal(a) + Decimal("0.6") * Decimal(b) + Decimal("204.75"))]
             for a, b in con.points]
    r0 = fit("circle2d", [list(p) for p in con.points], criterion="minimum_zone")
    r1 = fit("circle2d", moved, criterion="minimum_zone")
    assert r0.optimality == r1.optimality == "global"
    with mp.workdps(60):
        assert abs(mp.mpf(r0.parameters["zone"]) - mp.mpf(r1.parameters["zone"])) <= \
            mp.mpf(r0.bounds["zone"]) + mp.mpf(r1.bounds["zone"])
