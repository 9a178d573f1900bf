"""Contact-based circles (issue 14): minimum zone, minimum circumscribed, maximum inscribed.

Constructed cases whose exact optimum is known from the construction
(reference.datasets.contacts.circle2d), an independent float64 minimax solver
from perturbed starts, rigid-motion invariance with an exact rotation, and the
degenerate cases.
"""
from __future__ import annotations

import numpy as np
import pytest
from mpmath import mp
from scipy.optimize import minimize

from reference.datasets.contacts.circle2d import CONSTRUCTIONS
from reference.errors import DegenerateDataError, InputError, UnknownFeatureError
from reference.fitting.fit import fit
from reference.fitting.minimax import SOLVERS
from reference.geometry import CRITERIA

CASES = [(c, level, k) for c in CONSTRUCTIONS for level in ("lower", "average", "higher") for k in range(2)]


def _build(criterion, level, k):
    rng = np.random.default_rng([14, k, ("lower", "average", "higher").index(level), len(criterion)])
    return CONSTRUCTIONS[criterion](rng, level, int(rng.integers(8, 60)), 6)


def _values(v):
    return v if isinstance(v, list) else [v]


@pytest.mark.parametrize("criterion,level,k", CASES)
def test_the_solver_finds_the_constructed_optimum_to_28_digits_within_its_bounds(criterion, level, k):
    con = _build(criterion, level, k)
    res = fit("circle2d", [list(p) for p in con.points], criterion=criterion, digits=28)
    assert res.status == "certified" and res.certified_digits >= 28
    assert sorted(res.contact["points"]) == sorted(con.contacts)
    # every constructed case is certified global (the minimum-zone circle by tests/reference/test_minimax_annulus2d.py's
    # module, reference/fitting/minimax/_annulus2d.py)
    assert res.optimality == "global"
    assert set(res.parameters) == set(con.truth)
    with mp.workdps(60):
        for name, truth in con.truth.items():
            for t, g, b in zip(_values(truth), _values(res.parameters[name]), _values(res.bounds[name])):
                t, g, b = mp.mpf(t), mp.mpf(g), mp.mpf(b)
                # the truth is written to 40 significant digits
                assert abs(g - t) <= b + abs(t) * mp.mpf(10) ** -39
                scale = max(abs(t), mp.mpf(1e-300)) if name != "center" else max(abs(t), mp.mpf(1))
                assert abs(g - t) <= scale * mp.mpf(10) ** -28


def _float_objective(criterion, x):
    def f(c):
        d = np.hypot(x[:, 0] - c[0], x[:, 1] - c[1])
        if criterion == "minimum_zone":
            return d.max() - d.min()
        if criterion == "minimum_circumscribed":
            return d.max()
        return -d.min()
    return f


@pytest.mark.parametrize("criterion", ["minimum_zone", "minimum_circumscribed", "maximum_inscribed"])
def test_an_independent_float64_minimax_search_from_perturbed_starts_reaches_the_same_optimum(criterion):
    for k in range(3):
        con = _build(criterion, "average", k)
        x = np.array([[float(v) for v in p] for p in con.points])
        ref_c = np.array([float(v) for v in con.truth["center"]])
        key = "zone" if criterion == "minimum_zone" else "radius"
        ref = float(con.truth[key])
        f = _float_objective(criterion, x)
        rng = np.random.default_rng(k)
        scale = float(con.truth["radius"])
        for _ in range(5):
            start = ref_c + rng.normal(size=2) * 0.02 * scale
            r = minimize(f, start, method="Nelder-Mead",
                         options={"xatol": 1e-13 * scale, "fatol": 1e-15 * scale, "maxiter": 20000, "maxfev": 40000})
            got = abs(r.fun)
            # a derivative-free search never beats the certified optimum, and reaches it closely
            assert got >= ref * (1 - 1e-12) - 1e-12 * scale
            assert got <= ref + 1e-6 * scale
            assert np.linalg.norm(r.x - ref_c) <= 1e-3 * scale


