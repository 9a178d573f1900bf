"""cylinder minimum_zone (cylindricity): local certificates, constructions, rigid motions, an LP solver."""
from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest

from reference.datasets.contacts.cylinder import CONSTRUCTIONS
from reference.errors import DegenerateDataError, InputError
from reference.fitting.minimax.cylinder import SOLVERS

from .contact_cases import check_constructed, check_one_sided, check_partial_sector, check_refused, \
    check_rigid_motion, constructed, construction
from .test_minimax_line3d import _slp_line3d

solve = SOLVERS["minimum_zone"]
CASES = [(level, seed) for level in ("lower", "average", "higher") for seed in range(3)]


@pytest.mark.parametrize("level,seed", CASES)
def test_constructed_shells_are_certified_locally_to_28_digits_within_their_bounds(level, seed):
    con, pts = constructed(CONSTRUCTIONS, level, seed, 8, 60)
    check_constructed(solve(pts), con, pts, criterion="minimum_zone", n_contacts=6,
                      certificate="3 outer and 3 inner contacts", margin=True)


@pytest.mark.parametrize("seed", range(2))
def test_zone_and_radius_are_invariant_under_rigid_motions(seed):
    check_rigid_motion(solve, construction(CONSTRUCTIONS, "average", seed, n=30, decimals=4), ("zone", "radius"))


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
    check_refused(solve, points, error, words)


def test_a_partial_sector_is_certified_within_its_bounds():
    check_partial_sector(solve, CONSTRUCTIONS)


# --- minimum_circumscribed: the smallest cylinder containing every point (a shaft's circumscribed size) ------

from reference.datasets.contacts.cylinder import construct_minimum_circumscribed  # noqa: E402
from reference.fitting.fit import fit  # noqa: E402

circumscribed = SOLVERS["minimum_circumscribed"]
CIRC = {"minimum_zone": construct_minimum_circumscribed}     # the shape test_minimax_line2d.construction reads
CIRC_CASES = [(level, seed) for level in ("lower", "average", "higher") for seed in range(2)]


@pytest.mark.parametrize("level,seed", CIRC_CASES)
def test_constructed_shafts_are_certified_locally_to_28_digits_within_their_bounds(level, seed):
    con, pts = constructed(CIRC, level, seed, 16, 60)
    sol = circumscribed(pts)
    assert set(sol.parameters) == {"point", "direction", "radius"}
    # the truth: five equal distances solved at 80 digits by mpmath (reference.datasets.contacts.line3d)
    check_constructed(sol, con, pts, criterion="minimum_circumscribed", n_contacts=5)
    # at 60 digits, from the published axis: the contacts are at the radius and the others inside, within bounds
    check_one_sided(sol, pts, outside=False)


def test_the_circumscribed_cylinder_is_reached_through_fit_with_its_certificate():
    con = construction(CIRC, "average", 5, n=25)
    res = fit("cylinder", [list(p) for p in con.points], criterion="minimum_circumscribed")
    assert res.status == "certified" and res.optimality == "local"
    assert sorted(res.contact["points"]) == sorted(con.contacts)
    assert "5 contacts on the cylinder" in res.contact["certificate"]


@pytest.mark.parametrize("seed", range(2))
def test_the_circumscribed_radius_is_invariant_under_rigid_motions(seed):
    check_rigid_motion(circumscribed, construction(CIRC, "average", seed, n=30, decimals=4), ("radius",))


def _slsqp_circumscribed(Y, a, u):
    """An independent float64 search: scipy's SLSQP on min s with ρᵢ² ≤ s over a chart of the axis
    (finite-difference derivatives), re-charted about its answer, the best iterate kept."""
    from scipy.optimize import minimize

    def rho2(v, a, u, B):
        aa, uu = a + v[:2] @ B, u + v[2:4] @ B
        c = np.cross(Y - aa, uu)
        return np.einsum("ij,ij->i", c, c) / (uu @ uu)

    best = None
    for _ in range(6):
        u = u / np.linalg.norm(u)
        B = np.linalg.svd(u[None, :])[2][1:]
        s0 = rho2(np.zeros(4), a, u, B).max()
        r = minimize(lambda w: w[4], np.r_[0, 0, 0, 0, s0], method="SLSQP",
                     constraints=[{"type": "ineq", "fun": lambda w: w[4] - rho2(w[:4], a, u, B)}],
                     bounds=[(-0.1 * np.sqrt(s0), 0.1 * np.sqrt(s0))] * 2 + [(-0.1, 0.1)] * 2 + [(None, None)],
                     options={"ftol": 1e-16 * s0, "maxiter": 500})
        a, u = a + r.x[:2] @ B, u + r.x[2:4] @ B
        got = float(np.sqrt(rho2(np.zeros(4), a, u / np.linalg.norm(u), B).max()))
        best = got if best is None else min(best, got)
    return best


