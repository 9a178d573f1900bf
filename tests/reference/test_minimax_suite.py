"""The contact-based criteria's open and stress datasets (issue 14): counts, truth, and an independent float64 check."""
from __future__ import annotations

import json
from collections import defaultdict

import numpy as np
import pytest
from mpmath import mp
from scipy.optimize import minimize

from reference.datasets.contacts import CONSTRUCTIONS
from reference.datasets.dataset_file import DATASETS_DIR, read_manifest
from reference.fitting.minimax import CONTACT_CRITERIA

ROWS = [r for r in read_manifest(DATASETS_DIR)["datasets"] if r["criterion"] in CONTACT_CRITERIA]


def _doc(row):
    return json.loads((DATASETS_DIR / row["file"]).read_text(encoding="ascii"))


def _flat(x):
    return x if isinstance(x, list) else [x]


def test_every_registered_construction_has_twelve_open_datasets_per_level():
    count = defaultdict(lambda: defaultdict(int))
    for r in ROWS:
        if r["suite"] == "open":
            count[(r["feature"], r["criterion"])][r["difficulty"]] += 1
    assert set(count) == set(CONSTRUCTIONS)
    for pair, levels in count.items():
        assert dict(levels) == {"lower": 12, "average": 12, "higher": 12}, pair


def test_each_reference_is_the_constructed_optimum_to_28_digits_within_its_bounds():
    with mp.workdps(60):
        for row in ROWS:
            doc = _doc(row)
            ref, truth = doc["reference"], doc["design"]["true_parameters"]
            assert ref["status"] == "certified" and ref["certified_digits"] >= 30, row["id"]
            assert sorted(ref["contacts"]["points"]) == sorted(doc["design"]["contacts"]), row["id"]
            # the margin: how far inside the other points are (none when every point is a contact: "0")
            assert mp.mpf(ref["contacts"]["margin"]) > 0 or len(ref["contacts"]["points"]) == doc["n_points"], row["id"]
            assert all(mp.mpf(m) >= 0 for m in ref["contacts"]["multipliers"]), row["id"]
            for k, t in truth.items():
                for a, b, bd in zip(_flat(ref["parameters"][k]), _flat(t), _flat(ref["bounds"][k])):
                    err = abs(mp.mpf(a) - mp.mpf(b))
                    assert err <= mp.mpf(bd) + abs(mp.mpf(b)) * mp.mpf(10) ** -39, (row["id"], k)
                    scale = abs(mp.mpf(b)) if k not in ("center", "point", "direction", "normal") \
                        else max(abs(mp.mpf(b)), mp.mpf(1))
                    assert err <= scale * mp.mpf(10) ** -28, (row["id"], k)


def _shifted(points, origin):
    """The points less ``origin`` (decimal strings), subtracted exactly and then rounded to float64: far from the
    origin (the stress suite, 10⁶ mm) a float64 copy of the coordinates themselves would be off by 1e-10 mm, more
    than the tolerance these searches are held to."""
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = 100
        o = [Decimal(c) for c in origin]
        return np.array([[float(Decimal(v) - oc) for v, oc in zip(p, o)] for p in points])


def _objective(criterion, x):
    def f(c):
        d = np.sqrt(((x - c) ** 2).sum(axis=1))
        return {"minimum_zone": d.max() - d.min(), "minimum_circumscribed": d.max(),
                "maximum_inscribed": -d.min()}[criterion]
    return f


@pytest.mark.parametrize("row", ROWS, ids=lambda r: r["id"])
def test_a_float64_minimax_search_from_perturbed_starts_reaches_the_reference(row):
    """An independent float64 search on the criterion's objective (the data shifted to the reference centre)."""
    doc = _doc(row)
    if row["feature"] in _AXIAL:
        return _check_axial(row, doc)
    x = _shifted(doc["points"], doc["reference"]["parameters"]["center"])
    key = "zone" if row["criterion"] == "minimum_zone" else "radius"
    ref = float(doc["reference"]["parameters"][key])
    size = float(doc["reference"]["parameters"]["radius"])
    f = _objective(row["criterion"], x)
    rng = np.random.default_rng(0)
    # a start within a small multiple of the zone (or 1 % of the radius) of the optimum
    spread = max(ref, 1e-4 * size) if key == "zone" else 0.01 * size
    for _ in range(3):
        start = rng.normal(size=x.shape[1]) * spread
        if x.shape[1] == 2:
            r = minimize(f, start, method="Nelder-Mead",
                         options={"xatol": 1e-12 * size, "fatol": 1e-14 * size, "maxiter": 40000, "maxfev": 80000})
            got = abs(r.fun)
        else:
            # in 3D Nelder–Mead stalls on the kinks: SLSQP on the smooth form, min R − r (or R) with the
            # points between the radii
            got = abs(f(_slsqp(row["criterion"], x, start, size)))
        assert got >= ref - 1e-11 * size, (row["id"], got, ref)      # nothing better than the certified optimum
        assert got <= ref + max(1e-6 * ref, 1e-10 * size), (row["id"], got, ref)


