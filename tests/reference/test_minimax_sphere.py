"""Contact-based spheres (issue 14): minimum zone, minimum circumscribed and maximum inscribed.

Constructed cases with the exact optimum known (reference.datasets.contacts.sphere),
an independent float64 search from perturbed starts, an exact rigid motion, and
degenerate data.
"""
from __future__ import annotations

from decimal import Decimal

import numpy as np
import pytest
from mpmath import mp
from scipy.optimize import minimize

from reference.datasets.contacts.sphere import CONSTRUCTIONS
from reference.errors import DegenerateDataError, UnknownFeatureError
from reference.fitting.fit import fit
from reference.geometry import CRITERIA

CASES = [(c, level, k) for c in CONSTRUCTIONS for level in ("lower", "average", "higher") for k in range(2)]


def _build(criterion, level, k):
    rng = np.random.default_rng([15, k, ("lower", "average", "higher").index(level), len(criterion)])
    return CONSTRUCTIONS[criterion](rng, level, int(rng.integers(8, 40)), 6)


def _flat(v):
    return v if isinstance(v, list) else [v]


@pytest.mark.parametrize("criterion,level,k", CASES)
def test_the_solver_finds_the_constructed_sphere_to_28_digits_within_its_bounds(criterion, level, k):
    con = _build(criterion, level, k)
    res = fit("sphere", [list(p) for p in con.points], criterion=criterion, digits=28)
    assert res.status == "certified" and res.certified_digits >= 28
    assert sorted(res.contact["points"]) == sorted(con.contacts)
    assert res.optimality == ("global" if criterion == "minimum_circumscribed" else "local")
    if criterion == "maximum_inscribed":
        assert "a strict local maximum" in res.contact["certificate"] and mp.mpf(res.contact["margin"]) > 0
    with mp.workdps(60):
        for name, truth in con.truth.items():
            for t, g, b in zip(_flat(truth), _flat(res.parameters[name]), _flat(res.bounds[name])):
                t, g, b = mp.mpf(t), mp.mpf(g), mp.mpf(b)
                assert abs(g - t) <= b + abs(t) * mp.mpf(10) ** -39
                scale = max(abs(t), mp.mpf(1)) if name == "center" else abs(t)
                assert abs(g - t) <= scale * mp.mpf(10) ** -28


@pytest.mark.parametrize("criterion", list(CONSTRUCTIONS))
def test_an_slsqp_search_from_perturbed_starts_reaches_the_constructed_sphere(criterion):
    for k in range(2):
        con = _build(criterion, "average", k)
        c_ref = np.array([float(v) for v in con.truth["center"]])
        x = np.array([[float(v) for v in p] for p in con.points]) - c_ref
        key = "zone" if criterion == "minimum_zone" else "radius"
        ref, size = float(con.truth[key]), float(con.truth["radius"])

        # SLSQP on the smooth constrained form: min R − r (or R) with r ≤ |p − c| ≤ R for every point
        def dist(v):
            return np.sqrt(((x - v[:3]) ** 2).sum(1))
        zone = criterion == "minimum_zone"
        inscribed = criterion == "maximum_inscribed"
        if inscribed:
            # max r with |p − c| ≥ r for every point and c inside the hull (scipy's facet equations)
            from scipy.spatial import ConvexHull
            eq = ConvexHull(x).equations
            cons = [{"type": "ineq", "fun": lambda v: dist(v) - v[3]},
                    {"type": "ineq", "fun": lambda v: -(eq[:, :3] @ v[:3] + eq[:, 3])}]
        else:
            cons = [{"type": "ineq", "fun": lambda v: v[3] - dist(v)}]
        if zone:
            cons.append({"type": "ineq", "fun": lambda v: dist(v) - v[4]})
        rng = np.random.default_rng(k)
        for _ in range(3):
            c0 = rng.normal(size=3) * 0.01 * size
            d0 = dist(np.r_[c0, 0.0])
            v0 = np.r_[c0, d0.max(), d0.min()] if zone else np.r_[c0, d0.min() if inscribed else d0.max()]
            r = minimize(lambda v: v[3] - v[4] if zone else (-v[3] if inscribed else v[3]), v0, method="SLSQP",
                         constraints=cons, options={"ftol": 1e-15 * size, "maxiter": 1000})
            d = dist(r.x)
            got = d.max() - d.min() if zone else (d.min() if inscribed else d.max())   # its true objective
            if inscribed:
                assert np.all(eq[:, :3] @ r.x[:3] + eq[:, 3] <= 1e-9 * size)
                assert got <= ref + 1e-11 * size
                assert got >= ref - max(1e-6 * ref, 1e-9 * size), (got, ref)
            else:
                assert got >= ref - 1e-11 * size
                assert got <= ref + max(1e-6 * ref, 1e-9 * size), (got, ref)


