"""plane minimum_zone (flatness): the exact minimum width against constructions, brute force, an LP solver."""
from __future__ import annotations

import itertools
from decimal import Decimal
from fractions import Fraction

import mpmath as mp
import numpy as np
import pytest

from reference.datasets.contacts.plane import CONSTRUCTIONS, tetrahedron_widths
from reference.errors import DegenerateDataError, InputError
from reference.fitting.minimax._flat import float_minimum_zone
from reference.fitting.minimax.plane import SOLVERS

from .contact_cases import assert_within_truth, certified_digits, construction
from .contact_cases import rigid as _rigid

solve = SOLVERS["minimum_zone"]
CASES = [(level, seed) for level in ("lower", "average", "higher") for seed in range(5)]


@pytest.mark.parametrize("level,seed", CASES)
def test_constructed_slabs_are_certified_globally_to_28_digits_within_their_bounds(level, seed):
    con = construction(CONSTRUCTIONS, level, seed)
    pts = [list(p) for p in con.points]
    sol = solve(pts)
    assert sol.optimality == "global"
    assert sol.contacts == con.contacts
    assert certified_digits(sol, pts, direction="normal") >= 28
    assert_within_truth(sol, con.truth, max(abs(float(x)) for p in pts for x in p))
    assert Decimal(sol.margin) > 0


def test_both_contact_patterns_occur_and_are_named_in_the_certificate():
    seen = set()
    for seed in range(12):
        con = construction(CONSTRUCTIONS, "average", seed)
        cert = solve([list(p) for p in con.points]).certificate
        seen.add("face–vertex" if "face–vertex" in cert else "edge–edge" if "edge–edge" in cert else cert)
    assert seen == {"face–vertex", "edge–edge"}


def _brute_width2(pts):
    """Exact minimum width² by brute force: every plane through three points and every pair of
    point-pair directions (all hull facets and edge pairs are among them)."""
    P = [tuple(Fraction(x) for x in p) for p in pts]

    def sub(a, b):
        return tuple(x - y for x, y in zip(a, b))

    def crs(a, b):
        return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])

    dirs = [sub(b, a) for a, b in itertools.combinations(P, 2)]
    normals = [crs(sub(b, a), sub(c, a)) for a, b, c in itertools.combinations(P, 3)]
    normals += [crs(d1, d2) for d1, d2 in itertools.combinations(dirs, 2)]
    best = None
    for n in normals:
        nn = sum(x * x for x in n)
        if nn == 0:
            continue
        s = [sum(x * y for x, y in zip(n, p)) for p in P]
        w2 = (max(s) - min(s)) ** 2 / nn
        best = w2 if best is None or w2 < best else best
    return best


@pytest.mark.parametrize("seed", range(6))
def test_random_small_sets_match_the_brute_force_minimum_width(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 9))
    scale = [1, rng.uniform(0.2, 1), rng.uniform(0.02, 1)]
    pts = [[f"{x:.3f}" for x in p] for p in rng.uniform(-5, 5, size=(n, 3)) * scale]
    sol = solve(pts)
    with mp.workdps(60):
        w2 = _brute_width2(pts)
        exact = mp.sqrt(mp.mpf(w2.numerator) / w2.denominator)
        assert abs(mp.mpf(sol.parameters["zone"]) - exact) <= mp.mpf(sol.bounds["zone"])


def test_the_constructions_tetrahedron_check_sees_an_edge_edge_minimum():
    # a regular-looking tetrahedron squashed along y: its thinnest direction is between two opposite edges
    P = [tuple(Fraction(x) for x in p) for p in [("0", "0", "0"), ("1.2", "1", "0"), ("1", "0", "1.1"),
                                                  ("0", "1", "1")]]
    best = min(tetrahedron_widths(P))
    assert best[2].startswith("edges")
    sol = solve([[str(x) for x in p] for p in [("0", "0", "0"), ("1.2", "1", "0"), ("1", "0", "1.1"),
                                                ("0", "1", "1")]])
    with mp.workdps(60):
        exact = mp.sqrt(mp.mpf(best[0].numerator) / best[0].denominator)
        assert abs(mp.mpf(sol.parameters["zone"]) - exact) <= mp.mpf(sol.bounds["zone"])
    assert "edge–edge" in sol.certificate and "projections cross" in sol.certificate


@pytest.mark.parametrize("seed", range(3))
def test_zone_is_invariant_under_rigid_motions(seed):
    con = construction(CONSTRUCTIONS, "average", seed, decimals=4)
    pts = [list(p) for p in con.points]
    a = solve(pts)
    b = solve(_rigid(pts, ("-250.5", "17.25", "3")))
    assert abs(mp.mpf(a.parameters["zone"]) - mp.mpf(b.parameters["zone"])) <= (
        mp.mpf(a.bounds["zone"]) + mp.mpf(b.bounds["zone"]))
    assert a.contacts == b.contacts