@pytest.mark.parametrize("criterion", ["minimum_zone", "minimum_circumscribed", "maximum_inscribed"])
def test_an_exact_rigid_motion_moves_the_centre_and_keeps_the_radius_and_zone(criterion):
    from decimal import Decimal

    con = _build(criterion, "lower", 0)
    pts = [[Decimal(a), Decimal(b)] for a, b in con.points]
    # the rotation (0.6, −0.8; 0.8, 0.6) and a shift are exact on decimals
    moved = [[str(Decimal("0.6") * a - Decimal("0.8") * b + Decimal("12.5")),
              str(Decimal("0.8") * a + Decimal("0.6") * b - Decimal("7.25"))] for a, b in pts]
    r0 = fit("circle2d", [list(p) for p in con.points], criterion=criterion)
    r1 = fit("circle2d", moved, criterion=criterion)
    assert sorted(r0.contact["points"]) == sorted(r1.contact["points"])
    with mp.workdps(60):
        for key in ("radius", "zone"):
            if key in r0.parameters:
                assert abs(mp.mpf(r0.parameters[key]) - mp.mpf(r1.parameters[key])) <= \
                    mp.mpf(r0.bounds[key]) + mp.mpf(r1.bounds[key])
        cx, cy = (mp.mpf(v) for v in r0.parameters["center"])
        want = [mp.mpf("0.6") * cx - mp.mpf("0.8") * cy + mp.mpf("12.5"),
                mp.mpf("0.8") * cx + mp.mpf("0.6") * cy - mp.mpf("7.25")]
        for w, g, b in zip(want, r1.parameters["center"], r1.bounds["center"]):
            assert abs(mp.mpf(g) - w) <= mp.mpf(b) + 2 * max(mp.mpf(x) for x in r0.bounds["center"])


def test_points_on_one_circle_have_zone_zero_with_a_global_certificate():
    pts = [["5", "0"], ["0", "5"], ["-5", "0"], ["0", "-5"], ["3", "4"], ["-4", "3"]]
    res = fit("circle2d", pts, criterion="minimum_zone")
    assert res.status == "certified" and res.optimality == "global"
    assert res.parameters["zone"] == "0" and mp.mpf(res.parameters["radius"]) == 5


def test_tied_contacts_are_reported_with_the_certifying_subset():
    # the square's four corners all lie on the circumscribed circle; points inside
    pts = [["1", "1"], ["-1", "1"], ["-1", "-1"], ["1", "-1"], ["0.3", "0.2"], ["-0.5", "0.1"]]
    res = fit("circle2d", pts, criterion="minimum_circumscribed")
    assert res.status == "certified" and res.optimality == "global"
    assert sorted(res.contact["points"]) == [0, 1, 2, 3]
    assert any("multiplier 0" in w for w in res.warnings)
    assert [mp.mpf(v) for v in res.parameters["center"]] == [0, 0]
    with mp.workdps(50):
        assert abs(mp.mpf(res.parameters["radius"]) - mp.sqrt(2)) <= mp.mpf(res.bounds["radius"])


def test_collinear_points_are_refused_in_one_sentence_where_no_circle_is_defined():
    pts = [["0", "0"], ["1", "1"], ["2", "2"], ["3", "3"], ["5", "5"]]
    for criterion in ("minimum_zone", "maximum_inscribed"):
        with pytest.raises(DegenerateDataError, match="collinear"):
            SOLVERS[("circle2d", criterion)](pts)
    # the circumscribed circle of collinear points is their extremes' diametral circle
    res = fit("circle2d", pts, criterion="minimum_circumscribed")
    assert res.status == "certified" and res.optimality == "global"
    assert [mp.mpf(v) for v in res.parameters["center"]] == [mp.mpf("2.5"), mp.mpf("2.5")]
    assert sorted(res.contact["points"]) == [0, 4]


def test_the_criteria_are_listed_and_bad_requests_get_one_sentence():
    assert {"minimum_zone", "minimum_circumscribed", "maximum_inscribed"} <= set(CRITERIA["circle2d"])
    with pytest.raises(InputError, match="at least 4 points"):
        fit("circle2d", [["0", "0"], ["1", "0"], ["0", "1"]], criterion="minimum_zone")
    with pytest.raises(InputError, match="3 coordinates; a circle needs 2"):
        fit("circle2d", [["0", "0", "1"]] * 5, criterion="minimum_circumscribed")
    with pytest.raises(InputError, match="known radius"):
        fit("circle2d", [["0", "1"], ["1", "0"], ["0", "-1"], ["-1", "0"]], criterion="minimum_zone", radius="1")
    with pytest.raises(UnknownFeatureError, match="available"):
        fit("torus", [["0", "0", "0"]] * 9, criterion="minimum_zone")


