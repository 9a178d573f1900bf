"""line2d minimum_zone: the exact minimum width, against constructions, brute force and a float64 LP solver."""
from __future__ import annotations

import itertools
from decimal import Decimal
from fractions import Fraction

import mpmath as mp
import numpy as np
import pytest

from reference.datasets.contacts.line2d import CONSTRUCTIONS
from reference.errors import DegenerateDataError, InputError
from reference.fitting.minimax._flat import float_minimum_zone
from reference.fitting.minimax.line2d import SOLVERS

from .contact_cases import assert_within_truth, certified_digits, construction

solve = SOLVERS["minimum_zone"]
CASES = [(level, seed) for level in ("lower", "average", "higher") for seed in range(4)]


@pytest.mark.parametrize("level,seed", CASES)
def test_constructed_strips_are_certified_globally_to_28_digits_within_their_bounds(level, seed):
    con = construction(CONSTRUCTIONS, level, seed)
    pts = [list(p) for p in con.points]
    sol = solve(pts)
    assert sol.optimality == "global"
    assert sol.contacts == con.contacts
    assert certified_digits(sol, pts) >= 28
    assert_within_truth(sol, con.truth, max(abs(float(x)) for p in pts for x in p))
    assert Decimal(sol.margin) > 0


def _brute_width2(pts):
    """Exact minimum width² by brute force: every direction through two points (all hull edges among them)."""
    P = [tuple(Fraction(x) for x in p) for p in pts]
    best = None
    for a, b in itertools.combinations(P, 2):
        e = (b[0] - a[0], b[1] - a[1])
        if e == (0, 0):
            continue
        s = [e[0] * (p[1] - a[1]) - e[1] * (p[0] - a[0]) for p in P]
        w2 = (max(s) - min(s)) ** 2 / (e[0] ** 2 + e[1] ** 2)
        best = w2 if best is None or w2 < best else best
    return best


@pytest.mark.parametrize("seed", range(6))
def test_random_small_sets_match_the_brute_force_minimum_width(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 12))
    pts = [[f"{x:.3f}" for x in p] for p in rng.uniform(-5, 5, size=(n, 2)) * [1, rng.uniform(0.05, 1)]]
    sol = solve(pts)
    with mp.workdps(60):
        w2 = _brute_width2(pts)
        exact = mp.sqrt(mp.mpf(w2.numerator) / w2.denominator)
        assert abs(mp.mpf(sol.parameters["zone"]) - exact) <= mp.mpf(sol.bounds["zone"])


def _rigid(pts, shift):
    # the exact rotation by (3/5, 4/5): decimal points stay exact decimals
    c, s = Decimal("0.6"), Decimal("0.8")
    out = []
    for x, y in pts:
        x, y = Decimal(x), Decimal(y)
        out.append([str(c * x - s * y + Decimal(shift[0])), str(s * x + c * y + Decimal(shift[1]))])
    return out


@pytest.mark.parametrize("seed", range(3))
def test_zone_is_invariant_under_rigid_motions(seed):
    con = construction(CONSTRUCTIONS, "average", seed)
    pts = [list(p) for p in con.points]
    a = solve(pts)
    b = solve(_rigid(pts, ("-123.25", "48.5")))
    assert abs(mp.mpf(a.parameters["zone"]) - mp.mpf(b.parameters["zone"])) <= (
        mp.mpf(a.bounds["zone"]) + mp.mpf(b.bounds["zone"]))
    assert sorted(a.contacts) == sorted(b.contacts)


@pytest.mark.parametrize("seed", range(3))
def test_a_float64_lp_solver_from_perturbed_starts_reaches_the_same_zone(seed):
    con = construction(CONSTRUCTIONS, ("lower", "average", "higher")[seed], seed, n=60)
    X = np.array([[float(x) for x in p] for p in con.points])
    d = np.array([float(x) for x in con.truth["direction"]])
    truth_n = np.array([-d[1], d[0]])
    zone = float(con.truth["zone"])
    rng = np.random.default_rng(seed)
    for _ in range(3):
        start = truth_n + rng.normal(scale=0.02, size=2)
        n, w, _ = float_minimum_zone(X, start)
        assert abs(w - zone) <= 1e-9 * max(zone, 1e-3) + 1e-12 * np.abs(X).max()
        assert abs(abs(float(n @ truth_n)) - 1) < 1e-12


def test_a_rectangle_s_zone_is_exact():
    sol = solve([["0", "0"], ["4", "0"], ["2", "1"], ["1", "0.5"], ["3", "0.2"]])
    assert sol.parameters["zone"].startswith("1.000000000")
    assert sol.bounds == {"point": ["0", "0"], "direction": ["0", "0"], "zone": "0"}
    assert sol.contacts == (0, 1, 2)
    assert "projecting inside" in sol.certificate


def test_collinear_points_have_a_zone_of_width_zero():
    sol = solve([["1", "1"], ["2", "2"], ["3", "3"]])
    assert Decimal(sol.parameters["zone"]) == 0
    assert sol.parameters["direction"][0] == sol.parameters["direction"][1]
    assert "collinear" in sol.certificate


@pytest.mark.parametrize("points,error,words", [
    ([["1", "2"]], InputError, "at least 2 points"),
    ([["1", "2"], ["1", "2"], ["1.0", "2.00"]], DegenerateDataError, "coincide"),
    ([["1", "2"], ["x", "3"]], InputError, "coordinate 1 of point 2"),
    ([["1", "2"], ["1", "2", "3"]], InputError, "point 2 has 3 coordinates"),
    ("12", InputError, "list of coordinate rows"),
    # a square: two perpendicular widths tie, the zone is not unique
    ([["0", "0"], ["1", "0"], ["1", "1"], ["0", "1"]], DegenerateDataError, "not unique"),
])
def test_bad_input_is_refused_with_one_sentence(points, error, words):
    with pytest.raises(error) as exc:
        solve(points)
    msg = str(exc.value)
    assert words in msg and msg.count(". ") == 0 and "\n" not in msg
