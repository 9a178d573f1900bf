"""Local certificates of minimax (Chebyshev) optima decided by a set of contacts.

A minimum-zone problem is written in epigraph form: parameters q (a chart of
the feature), bound variables b (the zone's radii or offsets) and, for every
point i, one or two constraints

    h(q, b) = σ · r_i(q) + β · b ≤ 0,

with r_i the point's deviation (a squared distance, a distance, a signed
distance), σ = ±1 and β a constant vector; the objective f = φ · b is linear in
b.  At an optimum with active contacts c (λ_c their multipliers) the
Karush–Kuhn–Tucker conditions are the square system in z = (q, b, λ)

    Σ_c λ_c σ_c ∇r_c(q) = 0,     φ + Σ_c λ_c β_c = 0,     h_c(q, b) = 0,

which is enclosed with Krawczyk's operator in Arb ball arithmetic (python-flint;
K(X) ⊂ int X proves one zero in X and that every matrix of J(X) is regular:
Krawczyk 1969; Neumaier, *Interval methods for systems of equations*, 1990,
Thm 5.1.7; the same test as :mod:`reference.fitting.certify`).  Then, in ball
arithmetic over the enclosure, every multiplier is proven positive and every
other point strictly inside the zone; this makes the zero a strict local
minimiser: when the contacts are as many as the unknowns (q, b) the active
constraints' gradients form a regular square matrix (J is regular, so is that
block) and the critical cone is {0}; with fewer contacts the Hessian of the
Lagrangian Σ λ σ ∇²r is proven positive definite on the contacts' tangent
space by the interval Cholesky factorisation of W + ρ AᵀA (Finsler's lemma
gives the sufficiency; :func:`reference.fitting.certify.interval_cholesky_pd`).
Nothing here rules out a better minimum elsewhere: the solvers search with
many starts and say ``optimality: "local"``.

Derivatives are carried by second-order jets (value, gradient, Hessian) whose
entries are Arb balls, so ∇r and ∇²r are enclosed over a whole box without
hand-written formulas.
"""
from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal

import mpmath as mp
import numpy as np
from flint import arb, fmpq

from reference.fitting.certify import interval_cholesky_pd
from reference.fitting.minimax._flat import fmpq_of_arb

__all__ = ["Jet", "Problem", "Certified", "certify", "exchange_and_certify", "kkt", "newton", "krawczyk", "to_iv",
           "axis_of", "certificate", "publish_axial"]


class Jet:
    """A scalar with its gradient and Hessian in n variables (entries: arb or float)."""

    __slots__ = ("v", "g", "H")

    def __init__(self, v, g, H):
        self.v, self.g, self.H = v, g, H

    @staticmethod
    def const(c, n):
        z = c * 0
        return Jet(c, [z] * n, [[z] * n for _ in range(n)])

    @staticmethod
    def var(c, i, n):
        z = c * 0
        one = z + 1
        return Jet(c, [one if j == i else z for j in range(n)], [[z] * n for _ in range(n)])

    def _lift(self, o):
        return o if isinstance(o, Jet) else Jet.const(self.v * 0 + o, len(self.g))

    def __add__(self, o):
        o = self._lift(o)
        n = len(self.g)
        return Jet(self.v + o.v, [self.g[i] + o.g[i] for i in range(n)],
                   [[self.H[i][j] + o.H[i][j] for j in range(n)] for i in range(n)])

    __radd__ = __add__

    def __neg__(self):
        n = len(self.g)
        return Jet(-self.v, [-x for x in self.g], [[-self.H[i][j] for j in range(n)] for i in range(n)])

    def __sub__(self, o):
        return self + (-self._lift(o))

    def __rsub__(self, o):
        return self._lift(o) - self

    def __mul__(self, o):
        if not isinstance(o, Jet):
            n = len(self.g)
            return Jet(self.v * o, [x * o for x in self.g], [[self.H[i][j] * o for j in range(n)] for i in range(n)])
        n = len(self.g)
        a, b = self, o
        return Jet(a.v * b.v, [a.v * b.g[i] + b.v * a.g[i] for i in range(n)],
                   [[a.v * b.H[i][j] + b.v * a.H[i][j] + a.g[i] * b.g[j] + b.g[i] * a.g[j] for j in range(n)]
                    for i in range(n)])

    __rmul__ = __mul__

    def _chain(self, f0, f1, f2):
        n = len(self.g)
        return Jet(f0, [f1 * x for x in self.g],
                   [[f1 * self.H[i][j] + f2 * self.g[i] * self.g[j] for j in range(n)] for i in range(n)])

    def inv(self):
        v = self.v
        return self._chain(1 / v, -1 / (v * v), 2 / (v * v * v))

    def __truediv__(self, o):
        if not isinstance(o, Jet):
            return self * (1 / o)
        return self * o.inv()

    def sqrt(self):
        s = sqrt(self.v)
        return self._chain(s, 1 / (2 * s), -1 / (4 * s * s * s))

    def sin(self):
        sv, cv = sin(self.v), cos(self.v)
        return self._chain(sv, cv, -sv)

    def cos(self):
        sv, cv = sin(self.v), cos(self.v)
        return self._chain(cv, -sv, -cv)