def test_the_json_document_says_optimality_and_contacts():
    con = _build("minimum_zone", "lower", 1)
    doc = fit("circle2d", [list(p) for p in con.points], criterion="minimum_zone").to_dict()
    assert doc["optimality"] == "global" and "boxes of centres" in doc["contacts"]["certificate"]
    assert sorted(doc["contacts"]["points"]) == sorted(con.contacts)
    assert len(doc["contacts"]["multipliers"]) == 4 and all(mp.mpf(m) > 0 for m in doc["contacts"]["multipliers"])
    assert mp.mpf(doc["contacts"]["margin"]) > 0
    assert "zone" in doc["parameters"] and doc["covariance"]["matrix"] == []
    # the least-squares document is unchanged: no such keys
    assert "optimality" not in fit("circle2d", [list(p) for p in con.points]).to_dict()


def test_on_a_short_arc_the_inscribed_circle_is_centred_on_the_hull_and_a_constrained_search_agrees():
    """A 90° arc: the largest empty circle with its centre in the hull sits on the chord (a hull edge)."""
    from scipy.optimize import minimize as _min
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(11)
    t = np.sort(rng.uniform(0, np.pi / 2, 40))
    r = 10 + rng.uniform(-0.05, 0.05, 40)
    pts = [[f"{ri * np.cos(ti):.5f}", f"{ri * np.sin(ti):.5f}"] for ri, ti in zip(r, t)]
    res = fit("circle2d", pts, criterion="maximum_inscribed")
    assert res.status == "certified" and res.optimality == "global"
    assert "hull edge" in res.contact["certificate"]
    x = np.array([[float(v) for v in p] for p in pts])
    eq = ConvexHull(x).equations
    best = 0.0
    for _ in range(20):
        start = x[rng.integers(len(x))] * 0.9 + x.mean(0) * 0.1
        cons = [{"type": "ineq", "fun": lambda c: -(eq[:, :2] @ c + eq[:, 2])}]
        got = _min(lambda c: -np.min(np.hypot(*(x - c).T)), start, method="SLSQP", constraints=cons,
                   options={"ftol": 1e-14, "maxiter": 500})
        if got.success and np.all(eq[:, :2] @ got.x + eq[:, 2] <= 1e-9):
            best = max(best, -got.fun)
    rad = float(res.parameters["radius"])
    assert best <= rad * (1 + 1e-9) and best >= rad * (1 - 1e-6)


def test_a_regular_octagon_on_two_circles_has_eight_contacts_and_a_certifying_four():
    # alternately on radius 10 and 9.9 (the points at 45° are exact on decimals: 0.7071… is not, so use a
    # rational octagon: the directions (±1, 0), (0, ±1) outside and (±0.6, ±0.8) inside)
    outer = [["10", "0"], ["0", "10"], ["-10", "0"], ["0", "-10"]]
    inner = [["5.94", "7.92"], ["-5.94", "7.92"], ["-5.94", "-7.92"], ["5.94", "-7.92"]]
    res = fit("circle2d", outer + inner, criterion="minimum_zone")
    assert res.status == "certified"
    assert [mp.mpf(v) for v in res.parameters["center"]] == [0, 0]
    assert mp.mpf(res.parameters["zone"]) == mp.mpf("0.1")
    assert sorted(res.contact["points"]) == list(range(8))
    assert sum(1 for m in res.contact["multipliers"] if mp.mpf(m) > 0) == 4
    assert any("multiplier 0" in w for w in res.warnings)


