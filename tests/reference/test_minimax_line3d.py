"""line3d minimum_zone: local certificates against constructions, rigid motions and an independent float64 LP solver."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from reference.datasets.contacts.line3d import CONSTRUCTIONS
from reference.errors import DegenerateDataError, InputError
from reference.fitting.minimax.line3d import SOLVERS

from .contact_cases import check_constructed, check_refused, check_rigid_motion, constructed, construction

solve = SOLVERS["minimum_zone"]
CASES = [(level, seed) for level in ("lower", "average", "higher") for seed in range(3)]


@pytest.mark.parametrize("level,seed", CASES)
def test_constructed_cylinders_are_certified_locally_to_28_digits_within_their_bounds(level, seed):
    con, pts = constructed(CONSTRUCTIONS, level, seed, 6, 60)
    check_constructed(solve(pts), con, pts, criterion="minimum_zone", certificate="Krawczyk", margin=True)


@pytest.mark.parametrize("seed", range(2))
def test_zone_is_invariant_under_rigid_motions(seed):
    check_rigid_motion(solve, construction(CONSTRUCTIONS, "average", seed, n=30, decimals=4), ("zone",))


def _slp_line3d(X, a, u, iterations=200, shell=False):
    """An independent float64 solver: sequential LP on the distances to the axis (‖w × u‖/‖u‖),
    central finite-difference gradients, a box trust region; minimises max d (a cylinder around a
    line) or, with ``shell``, max d − min d (two coaxial cylinders)."""
    g = X.mean(axis=0)
    Y, a = X - g, a - g
    length = max(np.abs(Y).max(), 1e-300)

    def dist(q, a, u, e1, e2):
        aa = a + q[0] * e1 + q[1] * e2
        uu = u + q[2] * e1 + q[3] * e2
        c = np.cross(Y - aa, uu)
        return np.sqrt(np.einsum("ij,ij->i", c, c) / (uu @ uu))

    r = None
    for _ in range(iterations):
        u = u / np.linalg.norm(u)
        e1, e2 = np.linalg.svd(u[None, :])[2][1:]
        f0 = dist(np.zeros(4), a, u, e1, e2)
        if r is None:
            r = f0.max()
        G = np.empty((len(Y), 4))
        for j in range(4):
            h = np.zeros(4)
            h[j] = 1e-6 * (f0.max() if j < 2 else f0.max() / length)
            G[:, j] = (dist(h, a, u, e1, e2) - dist(-h, a, u, e1, e2)) / (2 * h[j])
        box = [r, r, r / length, r / length]
        m = len(Y)
        if shell:
            # variables q (4), lo, hi: lo ≤ f0 + G q ≤ hi, minimise hi − lo
            A = np.vstack([np.c_[G, np.zeros(m), -np.ones(m)], np.c_[-G, np.ones(m), np.zeros(m)]])
            res = linprog(np.r_[0, 0, 0, 0, -1.0, 1.0], A_ub=A, b_ub=np.r_[-f0, f0],
                          bounds=[(-s, s) for s in box] + [(None, None)] * 2, method="highs")
        else:
            res = linprog(np.r_[0, 0, 0, 0, 1.0], A_ub=np.c_[G, -np.ones(m)], b_ub=-f0,
                          bounds=[(-s, s) for s in box] + [(None, None)], method="highs")
        q = res.x[:4]

        def spread(f):
            return f.max() - f.min() if shell else f.max()

        if spread(dist(q, a, u, e1, e2)) < spread(f0):
            a, u = a + q[0] * e1 + q[1] * e2, u + q[2] * e1 + q[3] * e2
        else:
            r /= 4
            if r < 1e-13 * length:
                break
    u = u / np.linalg.norm(u)
    e1, e2 = np.linalg.svd(u[None, :])[2][1:]
    f = dist(np.zeros(4), a, u, e1, e2)
    return a + g, u, (f.max() - f.min()) if shell else 2 * f.max()


@pytest.mark.parametrize("seed", range(2))
def test_an_independent_float64_lp_solver_from_perturbed_starts_reaches_the_same_zone(seed):
    con = construction(CONSTRUCTIONS, ("average", "higher")[seed], seed, n=40)
    X = np.array([[float(x) for x in p] for p in con.points])
    d = np.array([float(x) for x in con.truth["direction"]])
    p0 = np.array([float(x) for x in con.truth["point"]])
    zone = float(con.truth["zone"])
    rng = np.random.default_rng(seed)
    for _ in range(3):
        a, u, w = _slp_line3d(X, p0 + rng.normal(scale=zone / 4, size=3), d + rng.normal(scale=1e-3, size=3))
        assert abs(w - zone) <= 1e-7 * zone
        assert abs(abs(float(u @ d)) - 1) < 1e-9


@pytest.mark.parametrize("points,error,words", [
    ([["0", "0", "0"], ["1", "2", "3"], ["2", "1", "0"], ["3", "3", "3"]], InputError, "at least 5 points"),
    ([[str(i), str(2 * i), str(3 * i)] for i in range(6)], DegenerateDataError, "collinear"),
    ([["0", "0", "0"]] * 3 + [["1", "1", "x"]] * 2, InputError, "coordinate 3 of point 4"),
])
def test_bad_input_is_refused_with_one_sentence(points, error, words):
    check_refused(solve, points, error, words)
