"""Cylinders by the contact-based criteria: minimum zone, minimum circumscribed, maximum inscribed.

``minimum_circumscribed`` (a shaft's size: :func:`solve_minimum_circumscribed`)
and ``maximum_inscribed`` (a bore's: :func:`solve_maximum_inscribed`) are at
the end of this module; the minimum zone first.

Minimum-zone cylinder (cylindricity): two coaxial cylinders, the thinnest shell holding every point.

ISO 12180 cylindricity: minimise U − L over axes (a, u) and radii L ≤ U with
L ≤ dᵢ ≤ U for every point's distance dᵢ to the axis.  The axis is charted as
in :mod:`reference.fitting.minimax.line3d` (four parameters around a float64
candidate); dᵢ = ‖w × u‖/‖u‖ with w = pᵢ − a; the bounds b = (L, U); an outer
contact has dᵢ − U = 0, an inner one L − dᵢ = 0 (see
:mod:`reference.fitting.minimax._contact` for the certificate).  Generically six
contacts, outer and inner interlaced, pin the optimum.  The published
``radius`` is the mean (L + U)/2, ``zone`` = U − L.

The optimum is *local*: starts from the least-squares cylinder
(:func:`reference.fitting.fit.fit`), rotations of its axis, and the data's
principal axes; SLSQP on the epigraph form from each, the best kept; then the
contact exchange and the certificate.  Cylinder geometry as in
seed 002 (Eberly) §7.1.
"""
from __future__ import annotations


import numpy as np
from flint import arb, fmpq
from scipy.optimize import minimize

from reference.errors import CertificationError, DegenerateDataError, FitrefError, InputError
from reference.fitting.minimax import _contact, _flat
from reference.fitting.minimax.common import ContactSolution
from reference.fitting.minimax.line3d import _complement, _constraint_jacobian, _line_of, certified_enclosing, \
    chart_of
from reference.fitting.minimax.line3d import residual_in as squared_residual_in

__all__ = ["SOLVERS", "solve_minimum_zone", "solve_minimum_circumscribed", "solve_maximum_inscribed",
           "axis_in_hull"]

N_Q = 4


def residual_in(chart):
    a0, u0, e1, e2 = chart

    def r(q, p):
        a = [a0[k] + q[0] * e1[k] + q[1] * e2[k] for k in range(3)]
        u = [u0[k] + q[2] * e1[k] + q[3] * e2[k] for k in range(3)]
        w = [(a[k] * -1) + p[k] for k in range(3)]
        c = [w[1] * u[2] - w[2] * u[1], w[2] * u[0] - w[0] * u[2], w[0] * u[1] - w[1] * u[0]]
        uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
        return _contact.sqrt((c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) / uu)

    return r


def problem_in(chart) -> _contact.Problem:
    # b = (L, U); minimise U − L; outer: d − U ≤ 0; inner: L − d ≤ 0
    return _contact.Problem(residual_in(chart), N_Q, (-1.0, 1.0), {"outer": (1, (0.0, -1.0)),
                                                                   "inner": (-1, (1.0, 0.0))})


def _slsqp(Y, a, u, rounds: int = 3):
    cols = (Y[:, 0], Y[:, 1], Y[:, 2])
    best = None
    for _ in range(rounds):
        chart = chart_of(a, u)
        r = residual_in(chart)
        d0 = r([0.0] * 4, cols)
        jd2 = _constraint_jacobian(chart, Y)      # rows: −∂(d²)/∂q, then 1

        def cons(x):
            d = r(x[:4], cols)
            return np.concatenate([x[5] - d, d - x[4]])

        def cons_jac(x):
            d = np.maximum(r(x[:4], cols), 1e-300)
            g = jd2(np.r_[x[:4], 0.0])[:, :4] / (2 * d[:, None])     # −∂d/∂q
            m = len(d)
            top = np.hstack([g, np.zeros((m, 1)), np.ones((m, 1))])
            bot = np.hstack([-g, -np.ones((m, 1)), np.zeros((m, 1))])
            return np.vstack([top, bot])

        res = minimize(lambda x: x[5] - x[4], np.r_[0, 0, 0, 0, d0.min(), d0.max()], method="SLSQP",
                       jac=lambda x: np.r_[0, 0, 0, 0, -1.0, 1.0],
                       constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                       options={"maxiter": 300, "ftol": 1e-16})
        q = res.x[:4]
        d = r(q, cols)
        zone = float(d.max() - d.min())
        a, u = _line_of(chart, q)
        if best is not None and zone >= best[0] * (1 - 1e-15):
            break
        best = (zone, a, u / np.linalg.norm(u), float(d.min()), float(d.max()))
    return best