def test_an_exact_rigid_motion_keeps_the_zone():
    con = _build("minimum_zone", "lower", 0)
    # an orthogonal matrix with decimal entries: the motion is exact on decimal points
    Rm = [[Decimal("0.36"), Decimal("0.48"), Decimal("-0.8")], [Decimal("-0.8"), Decimal("0.6"), Decimal(0)],
          [Decimal("0.48"), Decimal("0.64"), Decimal("0.6")]]
    moved = [[str(sum(Rm[i][j] * Decimal(p[j]) for j in range(3)) + Decimal("3.5")) for i in range(3)]
             for p in con.points]
    r0 = fit("sphere", [list(p) for p in con.points], criterion="minimum_zone")
    r1 = fit("sphere", moved, criterion="minimum_zone")
    assert sorted(r0.contact["points"]) == sorted(r1.contact["points"])
    with mp.workdps(60):
        for key in ("zone", "radius"):
            assert abs(mp.mpf(r0.parameters[key]) - mp.mpf(r1.parameters[key])) <= \
                mp.mpf(r0.bounds[key]) + mp.mpf(r1.bounds[key])


def test_coplanar_points_are_refused_for_every_contact_criterion():
    pts = [["0", "0", "1"], ["1", "0", "1"], ["0", "1", "1"], ["1", "1", "1"], ["2", "3", "1"], ["5", "1", "1"]]
    assert "maximum_inscribed" in CRITERIA["sphere"]
    for criterion in ("minimum_zone", "maximum_inscribed"):
        with pytest.raises(DegenerateDataError, match="coplanar"):
            fit("sphere", pts, criterion=criterion)


def test_an_exact_rigid_motion_keeps_the_inscribed_sphere():
    con = _build("maximum_inscribed", "average", 1)
    Rm = [[Decimal("0.36"), Decimal("0.48"), Decimal("-0.8")], [Decimal("-0.8"), Decimal("0.6"), Decimal(0)],
          [Decimal("0.48"), Decimal("0.64"), Decimal("0.6")]]
    moved = [[str(sum(Rm[i][j] * Decimal(p[j]) for j in range(3)) - Decimal("7.25")) for i in range(3)]
             for p in con.points]
    r0 = fit("sphere", [list(p) for p in con.points], criterion="maximum_inscribed")
    r1 = fit("sphere", moved, criterion="maximum_inscribed")
    assert sorted(r0.contact["points"]) == sorted(r1.contact["points"]) == sorted(con.contacts)
    with mp.workdps(60):
        assert abs(mp.mpf(r0.parameters["radius"]) - mp.mpf(r1.parameters["radius"])) <= \
            mp.mpf(r0.bounds["radius"]) + mp.mpf(r1.bounds["radius"])


def test_an_inscribed_sphere_centred_on_the_hull_boundary_is_refused_not_misreported():
    """A thin cap: the largest empty sphere centred in the hull sits on its flat face, which is not certified."""
    from reference.errors import CertificationError
    from reference.fitting.minimax.sphere import maximum_inscribed

    rng = np.random.default_rng(4)
    th, ph = rng.uniform(0, 0.5, 40), rng.uniform(0, 2 * np.pi, 40)
    x = 10 * np.c_[np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)]
    pts = [[f"{v:.5f}" for v in p] for p in x]
    with pytest.raises(CertificationError, match="on the hull's boundary"):
        maximum_inscribed(pts)
    res = fit("sphere", pts, criterion="maximum_inscribed")
    assert res.status == "uncertified" and res.parameters == {}
    # the message says what failed (the centre's place), not the least-squares wording about an enclosure
    assert res.message.startswith("the maximum_inscribed sphere could not be certified: the largest empty sphere "
                                  "has its centre on the hull's boundary")
    assert "enclosure" not in res.message