# --- the features with an axis or a normal (minimum zone; the circumscribed cylinder as the zone of a line in
# space, the inscribed one as a "bore": minus its radius): SLSQP on the smooth form of the zone ---------

_AXIAL = ("line2d", "plane", "line3d", "cylinder", "cone")


def _complement(u):
    """An orthonormal basis (rows) of the plane (or line) orthogonal to unit u."""
    return np.linalg.svd(u[None, :])[2][1:]


def _axial_zone(feature, x, a, u, psi=None):
    """The zone of the feature (axis or normal u through a) over x, by its own definition in float64."""
    u = u / np.linalg.norm(u)
    y = x - a
    z = y @ u
    if feature in ("line2d", "plane"):
        return z.max() - z.min()
    rho = np.sqrt(np.maximum((y ** 2).sum(1) - z ** 2, 0))
    if feature == "line3d":
        return 2 * rho.max()
    if feature == "bore":       # the inscribed cylinder, as a quantity to minimise: minus its radius
        return -rho.min()
    if feature == "cylinder":
        return rho.max() - rho.min()
    d = rho * np.cos(psi) - z * np.sin(psi)     # the signed normal distance to the cone through a, up to a constant
    return d.max() - d.min()


def _axial_slsqp(feature, x, a0, u0, psi0, size):
    """min (U − L) over the axis (the point moved in the plane across u0, the direction tilted) and, for a cone,
    the half-angle, with L ≤ sᵢ ≤ U (a line in space: min s with ρᵢ² ≤ s)."""
    B = _complement(u0)
    k = len(B)
    flat = feature in ("line2d", "plane")
    nb = 0 if flat else k

    def parts(v):
        a = a0 + (v[k:k + nb] @ B if nb else 0)
        u = u0 + v[:k] @ B
        u = u / np.linalg.norm(u)
        return a, u, (v[k + nb] if feature == "cone" else None)

    def signed(v):
        a, u, psi = parts(v)
        y = x - a
        z = y @ u
        if flat:
            return z
        r2 = (y ** 2).sum(1) - z ** 2
        if feature in ("line3d", "bore"):
            return r2
        rho = np.sqrt(np.maximum(r2, 0))
        return rho if feature == "cylinder" else rho * np.cos(psi) - z * np.sin(psi)

    v0 = np.zeros(k + nb + (feature == "cone"))
    if feature == "cone":
        v0[-1] = psi0
    s0 = signed(v0)
    if feature == "line3d":
        w0 = np.r_[v0, s0.max()]
        cons = [{"type": "ineq", "fun": lambda w: w[-1] - signed(w[:-1])}]
        obj = lambda w: w[-1]  # noqa: E731
    elif feature == "bore":     # max s with ρᵢ² ≥ s
        w0 = np.r_[v0, s0.min()]
        cons = [{"type": "ineq", "fun": lambda w: signed(w[:-1]) - w[-1]}]
        obj = lambda w: -w[-1]  # noqa: E731
    else:
        w0 = np.r_[v0, s0.min(), s0.max()]
        cons = [{"type": "ineq", "fun": lambda w: w[-1] - signed(w[:-2])},
                {"type": "ineq", "fun": lambda w: signed(w[:-2]) - w[-2]}]
        obj = lambda w: w[-1] - w[-2]  # noqa: E731
    # a trust region of a quarter radian of tilt and one extent of shift: the width of a point set has other,
    # far-off local minima (other faces of its hull) that an unbounded first step can jump to
    tilt, shift = (0.05, 0.05 * size) if feature == "bore" else (0.25, size)   # a bore's problem is unbounded
    bounds = [(-tilt, tilt)] * k + [(-shift, shift)] * nb + [(0.0, np.pi / 2)] * (feature == "cone") \
        + [(None, None)] * (len(w0) - len(v0))
    r = minimize(obj, w0, method="SLSQP", constraints=cons, bounds=bounds,
                 options={"ftol": 1e-16 * size, "maxiter": 2000})
    return parts(r.x[:len(v0)])