def _starts(points, Y, c0):
    starts = []
    try:
        from reference.fitting.fit import fit

        ls = fit("cylinder", points, digits=15)
        if ls.parameters:
            a = np.array([float(x) for x in ls.parameters["point"]]) - c0
            starts.append((a, np.array([float(x) for x in ls.parameters["direction"]])))
    except FitrefError:
        pass
    rng = np.random.default_rng(0)
    base = list(starts)
    for a, u in base:
        e1, e2 = _complement(u / np.linalg.norm(u))
        for ang in (0.01, 0.03, 0.1):
            th = rng.uniform(0, 2 * np.pi)
            starts.append((a, u + ang * (np.cos(th) * e1 + np.sin(th) * e2)))
    for v in np.linalg.svd(Y, full_matrices=False)[2]:
        starts.append((np.zeros(3), v))
    return starts


def solve_minimum_zone(points, *, digits: int = 30) -> ContactSolution:
    """The thinnest coaxial shell containing every point; a local certificate."""
    ip = _flat.integer_points(points, 3, "cylinder", 6)
    Y = ip.floats
    if np.linalg.matrix_rank(Y - Y[0], tol=1e-12 * max(np.abs(Y).max(), 1e-300)) < 3:
        raise DegenerateDataError("the points are coplanar, so they do not determine a cylinder's zone")
    starts = _starts(points, Y, np.array([float(c) for c in ip.c0]))
    best = None
    for a, u in starts:
        got = _slsqp(Y, np.asarray(a, float), np.asarray(u, float))
        if got is not None and (best is None or got[0] < best[0]):
            best = got
    zone, a, u, lo, hi = best
    with _flat.with_precision(digits):
        bits = _flat.arb_bits(digits)
        scale10 = fmpq(10) ** ip.k
        pts = [tuple(arb(fmpq(v) / scale10) for v in p) for p in ip.N]
        cols = (Y[:, 0], Y[:, 1], Y[:, 2])
        chart = chart_of(a, u)
        prob = problem_in(chart)
        d = prob.residual([0.0] * 4, cols)
        tol = 1e-6 * zone
        proposed = [(int(i), "outer") for i in np.nonzero(d >= hi - tol)[0]] + [
            (int(i), "inner") for i in np.nonzero(d <= lo + tol)[0]]
        got, contacts = _contact.exchange_and_certify(prob, pts, cols, [lo, hi], proposed, bits, max(zone, hi))
        if got is None:
            raise CertificationError(
                "the minimum-zone cylinder could not be certified: its contacts are tied or degenerate "
                "(more contacts than parameters, or a multiplier that is not provably positive)")
        return _publish(ip, chart, got, contacts, digits, len(starts))


def _publish(ip, chart, got, contacts, digits, n_starts) -> ContactSolution:
    point, d = _contact.axis_of(ip, chart, got.box[:N_Q], "minimum-zone cylinder")
    L, U = got.box[N_Q], got.box[N_Q + 1]
    n_out = sum(1 for _, s in contacts if s == "outer")
    cert = _contact.certificate(
        f"{n_out} outer and {len(contacts) - n_out} inner contacts", "inside the shell", got.second_order,
        f"SLSQP from {n_starts} starts (least squares, rotations of its axis, the principal axes)")
    return _contact.publish_axial("cylinder", "minimum_zone", ip, point, d, {"radius": (L + U) / 2, "zone": U - L},
                                  got, [i for i, _ in contacts], got.margin, cert, digits)


def solve_minimum_circumscribed(points, *, digits: int = 30) -> ContactSolution:
    """The smallest cylinder containing every point (ISO 14405's circumscribed size of a shaft); local.

    min R over axes (a, u) with every point's distance to the axis at most R:
    the same problem as line3d's minimum zone (whose ``zone`` is 2R), solved
    and certified by :func:`reference.fitting.minimax.line3d.certified_enclosing`
    (SLSQP on the epigraph form in R² from the least-squares line, its
    principal axis, rotations of it and axes through extreme points, and —
    for short, wide shafts whose axis is not the principal one — the
    least-squares cylinder's axis, rotations of it and all three principal
    axes, as for the minimum zone above; the
    contact exchange; Krawczyk on the contacts' KKT system, positive
    multipliers, every other point strictly inside, second-order sufficiency
    when fewer than five contacts).  Generically five contacts, their
    directions about the axis spread so that the multipliers are positive.
    Only the published ``radius`` differs: R itself.
    """
    if isinstance(points, (list, tuple)) and len(points) < 5:
        raise InputError(f"a minimum-circumscribed cylinder needs at least 5 points, got {len(points)}")
    ip, chart, got, contacts, n_starts = certified_enclosing(points, digits=digits, feature="cylinder",
                                                             more_starts=_starts)
    with _flat.with_precision(digits):
        return _publish_circumscribed(ip, chart, got, contacts, digits, n_starts)