@pytest.mark.parametrize("seed", range(3))
def test_a_float64_lp_solver_from_perturbed_starts_reaches_the_same_zone(seed):
    con = construction(CONSTRUCTIONS, ("lower", "average", "higher")[seed], seed, n=80)
    X = np.array([[float(x) for x in p] for p in con.points])
    truth_n = np.array([float(x) for x in con.truth["normal"]])
    zone = float(con.truth["zone"])
    rng = np.random.default_rng(seed)
    starts = [np.linalg.svd(X - X.mean(axis=0))[2][-1]] + [truth_n + rng.normal(scale=0.01, size=3)
                                                           for _ in range(3)]
    for start in starts:
        n, w, _ = float_minimum_zone(X, start)
        assert abs(w - zone) <= 1e-9 * zone + 1e-12 * np.abs(X).max()
        assert abs(abs(float(n @ truth_n)) - 1) < 1e-12


def test_a_box_corner_has_the_exact_unit_zone():
    sol = solve([["0", "0", "0"], ["4", "0", "0"], ["0", "4", "0"], ["1", "1", "1"], ["1", "1", "0.5"]])
    assert sol.parameters["normal"] == ["0." + "0" * 35, "0." + "0" * 35, "1." + "0" * 35]
    assert sol.bounds["zone"] == "0" and sol.parameters["zone"].startswith("1.0000000")
    assert sol.contacts == (0, 1, 2, 3)
    assert "projects inside" in sol.certificate


def test_coplanar_points_have_a_zone_of_width_zero():
    sol = solve([["0", "0", "1"], ["1", "0", "1"], ["0", "1", "1"], ["2", "3", "1"]])
    assert Decimal(sol.parameters["zone"]) == 0
    assert [Decimal(x) for x in sol.parameters["normal"]] == [0, 0, 1]
    assert "coplanar" in sol.certificate


@pytest.mark.parametrize("points,error,words", [
    ([["1", "2", "3"], ["2", "3", "4"]], InputError, "at least 3 points"),
    ([["1", "2", "3"]] * 4, DegenerateDataError, "coincide"),
    ([["0", "0", "0"], ["1", "1", "1"], ["2", "2", "2"], ["3", "3", "3"]], DegenerateDataError, "collinear"),
    ([["0", "0", "0"], ["1", "1", "1"], ["2", "2", "nan"]], InputError, "coordinate 3 of point 3"),
    # a regular tetrahedron: three opposite-edge widths tie, the zone is not unique
    ([["0", "0", "0"], ["1", "1", "0"], ["1", "0", "1"], ["0", "1", "1"]], DegenerateDataError, "not unique"),
])
def test_bad_input_is_refused_with_one_sentence(points, error, words):
    with pytest.raises(error) as exc:
        solve(points)
    msg = str(exc.value)
    assert words in msg and msg.count(". ") == 0 and "\n" not in msg


@pytest.mark.parametrize("seed", range(3))
def test_points_on_a_shallow_cap_all_hull_vertices_match_the_brute_force_width(seed):
    # every point is a hull vertex and the caps of candidate directions are narrow: the pruning decides
    rng = np.random.default_rng(50 + seed)
    xy = rng.uniform(-10, 10, size=(11, 2))
    z = 1e-3 * (xy**2).sum(axis=1)
    pts = [[f"{v:.4f}" for v in p] for p in np.c_[xy, z] + [100, -50, 20]]
    sol = solve(pts)
    with mp.workdps(60):
        w2 = _brute_width2(pts)
        exact = mp.sqrt(mp.mpf(w2.numerator) / w2.denominator)
        assert abs(mp.mpf(sol.parameters["zone"]) - exact) <= mp.mpf(sol.bounds["zone"])


def test_an_unverified_hull_is_named_in_the_uncertified_message(monkeypatch):
    """When the hull proof fails, the fit's message says so, not that an enclosure could not be verified."""
    from reference.fitting.fit import fit
    from reference.fitting.minimax import plane

    pts = [list(p) for p in construction(CONSTRUCTIONS, "lower", 0).points]
    assert fit("plane", pts, criterion="minimum_zone").status == "certified"
    monkeypatch.setattr(plane, "_verified_hull", lambda ip: None)
    res = fit("plane", pts, criterion="minimum_zone")
    assert res.status == "uncertified" and res.parameters == {}
    assert res.message.startswith("the minimum_zone plane could not be certified: the convex hull of these points "
                                  "could not be verified exactly")
    assert "enclosure" not in res.message