@pytest.mark.parametrize("level,seed", [("average", 0), ("higher", 1)])
def test_an_independent_float64_slsqp_search_from_perturbed_starts_reaches_the_same_radius(level, seed):
    con = construction(CIRC, level, seed, n=40)
    X = np.array([[float(x) for x in p] for p in con.points])
    g = X.mean(axis=0)
    Y = X - g
    d = np.array([float(x) for x in con.truth["direction"]])
    p0 = np.array([float(x) for x in con.truth["point"]]) - g
    R = float(con.truth["radius"])
    rng = np.random.default_rng(seed)
    for _ in range(3):
        start_u = d + rng.normal(scale=1e-2, size=3)
        start_a = p0 + rng.normal(scale=1e-2 * R, size=3)
        got = _slsqp_circumscribed(Y, start_a, start_u)
        assert got >= R * (1 - 1e-11)            # nothing smaller than the certified optimum
        assert got <= R * (1 + 1e-7)


@pytest.mark.parametrize("points,error,words", [
    ([["0", "0", "0"], ["1", "2", "3"], ["2", "1", "0"], ["3", "3", "3"]], InputError, "at least 5 points"),
    ([[str(i), str(2 * i), str(3 * i)] for i in range(8)], DegenerateDataError, "collinear"),
])
def test_bad_circumscribed_input_is_refused_with_one_sentence(points, error, words):
    check_refused(circumscribed, points, error, words)


def test_a_circumscribed_dataset_scores_itself_zero_and_a_perturbed_axis_as_a_different_answer():
    from reference.compare.core import compare_dataset
    from reference.datasets.dataset_file import DATASETS_DIR
    import json

    doc = json.loads((DATASETS_DIR / "open" / "cylinder-minimum-circumscribed-average-002.json")
                     .read_text(encoding="ascii"))
    ref = doc["reference"]["parameters"]
    c = compare_dataset(doc, {"feature": "cylinder", "parameters": ref})
    assert c.criterion == "minimum_circumscribed" and "zone_difference" not in c.measures
    for name, m in c.measures.items():
        assert abs(m.value) <= m.bound, name
    assert abs(c.objective_excess) <= mp.mpf(10) ** -30 and c.deviation_kind == "numerical error"
    # the axis moved by 1e-4 of the radius: the cylinder about it must grow to hold the points
    R = mp.mpf(ref["radius"])
    moved = dict(ref, point=[str(mp.mpf(ref["point"][0]) + R * mp.mpf("1e-4"))] + ref["point"][1:])
    c = compare_dataset(doc, {"feature": "cylinder", "parameters": moved})
    assert c.objective_excess > mp.mpf(10) ** -6 and c.deviation_kind == "different answer"
    assert c.measures["separation"].value > c.measures["separation"].bound


# --- maximum_inscribed: the largest cylinder with no point inside, its axis inside the points' hull ----------

from reference.datasets.contacts.cylinder import construct_maximum_inscribed  # noqa: E402
from reference.errors import CertificationError  # noqa: E402

inscribed = SOLVERS["maximum_inscribed"]
BORE = {"minimum_zone": construct_maximum_inscribed}


@pytest.mark.parametrize("level,seed", CIRC_CASES)
def test_constructed_bores_are_certified_locally_to_28_digits_within_their_bounds(level, seed):
    con, pts = constructed(BORE, level, seed, 16, 60)
    sol = inscribed(pts)
    check_constructed(sol, con, pts, criterion="maximum_inscribed", n_contacts=5,
                      certificate="proven inside the points' convex hull")
    check_one_sided(sol, pts, outside=True)


@pytest.mark.parametrize("seed", range(2))
def test_the_inscribed_radius_is_invariant_under_rigid_motions(seed):
    check_rigid_motion(inscribed, construction(BORE, "average", seed, n=30, decimals=4), ("radius",))