def _check_axial(row, doc):
    feature = row["feature"]
    P = doc["reference"]["parameters"]
    origin = doc["points"][0]
    x = _shifted(doc["points"], origin)
    g = x.mean(axis=0)
    x = x - g
    size = float(np.max(np.abs(x)))
    if (feature, row["criterion"]) == ("cylinder", "minimum_circumscribed"):
        # the smallest enclosing cylinder is a line in space's minimum zone: its diameter is that zone
        feature, ref = "line3d", 2 * float(P["radius"])
        pert = 0.01 * float(P["radius"])        # perturbed starts: 1 % of the radius (a diameter is no small step)
    elif (feature, row["criterion"]) == ("cylinder", "maximum_inscribed"):
        feature, ref = "bore", -float(P["radius"])
        pert = 0.01 * float(P["radius"])
    else:
        ref = float(P["zone"])
        pert = max(ref, 1e-6 * size)
    if feature == "line2d":     # the strip's normal
        u_ref = np.array([-float(P["direction"][1]), float(P["direction"][0])])
    else:
        u_ref = np.array([float(v) for v in P["direction" if "direction" in P else "normal"]])
    a_ref = _shifted([P["point"]], origin)[0] - g if "point" in P else np.zeros(len(g))
    psi = np.radians(float(P["apex_angle_deg"])) / 2 if feature == "cone" else None
    if feature == "cone":
        # the direction points toward increasing radius: ρ grows with z, so d = ρ cos ψ − z sin ψ is the offset
        assert abs(_axial_zone(feature, x, a_ref, u_ref, psi) - ref) <= 1e-9 * size, row["id"]
    else:
        assert abs(_axial_zone(feature, x, a_ref, u_ref) - ref) <= 1e-9 * size, row["id"]
    rng = np.random.default_rng(0)
    B = _complement(u_ref / np.linalg.norm(u_ref))
    for _ in range(3):
        # a start a few zones off the optimum: the axis moved by about the zone, tilted by about zone/extent
        u0 = u_ref + (rng.normal(size=len(B)) * 3 * pert / size) @ B
        u0 = u0 / np.linalg.norm(u0)
        a0 = a_ref + (rng.normal(size=len(B)) * pert @ B if feature not in ("line2d", "plane")
                      else 0)
        p0 = None if psi is None else psi * (1 + 1e-3 * rng.normal())
        assert _axial_zone(feature, x, a0, u0, p0) > ref, row["id"]        # the start is not the optimum
        a, u, p = a0, u0, p0
        got = _axial_zone(feature, x, a, u, p)
        for _ in range(8):      # re-charted about the last answer: the tilt chart is only good near its centre
            a, u, p = _axial_slsqp(feature, x, a, u, p, size)
            # SLSQP's first step can jump off a kinked objective and come back later: the best iterate counts
            # (a bore's only while its axis stays inside the points' hull between the contacts, as required)
            if feature != "bore" or _axis_in_hull(x, a, u, doc["reference"]["contacts"]["points"]):
                got = min(got, _axial_zone(feature, x, a, u, p))
        assert got >= ref - 1e-11 * size, (row["id"], got, ref)      # nothing better than the certified optimum
        assert got <= ref + max(1e-6 * abs(ref), 1e-10 * size), (row["id"], got, ref)


def _axis_in_hull(x, a, u, contacts):
    from scipy.spatial import Delaunay

    u = u / np.linalg.norm(u)
    t = (x[contacts] - a) @ u
    return bool(np.all(Delaunay(x).find_simplex(np.array([a + t.min() * u, a + t.max() * u])) >= 0))


