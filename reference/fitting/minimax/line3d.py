"""Minimum-zone straight line in 3D: the narrowest cylinder around a line containing every point.

ISO 12780 straightness of a line in space: minimise R over lines (a, u) with
every point's distance to the line at most R; ``zone`` is the cylinder's
diameter 2R.  In epigraph form (see :mod:`reference.fitting.minimax._contact`)
the parameters are a chart of the line around a float64 candidate — the point
a = a₀ + α₁e₁ + α₂e₂ and the direction u = u₀ + β₁e₁ + β₂e₂, with e₁, e₂ an
orthonormal complement of u₀ (four parameters, no singularity near the
candidate: the axis located in the plane through a fixed point normal to its
direction, as in seed 001 (Hopp), "A better
representation" and "Locating the axis"; the line of
seed 002 (Eberly) §4.1) — and one
bound s = R²; each point gives r_i, w = p_i − a (its
squared distance, evaluated as ‖w × u‖²/‖u‖²), and the constraint r_i − s ≤ 0.  Generically five contacts
pin the optimum.

The optimum is *local*: the problem is not convex, so the search is serious
but not exhaustive — starts from the least-squares line
(:func:`reference.fitting.fit.fit`), its principal axis, rotations of it, and
the axes through the extreme points at either end; SLSQP on the epigraph form
from each, the best kept; the contact set then follows by an exchange (drop a
contact whose multiplier is not positive, add a point found outside) before
the certificate.
"""
from __future__ import annotations

import numpy as np
from flint import arb, fmpq
from scipy.optimize import minimize

from reference.errors import CertificationError, DegenerateDataError, FitrefError
from reference.fitting.minimax import _contact, _flat
from reference.fitting.minimax.common import ContactSolution

__all__ = ["SOLVERS", "solve_minimum_zone", "float_search"]

N_Q = 4


def _complement(u):
    return np.linalg.svd(u[None, :])[2][1:]


def chart_of(a, u):
    u = np.asarray(u, float) / np.linalg.norm(u)
    a = np.asarray(a, float)
    a = a - (a @ u) * u
    e1, e2 = _complement(u)
    return tuple(float(x) for x in a), tuple(float(x) for x in u), tuple(float(x) for x in e1), tuple(
        float(x) for x in e2)


def residual_in(chart):
    a0, u0, e1, e2 = chart

    def r(q, p):
        a = [a0[k] + q[0] * e1[k] + q[1] * e2[k] for k in range(3)]
        u = [u0[k] + q[2] * e1[k] + q[3] * e2[k] for k in range(3)]
        w = [(a[k] * -1) + p[k] for k in range(3)]
        # ‖w × u‖² / ‖u‖²: no cancellation between ‖w‖² and (w·u)² for points far along the line
        c = [w[1] * u[2] - w[2] * u[1], w[2] * u[0] - w[0] * u[2], w[0] * u[1] - w[1] * u[0]]
        uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
        return (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) / uu

    return r


def problem_in(chart) -> _contact.Problem:
    return _contact.Problem(residual_in(chart), N_Q, (1.0,), {"outer": (1, (-1.0,))})


def _line_of(chart, q):
    a0, u0, e1, e2 = (np.array(x) for x in chart)
    return a0 + q[0] * e1 + q[1] * e2, u0 + q[2] * e1 + q[3] * e2


def _constraint_jacobian(chart, Y):
    """The Jacobian of s − r_i(q) (rows: points; columns: q, s), analytically, in float64."""
    a0, u0, e1, e2 = (np.array(x) for x in chart)

    def jac(x):
        a = a0 + x[0] * e1 + x[1] * e2
        u = u0 + x[2] * e1 + x[3] * e2
        W = Y - a
        wu = W @ u
        uu = u @ u
        out = np.empty((len(Y), 5))
        for j, e in enumerate((e1, e2)):
            we = W @ e
            ue = u @ e
            out[:, j] = 2 * we - 2 * wu * ue / uu                       # −∂r/∂α_j
            out[:, 2 + j] = 2 * wu * we / uu - 2 * wu * wu * ue / uu**2  # −∂r/∂β_j
        out[:, 4] = 1.0
        return out

    return jac


def _slsqp(Y, a, u, rounds: int = 3):
    cols = (Y[:, 0], Y[:, 1], Y[:, 2])
    best = None
    for _ in range(rounds):
        chart = chart_of(a, u)
        r = residual_in(chart)
        s0 = float(np.max(r([0.0] * 4, cols)))
        res = minimize(lambda x: x[4], np.array([0, 0, 0, 0, s0]), method="SLSQP",
                       jac=lambda x: np.array([0, 0, 0, 0, 1.0]),
                       constraints=[{"type": "ineq", "fun": lambda x: x[4] - r(x[:4], cols),
                                     "jac": _constraint_jacobian(chart, Y)}],
                       options={"maxiter": 300, "ftol": 1e-16})
        q = res.x[:4]
        s = float(np.max(r(q, cols)))
        a, u = _line_of(chart, q)
        if best is not None and s >= best[0] * (1 - 1e-15):
            break
        best = (s, a, u / np.linalg.norm(u))
    return best