def sqrt(x):
    if isinstance(x, Jet):
        return x.sqrt()
    if isinstance(x, arb):
        return x.sqrt()
    return np.sqrt(x)


def sin(x):
    if isinstance(x, (Jet, arb)):
        return x.sin()
    return np.sin(x)


def cos(x):
    if isinstance(x, (Jet, arb)):
        return x.cos()
    return np.cos(x)


__all__ += ["sqrt", "sin", "cos"]


@dataclass
class Problem:
    """A minimum-zone problem in epigraph form (see the module text).

    residual(q, point) : r_i(q) in any arithmetic (float, arb, Jet); ``point``
        is a tuple of arb (or float) coordinates.
    n_q : the chart's dimension; phi : the objective's coefficients of b.
    sides : for each side name, (σ, β) of its constraint.
    """

    residual: object
    n_q: int
    phi: tuple
    sides: dict


def _mid_float(x: arb) -> float:
    return float(x.mid())


def kkt(problem: Problem, contacts, pts, z, with_jacobian: bool = True):
    """F(z) and (optionally) (J(z), the contacts' σ∇²r) for the contacts [(index, side)], z a list of arb."""
    p, nb, k = problem.n_q, len(problem.phi), len(contacts)
    q, b, lam = z[:p], z[p:p + nb], z[p + nb:]
    zero = z[0] * 0
    Fq = [zero] * p
    Fb = [zero + c for c in problem.phi]
    Fh = []
    grads, hess = [], []
    for (i, side), lc in zip(contacts, lam):
        sg, beta = problem.sides[side]
        jq = [Jet.var(q[j], j, p) for j in range(p)]
        r = problem.residual(jq, pts[i])
        rv, rg, rH = r.v, r.g, r.H
        grads.append([sg * x for x in rg])
        hess.append([[sg * x for x in row] for row in rH])
        for j in range(p):
            Fq[j] = Fq[j] + lc * sg * rg[j]
        for j in range(nb):
            Fb[j] = Fb[j] + lc * beta[j]
        Fh.append(sg * rv + sum((beta[j] * b[j] for j in range(nb)), zero))
    F = Fq + Fb + Fh
    if not with_jacobian:
        return F, None
    m = p + nb + k
    J = [[zero] * m for _ in range(m)]
    for c in range(k):
        lc = lam[c]
        for a in range(p):
            for bb in range(p):
                J[a][bb] = J[a][bb] + lc * hess[c][a][bb]
            J[a][p + nb + c] = grads[c][a]
            J[p + nb + c][a] = grads[c][a]
        beta = problem.sides[contacts[c][1]][1]
        for j in range(nb):
            J[p + j][p + nb + c] = zero + beta[j]
            J[p + nb + c][p + j] = zero + beta[j]
    return F, (J, hess)