def _publish_circumscribed(ip, chart, got, contacts, digits, n_starts) -> ContactSolution:
    point, d = _contact.axis_of(ip, chart, got.box[:N_Q], "cylinder")
    R = got.box[N_Q].sqrt()
    # the margin is certified on squared distances, R² − dᵢ² ≥ m, so R − dᵢ ≥ m / (R + dᵢ) ≥ m / (2R)
    cert = _contact.certificate(
        f"{len(contacts)} contacts on the cylinder", "inside", got.second_order,
        f"SLSQP from {n_starts} starts (least squares, the principal axis and rotations of it, axes through the "
        f"extreme points, the least-squares cylinder's axis and rotations of it, the three principal axes)")
    return _contact.publish_axial("cylinder", "minimum_circumscribed", ip, point, d, {"radius": R}, got, contacts,
                                  got.margin / (2 * R), cert, digits)


# --- maximum_inscribed: the largest cylinder with no point strictly inside, its axis inside the points' hull --

def _slsqp_inscribed(Y, a, u, rounds: int = 4):
    """max s = R² with every squared distance rᵢ ≥ s, SLSQP in a trust region (the unconstrained problem is
    unbounded: an axis far from the data has every point far from it), re-charted about its answer."""
    cols = (Y[:, 0], Y[:, 1], Y[:, 2])
    best = None
    for _ in range(rounds):
        chart = chart_of(a, u)
        r = squared_residual_in(chart)
        s0 = float(np.min(r([0.0] * 4, cols)))
        jac = _constraint_jacobian(chart, Y)
        step = 0.2 * np.sqrt(max(s0, 1e-300))
        res = minimize(lambda x: -x[4], np.array([0, 0, 0, 0, s0]), method="SLSQP",
                       jac=lambda x: np.array([0, 0, 0, 0, -1.0]),
                       constraints=[{"type": "ineq", "fun": lambda x: r(x[:4], cols) - x[4],
                                     "jac": lambda x: -jac(x)}],
                       bounds=[(-step, step)] * 2 + [(-0.2, 0.2)] * 2 + [(None, None)],
                       options={"maxiter": 300, "ftol": 1e-16})
        q = res.x[:4]
        s = float(np.min(r(q, cols)))
        a, u = _line_of(chart, q)
        if best is not None and s <= best[0] * (1 + 1e-15):
            break
        best = (s, a, u / np.linalg.norm(u))
    return best


def _barycentric_positive(tet, x) -> bool:
    """x (arb 3-vector) strictly inside the tetrahedron tet (4 arb 3-vectors), proven in ball arithmetic."""
    def det3(c1, c2, c3):
        return (c1[0] * (c2[1] * c3[2] - c2[2] * c3[1]) - c2[0] * (c1[1] * c3[2] - c1[2] * c3[1])
                + c3[0] * (c1[1] * c2[2] - c1[2] * c2[1]))

    v = [[tet[j][k] - tet[0][k] for k in range(3)] for j in (1, 2, 3)]
    w = [x[k] - tet[0][k] for k in range(3)]
    D = det3(*v)
    if not (D > 0 or D < 0):
        return False
    lam = [det3(w, v[1], v[2]) / D, det3(v[0], w, v[2]) / D, det3(v[0], v[1], w) / D]
    return all(t > 0 for t in lam) and 1 - lam[0] - lam[1] - lam[2] > 0


def axis_in_hull(Y, pts, ends) -> bool:
    """Both ends (arb 3-vectors, centred coordinates) proven strictly inside a tetrahedron of the points (a
    Delaunay simplex found in float64, verified in ball arithmetic): by convexity the whole segment between them
    then lies in the interior of the points' convex hull."""
    from scipy.spatial import Delaunay, QhullError

    try:
        tri = Delaunay(Y)
    except QhullError:
        return False
    for e in ends:
        k = int(tri.find_simplex(np.array([[float(c.mid()) for c in e]]))[0])
        if k < 0 or not _barycentric_positive([pts[i] for i in tri.simplices[k]], e):
            return False
    return True