def float_search(Y, starts):
    """The best float64 local minimum (R², a, u) over the starts [(a, u)]."""
    best = None
    for a, u in starts:
        got = _slsqp(Y, np.asarray(a, float), np.asarray(u, float))
        if got is not None and (best is None or got[0] < best[0]):
            best = got
    return best


def _starts(points, Y, c0):
    g = np.zeros(3)
    u_pca = np.linalg.svd(Y, full_matrices=False)[2][0]
    starts = [(g, u_pca)]
    try:
        from reference.fitting.fit import fit

        ls = fit("line3d", points, digits=15)
        if ls.parameters:
            p_ls = np.array([float(x) for x in ls.parameters["point"]]) - c0
            starts.append((p_ls, np.array([float(x) for x in ls.parameters["direction"]])))
    except FitrefError:
        pass
    rng = np.random.default_rng(0)
    for ang in (0.02, 0.05, 0.1, 0.2, 0.3, 0.5):
        e1, e2 = _complement(u_pca)
        th = rng.uniform(0, 2 * np.pi)
        starts.append((g, u_pca + ang * (np.cos(th) * e1 + np.sin(th) * e2)))
    t = Y @ u_pca
    lo, hi = np.argsort(t)[:3], np.argsort(t)[-3:]
    for i in lo:
        for j in hi:
            d = Y[j] - Y[i]
            if np.linalg.norm(d) > 0:
                starts.append((Y[i], d))
    return starts


def _contacts_of(r_vals, s, tol=1e-7):
    return [int(i) for i in np.nonzero(r_vals >= s * (1 - tol))[0]]


def solve_minimum_zone(points, *, digits: int = 30) -> ContactSolution:
    """The narrowest cylinder containing every point, around a line; a local certificate."""
    ip, chart, got, contacts, n_starts = certified_enclosing(points, digits=digits, feature="line3d")
    with _flat.with_precision(digits):
        return _publish(ip, chart, got, contacts, digits, n_starts)


def certified_enclosing(points, *, digits: int, feature: str, more_starts=None):
    """The smallest cylinder containing every point, certified locally: (ip, chart, Certified, contacts, starts).

    Shared by line3d's minimum zone (its diameter) and the cylinder's minimum
    circumscribed feature (its radius): both minimise R with every point's
    distance to the axis at most R.  ``more_starts(points, Y, c0)`` adds
    starting axes [(a, u)] (in the centred coordinates Y) to line3d's own.
    """
    ip = _flat.integer_points(points, 3, feature, 5)
    Y = ip.floats
    if np.linalg.matrix_rank(Y - Y[0], tol=1e-12 * max(np.abs(Y).max(), 1e-300)) < 2:
        raise DegenerateDataError(f"the points are collinear or coincide, so they do not determine a {feature}'s "
                                  f"enclosing cylinder")
    c0 = np.array([float(c) for c in ip.c0])
    starts = _starts(points, Y, c0) + (list(more_starts(points, Y, c0)) if more_starts else [])
    s, a, u = float_search(Y, starts)
    with _flat.with_precision(digits):
        bits = _flat.arb_bits(digits)
        scale10 = fmpq(10) ** ip.k
        pts = [tuple(arb(fmpq(v) / scale10) for v in p) for p in ip.N]
        cols = (Y[:, 0], Y[:, 1], Y[:, 2])
        chart = chart_of(a, u)
        prob = problem_in(chart)
        rv = prob.residual([0.0] * 4, cols)
        proposed = [(i, "outer") for i in _contacts_of(rv, s)]
        got, contacts = _contact.exchange_and_certify(prob, pts, cols, [s], proposed, bits, s)
        if got is None:
            raise CertificationError(
                f"the smallest cylinder around the {feature}'s points could not be certified: its contacts are "
                f"tied or degenerate (more contacts than parameters, or a multiplier that is not provably positive)")
        return ip, chart, got, [i for i, _ in contacts], len(starts)


def _publish(ip, chart, got, contacts, digits, n_starts) -> ContactSolution:
    point, d = _contact.axis_of(ip, chart, got.box[:N_Q], "minimum-zone line3d")
    R = got.box[N_Q].sqrt()
    cert = _contact.certificate(
        f"{len(contacts)} contacts on the cylinder", "inside", got.second_order,
        f"SLSQP from {n_starts} starts (least squares, its principal axis and rotations of it, axes through the "
        f"extreme points)")
    return _contact.publish_axial("line3d", "minimum_zone", ip, point, d, {"zone": 2 * R}, got, contacts,
                                  got.margin / (2 * R), cert, digits)


SOLVERS = {"minimum_zone": solve_minimum_zone}
