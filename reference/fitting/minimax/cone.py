"""Minimum-zone cone (conicity): two cones of one axis and apex angle, a normal distance apart.

A point at axial coordinate t and radial distance ρ from the axis (a, û) lies
at the signed normal distance ρ cos ψ − t sin ψ − c from the cone of half
apex angle ψ whose surface meets the meridian line ρ cos ψ − t sin ψ = c.
Two cones of the same axis and apex angle, a normal distance apart, are two
values L ≤ U of c; the minimum zone minimises U − L over the axis (the chart of
:mod:`reference.fitting.minimax.line3d`, four parameters), ψ and L ≤ eᵢ ≤ U,
eᵢ = ρᵢ cos ψ − tᵢ sin ψ (see :mod:`reference.fitting.minimax._contact` for the
certificate).  Generically seven contacts, outer and inner, pin the optimum.
The distance is the normal distance to the cone's surface while every point
projects onto it away from the apex, as on any measured cone patch.

Published as the least-squares cone is (docs/conventions.md): ``point`` on the
axis nearest the frame origin (the cone located near the data, not at its
apex: seed 001 (Hopp), "Discussion"), ``direction`` toward increasing radius,
``radius`` of the mean cone (c = (L + U)/2) at ``point``, ``apex_angle_deg`` = 2ψ,
and ``zone`` = U − L.  The optimum is *local*: starts from the least-squares
cone (:func:`reference.fitting.fit.fit`) and rotations of its axis, SLSQP on the
epigraph form from each, the best kept; then the contact exchange.
"""
from __future__ import annotations

import math
from decimal import Decimal

import numpy as np
from flint import arb, fmpq
from scipy.optimize import minimize

from reference.errors import CertificationError, DegenerateDataError, FitrefError, InputError
from reference.fitting.minimax import _contact, _flat
from reference.fitting.minimax.common import ContactSolution
from reference.fitting.minimax.line3d import _complement, chart_of

__all__ = ["SOLVERS", "solve_minimum_zone"]

N_Q = 5


def residual_in(chart):
    a0, u0, e1, e2 = chart

    def r(q, p):
        a = [a0[k] + q[0] * e1[k] + q[1] * e2[k] for k in range(3)]
        u = [u0[k] + q[2] * e1[k] + q[3] * e2[k] for k in range(3)]
        w = [(a[k] * -1) + p[k] for k in range(3)]
        c = [w[1] * u[2] - w[2] * u[1], w[2] * u[0] - w[0] * u[2], w[0] * u[1] - w[1] * u[0]]
        uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
        nu = _contact.sqrt(uu)
        rho = _contact.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) / nu
        t = (w[0] * u[0] + w[1] * u[1] + w[2] * u[2]) / nu
        return rho * _contact.cos(q[4]) - t * _contact.sin(q[4])

    return r


def problem_in(chart) -> _contact.Problem:
    return _contact.Problem(residual_in(chart), N_Q, (-1.0, 1.0), {"outer": (1, (0.0, -1.0)),
                                                                   "inner": (-1, (1.0, 0.0))})


def _jet_values(r, x, cols):
    """Values and gradients (vectorised over the points) of the residual at float q."""
    jq = [_contact.Jet.var(float(x[j]), j, N_Q) for j in range(N_Q)]
    out = r(jq, cols)
    return np.asarray(out.v, float), np.array([np.asarray(g, float) * np.ones(len(cols[0])) for g in out.g]).T


def _slsqp(Y, a, u, psi, rounds: int = 3):
    cols = (Y[:, 0], Y[:, 1], Y[:, 2])
    best = None
    for _ in range(rounds):
        chart = chart_of(a, u)
        r = residual_in(chart)
        e0 = r([0.0] * 4 + [psi], cols)

        def cons(x):
            e = r(list(x[:5]), cols)
            return np.concatenate([x[6] - e, e - x[5]])

        def cons_jac(x):
            _, G = _jet_values(r, x[:5], cols)
            m = len(G)
            return np.vstack([np.hstack([-G, np.zeros((m, 1)), np.ones((m, 1))]),
                              np.hstack([G, -np.ones((m, 1)), np.zeros((m, 1))])])

        res = minimize(lambda x: x[6] - x[5], np.r_[0, 0, 0, 0, psi, e0.min(), e0.max()], method="SLSQP",
                       jac=lambda x: np.r_[0, 0, 0, 0, 0, -1.0, 1.0],
                       constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                       options={"maxiter": 300, "ftol": 1e-16})
        q = res.x[:5]
        e = r(list(q), cols)
        zone = float(e.max() - e.min())
        a0, u0, e1, e2 = (np.array(v) for v in chart)
        a, u = a0 + q[0] * e1 + q[1] * e2, u0 + q[2] * e1 + q[3] * e2
        psi = float(q[4])
        if best is not None and zone >= best[0] * (1 - 1e-15):
            break
        best = (zone, a, u / np.linalg.norm(u), psi, float(e.min()), float(e.max()))
    return best