def test_duplicated_contact_points_are_handled():
    pts = [["1", "0"], ["1", "0"], ["0", "1"], ["-1", "0"], ["0", "-1"], ["0", "-1"], ["0.2", "0.1"]]
    for criterion in ("minimum_zone", "minimum_circumscribed", "maximum_inscribed"):
        res = fit("circle2d", pts, criterion=criterion)
        assert res.status == "certified", criterion
    res = fit("circle2d", pts, criterion="minimum_circumscribed")
    assert [mp.mpf(v) for v in res.parameters["center"]] == [0, 0] and mp.mpf(res.parameters["radius"]) == 1


# ---------------------------------------------------------------- the global certificate of the inscribed circle

def _exact_brute_force_inscribed(pts):
    """The largest empty circle centred in the hull, by every candidate: all triples' circumcentres inside
    the hull and every crossing of a pair's bisector with a hull edge, compared exactly."""
    from itertools import combinations

    from flint import fmpq
    from scipy.spatial import ConvexHull

    from reference.fitting.minimax.exact import circumcentre, read_points, sq_dist

    Q = read_points(pts, 2, 3, "circle").q
    hull = ConvexHull(np.array([[float(v) for v in p] for p in pts])).vertices.tolist()   # counter-clockwise
    H = [(Q[hull[k]], Q[hull[(k + 1) % len(hull)]]) for k in range(len(hull))]

    def inside(c):
        return all((B[0] - A[0]) * (c[1] - A[1]) - (B[1] - A[1]) * (c[0] - A[0]) >= 0 for A, B in H)

    def empty(c, r2):
        return all(sq_dist(p, c) >= r2 for p in Q)

    best = fmpq(0)
    for tri in combinations(range(len(Q)), 3):
        c = circumcentre([Q[i] for i in tri])
        if c is not None and len(c) == 2 and inside(c):
            r2 = sq_dist(Q[tri[0]], c)
            if r2 > best and empty(c, r2):
                best = r2
    for i, j in combinations(range(len(Q)), 2):
        P, R = Q[i], Q[j]
        for A, B in H:
            e = (B[0] - A[0], B[1] - A[1])
            # A + t e equidistant from P and R: 2 (R − P)·(A + t e) = |R|² − |P|²
            den = 2 * ((R[0] - P[0]) * e[0] + (R[1] - P[1]) * e[1])
            if den == 0:
                continue
            t = ((R[0] ** 2 + R[1] ** 2 - P[0] ** 2 - P[1] ** 2)
                 - 2 * ((R[0] - P[0]) * A[0] + (R[1] - P[1]) * A[1])) / den
            if 0 <= t <= 1:
                c = [A[0] + t * e[0], A[1] + t * e[1]]
                r2 = sq_dist(P, c)
                if r2 > best and empty(c, r2):
                    best = r2
    return best


@pytest.mark.parametrize("seed", range(8))
def test_the_global_inscribed_circle_agrees_with_an_exact_brute_force_over_every_candidate(seed):
    rng = np.random.default_rng([14, 2, seed])
    n = int(rng.integers(4, 16))
    if seed % 2:
        t = rng.uniform(0, 1.5, n)                      # a partial arc: the optimum tends to sit on the hull
        x = np.c_[np.cos(t), np.sin(t)] * rng.uniform(0.95, 1.05, (n, 1))
    else:
        x = rng.uniform(-1, 1, (n, 2))
    pts = [[f"{v:.3f}" for v in p] for p in x]
    res = fit("circle2d", pts, criterion="maximum_inscribed", digits=30)
    assert res.status == "certified" and res.optimality == "global"
    assert "global: the Delaunay triangulation was verified exactly" in res.contact["certificate"]
    best = _exact_brute_force_inscribed(pts)
    with mp.workdps(60):
        truth = mp.sqrt(mp.mpf(int(best.p)) / int(best.q))
        assert abs(mp.mpf(res.parameters["radius"]) - truth) <= mp.mpf(res.bounds["radius"])
        assert abs(mp.mpf(res.parameters["radius"]) - truth) <= truth * mp.mpf(10) ** -29


def test_a_cocircular_grid_is_verified_delaunay_despite_its_ties():
    pts = [[str(i), str(j)] for i in range(5) for j in range(4)]
    res = fit("circle2d", pts, criterion="maximum_inscribed")
    assert res.optimality == "global"
    with mp.workdps(60):                                                # a unit square's half diagonal
        assert abs(mp.mpf(res.parameters["radius"]) - mp.sqrt(mp.mpf("0.5"))) <= mp.mpf(res.bounds["radius"])


