"""cone minimum_zone: local certificates against constructions, rigid motions, an independent float64 LP solver."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from reference.datasets.contacts.cone import CONSTRUCTIONS
from reference.errors import DegenerateDataError, InputError
from reference.fitting.minimax.cone import SOLVERS

from .contact_cases import check_constructed, check_partial_sector, check_refused, check_rigid_motion, constructed, \
    construction

solve = SOLVERS["minimum_zone"]
CASES = [(level, seed) for level in ("lower", "average", "higher") for seed in range(2)]


@pytest.mark.parametrize("level,seed", CASES)
def test_constructed_cone_zones_are_certified_locally_to_28_digits_within_their_bounds(level, seed):
    con, pts = constructed(CONSTRUCTIONS, level, seed, 9, 50)
    sol = solve(pts)
    check_constructed(sol, con, pts, criterion="minimum_zone", n_contacts=7, certificate="4 outer and 3 inner contacts")
    assert 0 < float(sol.parameters["apex_angle_deg"]) < 180


def test_zone_radius_and_angle_are_invariant_under_rigid_motions():
    check_rigid_motion(solve, construction(CONSTRUCTIONS, "average", 0, n=30, decimals=4), ("zone", "apex_angle_deg"))


def _slp_cone(X, a, u, psi, iterations=300):
    """An independent float64 solver: sequential LP on e = ρ cos ψ − t sin ψ over (axis, ψ) with two offsets,
    central finite differences, a box trust region; returns (u, ψ, zone)."""
    g = X.mean(axis=0)
    Y, a = X - g, a - g
    length = np.abs(Y).max()

    def e(x, a, u, e1, e2):
        aa = a + x[0] * e1 + x[1] * e2
        uu = u + x[2] * e1 + x[3] * e2
        uu = uu / np.linalg.norm(uu)
        W = Y - aa
        rho = np.linalg.norm(np.cross(W, uu), axis=1)
        return rho * np.cos(psi + x[4]) - (W @ uu) * np.sin(psi + x[4])

    r = None
    for _ in range(iterations):
        u = u / np.linalg.norm(u)
        e1, e2 = np.linalg.svd(u[None, :])[2][1:]
        f0 = e(np.zeros(5), a, u, e1, e2)
        if r is None:
            r = f0.max() - f0.min()
        steps = np.array([1.0, 1.0, 1.0 / length, 1.0 / length, 1.0 / length])
        G = np.empty((len(Y), 5))
        for j in range(5):
            h = np.zeros(5)
            h[j] = 1e-6 * r * steps[j]
            G[:, j] = (e(h, a, u, e1, e2) - e(-h, a, u, e1, e2)) / (2 * h[j])
        m = len(Y)
        A = np.vstack([np.c_[G, np.zeros(m), -np.ones(m)], np.c_[-G, np.ones(m), np.zeros(m)]])
        res = linprog(np.r_[np.zeros(5), -1.0, 1.0], A_ub=A, b_ub=np.r_[-f0, f0],
                      bounds=[(-r * s, r * s) for s in steps] + [(None, None)] * 2, method="highs")
        x = res.x[:5]
        f1 = e(x, a, u, e1, e2)
        if f1.max() - f1.min() < f0.max() - f0.min():
            a, u, psi = a + x[0] * e1 + x[1] * e2, u + x[2] * e1 + x[3] * e2, psi + x[4]
        else:
            r /= 4
            if r < 1e-13 * length:
                break
    u = u / np.linalg.norm(u)
    e1, e2 = np.linalg.svd(u[None, :])[2][1:]
    f = e(np.zeros(5), a, u, e1, e2)
    return u, psi, f.max() - f.min()


def test_an_independent_float64_lp_solver_from_perturbed_starts_reaches_the_same_zone():
    con = construction(CONSTRUCTIONS, "average", 1, n=40)
    X = np.array([[float(x) for x in p] for p in con.points])
    d = np.array([float(x) for x in con.truth["direction"]])
    p0 = np.array([float(x) for x in con.truth["point"]])
    psi = np.radians(float(con.truth["apex_angle_deg"])) / 2
    zone = float(con.truth["zone"])
    rng = np.random.default_rng(1)
    for _ in range(3):
        u, ps, w = _slp_cone(X, p0 + rng.normal(scale=zone, size=3), d + rng.normal(scale=1e-3, size=3),
                             psi + rng.normal(scale=1e-3))
        assert abs(w - zone) <= 1e-7 * zone
        assert abs(float(u @ d) - 1) < 1e-9 and abs(ps - psi) < 1e-8


@pytest.mark.parametrize("points,error,words", [
    ([[str(i), str(i % 3), str(i % 2)] for i in range(6)], InputError, "at least 7 points"),
    ([[str(i), str(i * i), "2"] for i in range(9)], DegenerateDataError, "coplanar"),
])
def test_bad_input_is_refused_with_one_sentence(points, error, words):
    check_refused(solve, points, error, words)


def test_a_partial_sector_is_certified_within_its_bounds():
    check_partial_sector(solve, CONSTRUCTIONS)