def newton(problem, contacts, pts, z0, bits: int, steps: int = 60):
    """Newton's method on the KKT system at ``bits`` precision (arb midpoints); z0 floats or arbs."""
    z = [x if isinstance(x, arb) else arb(float(x)) for x in z0]
    m = len(z)
    digits = int(bits / 3.32) + 5
    with mp.workprec(bits):
        for _ in range(steps):
            F, (J, _) = kkt(problem, contacts, pts, z, True)
            Fm = mp.matrix([[mp.mpf(_str(f.mid()))] for f in F])
            Jm = mp.matrix([[mp.mpf(_str(x.mid())) for x in row] for row in J])
            try:
                dz = mp.lu_solve(Jm, Fm)
            except ZeroDivisionError:
                return None
            zm = [mp.mpf(_str(x.mid())) - dz[i] for i, x in enumerate(z)]
            z = [arb(mp.nstr(x, digits)) for x in zm]
            size = max(abs(dz[i]) for i in range(m))
            big = max([mp.mpf(1)] + [abs(x) for x in zm])
            if not mp.isfinite(size):
                return None
            if size < mp.mpf(2) ** (-bits + 24) * big:
                break
    return z


def _str(x: arb) -> str:
    """An arb's midpoint as an exact decimal string (binary midpoints are finite decimals)."""
    man, exp = x.man_exp()
    man, exp = int(man), int(exp)
    if exp >= 0:
        return str(man * 2**exp)
    num = man * 5 ** (-exp)
    s = str(abs(num)).rjust(-exp + 1, "0")
    out = s[:exp] + "." + s[exp:]
    return ("-" if num < 0 else "") + out


def to_iv(x: arb):
    lo = fmpq_of_arb(x.lower())
    hi = fmpq_of_arb(x.upper())
    return mp.iv.mpf([mp.mpf(int(lo.p)) / int(lo.q), mp.mpf(int(hi.p)) / int(hi.q)])


@dataclass(frozen=True)
class Certified:
    box: list          # arb balls of z = (q, b, λ)
    multipliers: list  # arb balls
    margin: arb        # min over other points of −h (a lower bound in the problem's units)
    second_order: bool  # True if SOSC had to be checked (fewer contacts than unknowns)
    message: str


def krawczyk(problem, contacts, pts, c, rel: float = 1e-25):
    """A ball vector around c (arb mids) proven to hold the KKT system's unique zero there, or None."""
    m = len(c)
    F, (Jc, _) = kkt(problem, contacts, pts, c, True)
    A = np.array([[_mid_float(x) for x in row] for row in Jc])
    try:
        Yf = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(Yf)):
        return None
    Y = [[arb(float(Yf[i, j])) for j in range(m)] for i in range(m)]
    YF = [sum((Y[i][j] * F[j] for j in range(m)), arb(0)) for i in range(m)]
    scales = [max(abs(_mid_float(x)), 1e-3) for x in c]
    r = [max(abs(float(YF[i].mid())) * 10, 0.0) for i in range(m)]
    r = [max(ri, rel * s * 1e-8) for ri, s in zip(r, scales)]
    for _ in range(12):
        X = [arb(c[i].mid(), r[i]) for i in range(m)]
        _, (JX, _) = kkt(problem, contacts, pts, X, True)
        K = []
        for i in range(m):
            acc = c[i].mid() - YF[i]
            for j in range(m):
                t = (arb(1) if i == j else arb(0)) - sum((Y[i][l] * JX[l][j] for l in range(m)), arb(0))
                acc = acc + t * arb(0, r[j])
            K.append(acc)
        if all(X[i].contains_interior(K[i]) for i in range(m)):
            return [K[i].intersection(X[i]) for i in range(m)], JX
        r = [max(r[i] * 4, 2 * float(K[i].rad()) + abs(float(K[i].mid()) - float(c[i].mid()))) for i in range(m)]
    return None


def certify(problem: Problem, contacts, pts, c, others) -> Certified | None:
    """Krawczyk on the KKT system, positive multipliers, other points strictly inside, SOSC if needed."""
    p, nb, k = problem.n_q, len(problem.phi), len(contacts)
    got = krawczyk(problem, contacts, pts, c)
    if got is None:
        return None
    box, JX = got
    lam = box[p + nb:]
    if not all(x > 0 for x in lam):
        return None
    q, b = box[:p], box[p:p + nb]
    margin = None
    for i in others:
        r = problem.residual(q, pts[i])
        for side, (sg, beta) in problem.sides.items():
            h = sg * r + sum((beta[j] * b[j] for j in range(nb)), arb(0))
            if not h < 0:
                return None
            margin = -h if margin is None else margin.min(-h)
    second = k < p + nb
    if second:
        if not _sosc(problem, contacts, pts, box):
            return None
    return Certified(box, lam, margin if margin is not None else arb(0), second,
                     "sosc" if second else "pinned")