def _kite():
    # the diagonal 0–2 of this quadrilateral is not Delaunay: 3 lies inside the circle through 0, 1, 2
    return [["0", "0"], ["4", "0"], ["4.2", "3"], ["0.5", "1"]]


def test_the_exact_verification_rejects_a_triangulation_that_is_not_delaunay():
    from types import SimpleNamespace

    from scipy.spatial import Delaunay

    from reference.fitting.minimax._delaunay2d import global_bound, verified_delaunay
    from reference.fitting.minimax.exact import read_points

    pts = read_points(_kite(), 2, 3, "circle")
    good = verified_delaunay(pts.q, Delaunay(pts.x))
    assert not isinstance(good, str)
    bad = SimpleNamespace(simplices=np.array([[0, 1, 2], [0, 2, 3]]))
    assert verified_delaunay(pts.q, bad) == "an interior edge is not locally Delaunay (exact in-circle test)"
    overlapping = SimpleNamespace(simplices=np.array([[0, 1, 2], [0, 2, 3], [1, 2, 3]]))
    assert isinstance(verified_delaunay(pts.q, overlapping), str)
    # a radius below the true optimum cannot be proven global
    from flint import fmpq
    assert global_bound(pts.q, good, fmpq(1, 100)) is not None


def _flip_one_edge(x, tri):
    """The triangulation with one interior edge of a convex quadrilateral flipped (no longer Delaunay)."""
    from types import SimpleNamespace

    S = tri.simplices
    for t in range(len(S)):
        for j in range(3):
            u = tri.neighbors[t, j]
            if u < 0:
                continue
            c = S[t, j]
            a, b = [v for k, v in enumerate(S[t]) if k != j]
            d = [v for v in S[u] if v not in (a, b)][0]
            def o(p, q, r):
                return (x[q, 0] - x[p, 0]) * (x[r, 1] - x[p, 1]) - (x[q, 1] - x[p, 1]) * (x[r, 0] - x[p, 0])
            if o(c, d, a) * o(c, d, b) < 0:                # c–d crosses a–b: the quadrilateral is convex
                rest = [row for k, row in enumerate(S.tolist()) if k not in (t, u)]
                return SimpleNamespace(simplices=np.array(rest + [[c, d, a], [c, d, b]]))
    raise AssertionError("no flippable edge")


def test_when_the_verification_fails_the_inscribed_circle_falls_back_to_local_with_a_warning(monkeypatch):
    from reference.fitting.minimax import circle2d

    rng = np.random.default_rng(7)
    pts = [[f"{v:.3f}" for v in p] for p in rng.uniform(-1, 1, (25, 2))]
    honest = circle2d.maximum_inscribed(pts)
    assert honest.optimality == "global"
    real = circle2d.verified_delaunay
    monkeypatch.setattr(circle2d, "verified_delaunay", lambda q, tri: real(q, _flip_one_edge(tri.points, tri)))
    res = circle2d.maximum_inscribed(pts)
    assert res.optimality == "local"
    assert any("the global certificate failed (an interior edge is not locally Delaunay" in w
               for w in res.warnings)
    assert "a strict local maximum" in res.certificate
    assert res.parameters == honest.parameters


def test_over_the_exact_work_budget_the_inscribed_circle_falls_back_to_local(monkeypatch):
    from reference.fitting.minimax import _delaunay2d, circle2d

    rng = np.random.default_rng(9)
    t = rng.uniform(0, 1.2, 30)                 # an arc: thin triangles with circumcircles larger than the optimum
    pts = [[f"{10 * np.cos(a):.4f}", f"{10 * np.sin(a):.4f}"] for a in t]
    assert circle2d.maximum_inscribed(pts).optimality == "global"
    monkeypatch.setattr(_delaunay2d, "CLIP_BUDGET", 0)
    res = circle2d.maximum_inscribed(pts)
    assert res.optimality == "local"
    assert any("exceeds the budget" in w for w in res.warnings)
