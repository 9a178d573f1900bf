"""cylinder minimum_zone (cylindricity): local certificates, constructions, rigid motions, an LP solver."""
from __future__ import annotations

from decimal import Decimal

import mpmath as mp
import numpy as np
import pytest

from reference.datasets.contacts.cylinder import CONSTRUCTIONS
from reference.errors import DegenerateDataError, InputError
from reference.fitting.minimax.cylinder import SOLVERS

from .test_minimax_line2d import assert_within_truth, certified_digits, construction
from .test_minimax_line3d import _slp_line3d
from .test_minimax_plane import _rigid

solve = SOLVERS["minimum_zone"]
CASES = [(level, seed) for level in ("lower", "average", "higher") for seed in range(3)]


@pytest.mark.parametrize("level,seed", CASES)
def test_constructed_shells_are_certified_locally_to_28_digits_within_their_bounds(level, seed):
    con = construction(CONSTRUCTIONS, level, seed, n=int(np.random.default_rng(seed).integers(8, 60)))
    pts = [list(p) for p in con.points]
    sol = solve(pts)
    assert sol.optimality == "local"
    assert sol.contacts == con.contacts
    assert len(sol.multipliers) == 6 and all(Decimal(x) > 0 for x in sol.multipliers)
    assert certified_digits(sol, pts) >= 28
    assert_within_truth(sol, con.truth, max(abs(float(x)) for p in pts for x in p))
    assert Decimal(sol.margin) > 0
    assert "3 outer and 3 inner contacts" in sol.certificate


@pytest.mark.parametrize("seed", range(2))
def test_zone_and_radius_are_invariant_under_rigid_motions(seed):
    con = construction(CONSTRUCTIONS, "average", seed, n=30, decimals=4)
    pts = [list(p) for p in con.points]
    a = solve(pts)
    b = solve(_rigid(pts, ("-250.5", "17.25", "3")))
    for name in ("zone", "radius"):
        assert abs(mp.mpf(a.parameters[name]) - mp.mpf(b.parameters[name])) <= (
            mp.mpf(a.bounds[name]) + mp.mpf(b.bounds[name]))
    assert a.contacts == b.contacts


@pytest.mark.parametrize("seed", range(2))
def test_an_independent_float64_lp_solver_from_perturbed_starts_reaches_the_same_zone(seed):
    con = construction(CONSTRUCTIONS, ("average", "higher")[seed], seed, n=40)
    X = np.array([[float(x) for x in p] for p in con.points])
    d = np.array([float(x) for x in con.truth["direction"]])
    p0 = np.array([float(x) for x in con.truth["point"]])
    zone = float(con.truth["zone"])
    rng = np.random.default_rng(seed)
    for _ in range(3):
        a, u, w = _slp_line3d(X, p0 + rng.normal(scale=zone, size=3), d + rng.normal(scale=1e-3, size=3),
                              shell=True)
        assert abs(w - zone) <= 1e-7 * zone
        assert abs(abs(float(u @ d)) - 1) < 1e-9


@pytest.mark.parametrize("points,error,words", [
    ([["0", "0", "0"], ["1", "2", "3"], ["2", "1", "0"], ["3", "3", "3"], ["1", "0", "1"]], InputError,
     "at least 6 points"),
    ([[str(i), str(i * i), "2"] for i in range(8)], DegenerateDataError, "coplanar"),
])
def test_bad_input_is_refused_with_one_sentence(points, error, words):
    with pytest.raises(error) as exc:
        solve(points)
    msg = str(exc.value)
    assert words in msg and msg.count(". ") == 0 and "\n" not in msg


def test_a_partial_sector_is_certified_within_its_bounds():
    # the hard level draws partial sectors (150°–270°) half the time
    for seed in range(20):
        con = construction(CONSTRUCTIONS, "higher", seed, n=25)
        if "360° sector" not in con.description:
            break
    assert "° sector" in con.description and "360° sector" not in con.description
    pts = [list(p) for p in con.points]
    sol = solve(pts)
    assert sol.contacts == con.contacts
    assert_within_truth(sol, con.truth, max(abs(float(x)) for p in pts for x in p))