def _sosc(problem, contacts, pts, box) -> bool:
    """W + ρ AᵀA positive definite over the box (W the Lagrangian's Hessian, A the active gradients)."""
    p, nb, k = problem.n_q, len(problem.phi), len(contacts)
    _, (J, hess) = kkt(problem, contacts, pts, box, True)
    n = p + nb
    W = [[J[i][j] if (i < p and j < p) else arb(0) for j in range(n)] for i in range(n)]
    A = [[J[p + nb + c][j] for j in range(n)] for c in range(k)]
    Wf = np.array([[_mid_float(x) for x in row] for row in W])
    Af = np.array([[_mid_float(x) for x in row] for row in A])
    sv = np.linalg.svd(Af, compute_uv=False)
    if sv.size == 0 or sv[-1] <= 0:
        return False
    for rho in (10.0, 1e3, 1e5):
        rho_v = rho * (np.abs(Wf).max() + 1.0) / sv[-1] ** 2
        M = [[to_iv(W[i][j] + arb(rho_v) * sum((A[c][i] * A[c][j] for c in range(k)), arb(0))) for j in range(n)]
             for i in range(n)]
        if interval_cholesky_pd(M):
            return True
    return False


def _stationarity_multipliers(problem, contacts, pts, b0):
    """Float multipliers by least squares on the stationarity conditions at the chart's origin."""
    p, nb, k = problem.n_q, len(problem.phi), len(contacts)
    z = [arb(0.0)] * p + [arb(float(x)) for x in b0] + [arb(1.0 / k)] * k
    _, (J, _) = kkt(problem, contacts, pts, z, True)
    G = np.array([[float(J[j][p + nb + c].mid()) for c in range(k)] for j in range(p + nb)])
    rhs = np.concatenate([np.zeros(p), -np.asarray(problem.phi, float)])
    return np.linalg.lstsq(G, rhs, rcond=None)[0]


def float_h(problem, q, b, cols):
    """Every constraint value σ r_i + β·b (a dict side → array) at float q, b."""
    r = problem.residual(list(q), cols)
    return {side: sg * r + sum(beta[j] * b[j] for j in range(len(b))) for side, (sg, beta) in problem.sides.items()}


def exchange_and_certify(problem, pts, cols, b0, contacts, bits: int, scale: float, rounds: int = 12):
    """From a float candidate (chart origin, bounds b0) and a proposed contact set [(i, side)]:
    drop contacts whose multiplier is not positive, add points found outside, refine by Newton,
    then certify.  Returns (Certified, contacts) or (None, contacts)."""
    p, nb = problem.n_q, len(problem.phi)
    contacts = sorted(contacts)
    for _ in range(rounds):
        if not contacts:
            return None, contacts
        lam = _stationarity_multipliers(problem, contacts, pts, b0)
        if lam.min() <= 0 and len(contacts) > 1:
            contacts.pop(int(np.argmin(lam)))
            continue
        z0 = [0.0] * p + [float(x) for x in b0] + [float(x) for x in lam]
        z = newton(problem, contacts, pts, z0, bits)
        if z is None:
            return None, contacts
        q = [float(x.mid()) for x in z[:p]]
        b = [float(x.mid()) for x in z[p:p + nb]]
        hs = float_h(problem, q, b, cols)
        have = set(contacts)
        worst = None
        for side, h in hs.items():
            for i in np.argsort(-h)[:5]:
                if h[i] > 1e-12 * scale and (int(i), side) not in have and (worst is None or h[i] > worst[0]):
                    worst = (h[i], (int(i), side))
        lam = [float(x.mid()) for x in z[p + nb:]]
        if worst is not None:
            contacts = sorted(contacts + [worst[1]])
            continue
        if min(lam) <= 0:
            contacts.pop(int(np.argmin(lam)))
            continue
        used = {i for i, _ in contacts}
        others = [i for i in range(len(pts)) if i not in used]
        return certify(problem, contacts, pts, z, others), contacts
    return None, contacts