def _slsqp(criterion, x, c0, size):
    zone = criterion == "minimum_zone"

    def dist(v):
        return np.sqrt(((x - v[:3]) ** 2).sum(1))
    if criterion == "maximum_inscribed":
        # max r with every point at least r away and the centre inside the hull
        from scipy.spatial import ConvexHull
        eq = ConvexHull(x).equations
        cons = [{"type": "ineq", "fun": lambda v: dist(v) - v[3]},
                {"type": "ineq", "fun": lambda v: -(eq[:, :3] @ v[:3] + eq[:, 3])}]
        r = minimize(lambda v: -v[3], np.r_[c0, dist(np.r_[c0, 0.0]).min()], method="SLSQP", constraints=cons,
                     options={"ftol": 1e-15 * size, "maxiter": 1000})
        return r.x[:3]
    cons = [{"type": "ineq", "fun": lambda v: v[3] - dist(v)}]
    if zone:
        cons.append({"type": "ineq", "fun": lambda v: dist(v) - v[4]})
    d0 = dist(np.r_[c0, 0.0])
    v0 = np.r_[c0, d0.max(), d0.min()] if zone else np.r_[c0, d0.max()]
    r = minimize(lambda v: v[3] - v[4] if zone else v[3], v0, method="SLSQP", constraints=cons,
                 options={"ftol": 1e-15 * size, "maxiter": 1000})
    return r.x[:3]


def test_each_reference_scored_against_itself_has_every_measure_and_the_zone_difference_zero():
    from reference.compare.core import compare_dataset

    for row in ROWS:
        doc = _doc(row)
        c = compare_dataset(doc, {"feature": doc["feature"], "parameters": doc["reference"]["parameters"]})
        assert c.criterion == row["criterion"]
        assert ("zone_difference" in c.measures) == (row["criterion"] == "minimum_zone"), row["id"]
        for name, m in c.measures.items():
            assert abs(m.value) <= m.bound, (row["id"], name)
        assert abs(c.objective_excess) <= mp.mpf(10) ** -30, row["id"]
        assert c.deviation_kind == "numerical error", row["id"]


# --- the stress suite: the same constructions, moved 10⁴–10⁶ from the origin ---------------------------------

STRESS = [r for r in ROWS if r["suite"] == "stress"]


def test_every_registered_construction_but_those_left_out_has_a_stress_dataset_at_each_distance():
    from reference.datasets.contacts.suite import STRESS_LEFT_OUT
    from reference.datasets.suites import STRESS_POSITIONS

    count = defaultdict(list)
    for r in STRESS:
        doc = _doc(r)
        far = float(np.min(np.linalg.norm(np.array([[float(v) for v in p] for p in doc["points"]]), axis=1)))
        count[(r["feature"], r["criterion"])].append(far)
    assert set(count) == set(CONSTRUCTIONS) - set(STRESS_LEFT_OUT)
    for pair, dists in count.items():
        # each within the construction's own extent (a few thousand mm at most) of its stated distance
        assert len(dists) == len(STRESS_POSITIONS), pair
        assert all(abs(d - p) < 0.5 * p for d, p in zip(sorted(dists), STRESS_POSITIONS)), (pair, dists)


@pytest.mark.parametrize("row", [r for r in STRESS if r["id"].endswith("-003")], ids=lambda r: r["id"])
def test_a_stress_dataset_is_its_construction_moved_exactly(row):
    """The points less the design's offset are the construction's, digit for digit; the truth's positions moved by
    the offset and nothing else; the certified contacts the constructed ones."""
    from decimal import Decimal, localcontext

    from reference.datasets.contacts.suite import ContactDesign

    doc = _doc(row)
    design = ContactDesign.from_dict(doc["design"])
    assert len(design.offset) == len(doc["points"][0])
    con = CONSTRUCTIONS[(design.feature, design.criterion)](np.random.default_rng(design.seed), design.level,
                                                            design.n_points, design.decimals)
    with localcontext() as ctx:
        ctx.prec = 400                  # exact: no difference here has more than a hundred digits
        back = [[Decimal(x) - Decimal(o) for x, o in zip(p, design.offset)] for p in doc["points"]]
        assert back == [[Decimal(x) for x in p] for p in con.points]
        for k, v in con.truth.items():
            moved = doc["design"]["true_parameters"][k]
            if k in ("center", "point"):
                assert [Decimal(a) - Decimal(o) for a, o in zip(moved, design.offset)] == [Decimal(a) for a in v], k
            else:
                assert moved == v, k
    assert sorted(doc["reference"]["contacts"]["points"]) == list(con.contacts)