def _starts(points, c0):
    try:
        from reference.fitting.fit import fit

        ls = fit("cone", points, digits=15)
    except FitrefError:
        ls = None
    if ls is None or not ls.parameters:
        raise InputError("the least-squares cone, the minimum zone's first start, could not be fitted to "
                         "these points")
    a = np.array([float(x) for x in ls.parameters["point"]]) - c0
    u = np.array([float(x) for x in ls.parameters["direction"]])
    psi = math.radians(float(ls.parameters["apex_angle_deg"])) / 2
    starts = [(a, u, psi)]
    rng = np.random.default_rng(0)
    e1, e2 = _complement(u / np.linalg.norm(u))
    for ang in (0.01, 0.03, 0.1):
        th = rng.uniform(0, 2 * np.pi)
        starts.append((a, u + ang * (np.cos(th) * e1 + np.sin(th) * e2), psi))
    return starts


def solve_minimum_zone(points, *, digits: int = 30) -> ContactSolution:
    """The thinnest zone between two cones of one axis and apex angle; a local certificate."""
    ip = _flat.integer_points(points, 3, "cone", 7)
    Y = ip.floats
    if np.linalg.matrix_rank(Y - Y[0], tol=1e-12 * max(np.abs(Y).max(), 1e-300)) < 3:
        raise DegenerateDataError("the points are coplanar, so they do not determine a cone's zone")
    starts = _starts(points, np.array([float(c) for c in ip.c0]))
    best = None
    for a, u, psi in starts:
        got = _slsqp(Y, np.asarray(a, float), np.asarray(u, float), psi)
        if got is not None and (best is None or got[0] < best[0]):
            best = got
    zone, a, u, psi, lo, hi = best
    if psi < 0:      # the radius grows the other way: turn the axis round
        u, psi = -u, -psi
        zone, a, u, psi, lo, hi = _slsqp(Y, a, u, psi, rounds=1)
    with _flat.with_precision(digits):
        bits = _flat.arb_bits(digits)
        scale10 = fmpq(10) ** ip.k
        pts = [tuple(arb(fmpq(v) / scale10) for v in p) for p in ip.N]
        cols = (Y[:, 0], Y[:, 1], Y[:, 2])
        chart = chart_of(a, u)
        prob = problem_in(chart)
        e = prob.residual([0.0] * 4 + [psi], cols)
        # the chart's origin is the axis point nearest the frame origin: the offsets move with it
        lo, hi = float(e.min()), float(e.max())
        tol = 1e-6 * zone
        proposed = [(int(i), "outer") for i in np.nonzero(e >= hi - tol)[0]] + [
            (int(i), "inner") for i in np.nonzero(e <= lo + tol)[0]]
        got, contacts = _exchange(prob, pts, cols, psi, [lo, hi], proposed, bits, max(zone, abs(hi)))
        if got is None:
            raise CertificationError(
                "the minimum-zone cone could not be certified: its contacts are tied or degenerate "
                "(more contacts than parameters, or a multiplier that is not provably positive)")
        return _publish(ip, chart, got, contacts, digits, len(starts))


def _exchange(prob, pts, cols, psi, b0, proposed, bits, scale):
    """The contact exchange with ψ as the chart's fifth coordinate: shift it to the origin."""
    base = prob.residual

    def shifted(q, p):
        return base(list(q[:4]) + [q[4] + psi], p)

    sp = _contact.Problem(shifted, N_Q, prob.phi, prob.sides)
    got, contacts = _contact.exchange_and_certify(sp, pts, cols, b0, proposed, bits, scale)
    if got is None:
        return None, contacts
    box = list(got.box)
    box[4] = box[4] + arb(psi)
    return _contact.Certified(box, got.multipliers, got.margin, got.second_order, got.message), contacts


def _publish(ip, chart, got, contacts, digits, n_starts) -> ContactSolution:
    a0, u0, e1, e2 = chart
    q = got.box[:N_Q]
    L, U = got.box[N_Q], got.box[N_Q + 1]
    psi = q[4]
    if not psi > 0:
        raise CertificationError("the minimum-zone cone's apex angle could not be proven positive")
    a = [arb(a0[k]) + q[0] * e1[k] + q[1] * e2[k] for k in range(3)]
    u = [arb(u0[k]) + q[2] * e1[k] + q[3] * e2[k] for k in range(3)]
    norm = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt()
    d = [x / norm for x in u]
    t = a[0] * d[0] + a[1] * d[1] + a[2] * d[2]
    c0 = [fmpq(*Decimal(c).as_integer_ratio()) for c in ip.c0]
    foot = [a[k] - t * d[k] for k in range(3)]
    point = [arb(c0[k]) + foot[k] for k in range(3)]
    # the mean cone's radius at a is (L + U)/(2 cos ψ); at the foot, t_f = −t further along û
    radius = (L + U) / (2 * psi.cos()) - t * psi.tan()
    apex = 2 * psi * 180 / arb.pi()
    zone = U - L
    n_out = sum(1 for _, s in contacts if s == "outer")
    cert = _contact.certificate(
        f"{n_out} outer and {len(contacts) - n_out} inner contacts", "between the two cones", got.second_order,
        f"SLSQP from {n_starts} starts (least squares and rotations of its axis)")
    return _contact.publish_axial("cone", "minimum_zone", ip, point, d,
                                  {"radius": radius, "apex_angle_deg": apex, "zone": zone}, got,
                                  [i for i, _ in contacts], got.margin, cert, digits)


SOLVERS = {"minimum_zone": solve_minimum_zone}