# --- publishing a certified axial optimum (line3d, cylinder, cone): one place for all their solvers ---------

_HOW = {True: "the Lagrangian's Hessian proven positive definite on the contacts' tangent space",
        False: "the contacts pin the optimum (a regular square active set: first-order sufficient)"}


def axis_of(ip, chart, q, what: str):
    """The canonical axis of the chart (a0, u0, e1, e2) at its coordinates q, in arb.

    The point is the axis point nearest the frame origin, moved back by the
    frame's offset ``ip.c0``; the direction is a unit vector whose largest
    entry is positive.  ``what`` names the feature in the one sentence raised
    when that entry's sign cannot be proven.
    """
    a0, u0, e1, e2 = chart
    a = [arb(a0[k]) + q[0] * e1[k] + q[1] * e2[k] for k in range(3)]
    u = [arb(u0[k]) + q[2] * e1[k] + q[3] * e2[k] for k in range(3)]
    big = max(range(3), key=lambda k: abs(float(u[k].mid())))
    if not (u[big] > 0 or u[big] < 0):
        from reference.errors import CertificationError

        raise CertificationError(f"the {what}'s direction could not be given a sign")
    if u[big] < 0:
        u = [-x for x in u]
    norm = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt()
    d = [x / norm for x in u]
    t = a[0] * d[0] + a[1] * d[1] + a[2] * d[2]
    c0 = [fmpq(*Decimal(c).as_integer_ratio()) for c in ip.c0]
    return [arb(c0[k]) + a[k] - t * d[k] for k in range(3)], d


def certificate(who: str, where: str, second_order: bool, search: str, *, also: str = "") -> str:
    """The one sentence on how a Krawczyk-certified contact set was proven optimal.

    ``who``: the contacts ("5 contacts on the cylinder"); ``where``: where every
    other point was proven to lie ("inside", "between the two cones");
    ``search``: what the search ran ("SLSQP from 9 starts (…)"); ``also``: a
    further proof, ending in "; ".
    """
    return (f"the optimality conditions of {who} enclosed by Krawczyk's test in ball arithmetic, every "
            f"multiplier proven positive and every other point proven strictly {where}; {_HOW[bool(second_order)]}; "
            f"{also}the search ran {search} and certified the best")


def publish_axial(feature: str, criterion: str, ip, point, direction, scalars: dict, got: Certified, contacts,
                  margin, cert: str, digits: int):
    """The :class:`ContactSolution` of a certified axial optimum.

    ``point`` and ``direction`` are arb 3-vectors (:func:`axis_of`),
    ``scalars`` the further parameters (name → arb, in the order published),
    ``contacts`` the contact indices, ``margin`` an arb lower bound of every
    other point's distance from the boundary (in the data's units), ``cert``
    the certificate sentence.  Each value is published to ``digits`` + 6
    significant digits with its verified bound; the multipliers and the margin
    as decimal lower bounds.
    """
    from reference.fitting.minimax import _flat
    from reference.fitting.minimax.common import ContactSolution

    sig = digits + 6
    mids = [fmpq_of_arb(x.mid()) for x in point]
    pub_p = _flat.publish_arb(point, _flat.position_scale(ip, mids), sig)
    pub_d = _flat.publish_arb(direction, fmpq(1), sig)
    parameters = {"point": pub_p.text, "direction": pub_d.text}
    bounds = {"point": pub_p.bound, "direction": pub_d.bound}
    for name, x in scalars.items():
        pub = _flat.publish_arb([x], fmpq_of_arb(x.mid()), sig)
        parameters[name], bounds[name] = pub.text[0], pub.bound[0]
    return ContactSolution(
        feature=feature,
        criterion=criterion,
        parameters=parameters,
        bounds=bounds,
        optimality="local",
        contacts=tuple(contacts),
        multipliers=tuple(_flat.lower_decimal(x) for x in got.multipliers),
        margin=_flat.lower_decimal(margin),
        certificate=cert,
    )