def _slsqp_inscribed_check(Y, a, u, contacts):
    """An independent float64 search: SLSQP on max s with ρᵢ² ≥ s in a small trust region, re-charted, the
    best iterate whose axis stays inside the hull (Delaunay) between the contacts kept."""
    from scipy.optimize import minimize
    from scipy.spatial import Delaunay

    tri = Delaunay(Y)

    def rho2(v, a, u, B):
        aa, uu = a + v[:2] @ B, u + v[2:4] @ B
        c = np.cross(Y - aa, uu)
        return np.einsum("ij,ij->i", c, c) / (uu @ uu)

    best = None
    for _ in range(6):
        u = u / np.linalg.norm(u)
        B = np.linalg.svd(u[None, :])[2][1:]
        s0 = rho2(np.zeros(4), a, u, B).min()
        r = minimize(lambda w: -w[4], np.r_[0, 0, 0, 0, s0], method="SLSQP",
                     constraints=[{"type": "ineq", "fun": lambda w: rho2(w[:4], a, u, B) - w[4]}],
                     bounds=[(-0.05 * np.sqrt(s0), 0.05 * np.sqrt(s0))] * 2 + [(-0.05, 0.05)] * 2 + [(None, None)],
                     options={"ftol": 1e-16 * s0, "maxiter": 500})
        a, u = a + r.x[:2] @ B, u + r.x[2:4] @ B
        un = u / np.linalg.norm(u)
        t = (Y[list(contacts)] - a) @ un
        if np.all(tri.find_simplex(np.array([a + t.min() * un, a + t.max() * un])) >= 0):
            got = float(np.sqrt(rho2(np.zeros(4), a, un, B).min()))
            best = got if best is None else max(best, got)
    return best


@pytest.mark.parametrize("level,seed", [("average", 0), ("higher", 1)])
def test_an_independent_float64_slsqp_search_from_perturbed_starts_reaches_the_same_inscribed_radius(level, seed):
    con = construction(BORE, level, seed, n=40)
    X = np.array([[float(x) for x in p] for p in con.points])
    g = X.mean(axis=0)
    Y = X - g
    d = np.array([float(x) for x in con.truth["direction"]])
    p0 = np.array([float(x) for x in con.truth["point"]]) - g
    R = float(con.truth["radius"])
    rng = np.random.default_rng(seed)
    for _ in range(3):
        got = _slsqp_inscribed_check(Y, p0 + rng.normal(scale=1e-2 * R, size=3), d + rng.normal(scale=1e-2, size=3),
                                     con.contacts)
        assert got <= R * (1 + 1e-11)            # nothing larger than the certified optimum
        assert got >= R * (1 - 1e-7)


@pytest.mark.parametrize("points,error,words", [
    ([["0", "0", "0"], ["1", "2", "3"], ["2", "1", "0"], ["3", "3", "3"]], InputError, "at least 5 points"),
    ([[str(i), str(i * i), "2"] for i in range(8)], DegenerateDataError, "coplanar"),
])
def test_bad_inscribed_input_is_refused_with_one_sentence(points, error, words):
    check_refused(inscribed, points, error, words)


def test_an_inscribed_axis_outside_the_hull_is_not_certified():
    # a bore cut short: the points only over the contacts' own length, so the axis at the end contacts
    # lies on the hull's end caps, not strictly inside: the standards' inscribed feature is not proven
    rng = np.random.default_rng(11)
    R, L = 10.0, 20.0
    from reference.datasets.contacts.line3d import pattern

    t, phi, _ = pattern(rng, L)
    pts = [[f"{ti:.5f}", f"{R * np.cos(f):.5f}", f"{R * np.sin(f):.5f}"] for ti, f in zip(t, phi)]
    for _ in range(20):
        ti, f, rho = rng.uniform(-L / 2, L / 2), rng.uniform(0, 2 * np.pi), rng.uniform(R + 0.05, R + 0.2)
        pts.append([f"{ti:.5f}", f"{rho * np.cos(f):.5f}", f"{rho * np.sin(f):.5f}"])
    with pytest.raises(CertificationError) as exc:
        inscribed(pts)
    assert "not proven inside the points' hull" in str(exc.value)


def test_an_inscribed_dataset_scores_itself_zero_and_a_moved_axis_as_a_different_answer():
    from reference.compare.core import compare_dataset
    from reference.datasets.dataset_file import DATASETS_DIR
    import json

    doc = json.loads((DATASETS_DIR / "open" / "cylinder-maximum-inscribed-average-002.json")
                     .read_text(encoding="ascii"))
    ref = doc["reference"]["parameters"]
    c = compare_dataset(doc, {"feature": "cylinder", "parameters": ref})
    assert c.criterion == "maximum_inscribed" and "zone_difference" not in c.measures
    for name, m in c.measures.items():
        assert abs(m.value) <= m.bound, name
    assert abs(c.objective_excess) <= mp.mpf(10) ** -30 and c.deviation_kind == "numerical error"
    R = mp.mpf(ref["radius"])
    moved = dict(ref, point=[str(mp.mpf(ref["point"][0]) + R * mp.mpf("1e-4"))] + ref["point"][1:])
    c = compare_dataset(doc, {"feature": "cylinder", "parameters": moved})
    assert c.objective_excess > mp.mpf(10) ** -6 and c.deviation_kind == "different answer"