def solve_maximum_inscribed(points, *, digits: int = 30) -> ContactSolution:
    """The largest cylinder with no point strictly inside it whose axis lies inside the points' hull; local.

    max R over axes (a, u) with every point's distance to the axis at least
    R, in epigraph form in s = R² (:mod:`reference.fitting.minimax._contact`:
    objective −s, constraints s − rᵢ ≤ 0, rᵢ the squared distance charted as
    in :mod:`reference.fitting.minimax.line3d`).  Generically five contacts,
    their directions about the axis spread so that the multipliers are
    positive.  The requirement on the axis: the segment of it between the
    outermost contacts' axial positions lies in the interior of the points'
    convex hull, proven by putting both of its ends strictly inside
    tetrahedra of data points in ball arithmetic (the hull is convex).  The
    search: SLSQP in a trust region from the least-squares cylinder's axis,
    rotations of it and the principal axes; the contact exchange and the
    certificate as for the minimum zone.
    """
    if isinstance(points, (list, tuple)) and len(points) < 5:
        raise InputError(f"a maximum-inscribed cylinder needs at least 5 points, got {len(points)}")
    ip = _flat.integer_points(points, 3, "cylinder", 5)
    Y = ip.floats
    if np.linalg.matrix_rank(Y - Y[0], tol=1e-12 * max(np.abs(Y).max(), 1e-300)) < 3:
        raise DegenerateDataError("the points are coplanar, so their hull holds no inscribed cylinder")
    starts = _starts(points, Y, np.array([float(c) for c in ip.c0]))
    best = None
    for a, u in starts:
        got = _slsqp_inscribed(Y, np.asarray(a, float), np.asarray(u, float))
        if got is not None and (best is None or got[0] > best[0]):
            best = got
    s, a, u = best
    with _flat.with_precision(digits):
        bits = _flat.arb_bits(digits)
        scale10 = fmpq(10) ** ip.k
        pts = [tuple(arb(fmpq(v) / scale10) for v in p) for p in ip.N]
        cols = (Y[:, 0], Y[:, 1], Y[:, 2])
        chart = chart_of(a, u)
        prob = _contact.Problem(squared_residual_in(chart), N_Q, (-1.0,), {"inner": (-1, (1.0,))})
        rv = prob.residual([0.0] * 4, cols)
        proposed = [(int(i), "inner") for i in np.nonzero(rv <= s * (1 + 1e-7))[0]]
        got, contacts = _contact.exchange_and_certify(prob, pts, cols, [s], proposed, bits, s)
        if got is None:
            raise CertificationError(
                "the maximum-inscribed cylinder could not be certified: its contacts are tied or degenerate "
                "(more contacts than parameters, or a multiplier that is not provably positive)")
        contacts = [i for i, _ in contacts]
        a0, u0, e1, e2 = chart
        q = got.box[:N_Q]
        ac = [arb(a0[k]) + q[0] * e1[k] + q[1] * e2[k] for k in range(3)]
        uc = [arb(u0[k]) + q[2] * e1[k] + q[3] * e2[k] for k in range(3)]
        nu = (uc[0] * uc[0] + uc[1] * uc[1] + uc[2] * uc[2]).sqrt()
        dc = [x / nu for x in uc]
        ts = [sum(((pts[i][k] - ac[k]) * dc[k] for k in range(3)), arb(0)) for i in contacts]
        lo = min(ts, key=lambda t: float(t.mid()))
        hi = max(ts, key=lambda t: float(t.mid()))
        ends = [[ac[k] + t * dc[k] for k in range(3)] for t in (lo, hi)]
        if not axis_in_hull(Y, pts, ends):
            raise CertificationError(
                "the maximum-inscribed cylinder found has an axis not proven inside the points' hull between "
                "its outermost contacts, so it is not the inscribed feature the standards define")
        R = got.box[N_Q].sqrt()
        used = set(contacts)
        margin = None
        for i in range(len(pts)):
            if i not in used:
                gap = prob.residual(q, pts[i]).sqrt() - R
                margin = gap if margin is None else margin.min(gap)
        return _publish_inscribed(ip, chart, got, contacts, digits, len(starts), R,
                                  margin if margin is not None else arb(0))


def _publish_inscribed(ip, chart, got, contacts, digits, n_starts, R, margin) -> ContactSolution:
    point, d = _contact.axis_of(ip, chart, got.box[:N_Q], "cylinder")
    cert = _contact.certificate(
        f"{len(contacts)} contacts on the cylinder", "outside", got.second_order,
        f"SLSQP in a trust region from {n_starts} starts (the least-squares cylinder's axis and rotations of it, "
        f"the three principal axes)",
        also="the axis between the outermost contacts proven inside the points' convex hull; ")
    return _contact.publish_axial("cylinder", "maximum_inscribed", ip, point, d, {"radius": R}, got, contacts,
                                  margin, cert, digits)


SOLVERS = {"minimum_zone": solve_minimum_zone, "minimum_circumscribed": solve_minimum_circumscribed,
           "maximum_inscribed": solve_maximum_inscribed}
