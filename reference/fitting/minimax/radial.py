"""The minimum zone of two concentric circles (2D) or spheres (3D), shared by circle2d and sphere.

The problem: min R − r over the centre c (``dim`` unknowns) and the radii, with
r ≤ |p_i − c| ≤ R for every point.  With dim + 2 unknowns, dim + 2 contacts
decide a vertex of it: j on the outer boundary and dim + 2 − j on the inner
one.  Their centre solves the bisector equations within each group,
2 (p_k − p_0)·c = |p_k|² − |p_0|², a linear system in the rational points, so
it is rational and so are R² and r².

Optimality conditions (Lagrange): with u = (c − p)/|c − p| the unit vectors
from the contacts to the centre, there are weights a ≥ 0 on the outer and
b ≥ 0 on the inner contacts with Σ a u_o = Σ b u_i and Σ a = Σ b = 1 —
the outer and inner contacts interlace.  When these dim + 2 equations have a
unique solution with every weight > 0 (proven in Arb ball arithmetic), the
active constraints' gradients are independent and every multiplier positive,
so no direction keeps them all active to first order: a strict local minimum.

References
----------
seed 000_* §1 (the sphere and the distance to it); seed 002_* §5 (circles and
spheres: the centre as the unknown).
"""
from __future__ import annotations

from itertools import combinations

import numpy as np
from flint import arb, arb_mat, fmpq_mat
from scipy.optimize import linprog

from ...errors import CertificationError, DegenerateDataError
from ...numerics.arith import arb_precision
from .common import ContactSolution
from .exact import Publisher, circumcentre, lower_str, read_points, sq_dist

__all__ = ["concentric_zone", "exact_centre", "zone_multipliers"]

STARTS_PERTURBED = 6
NEAR_ACTIVE = 6          # the outermost and innermost points whose contact patterns are ranked
PROVED = 40              # the best-ranked patterns tried in exact arithmetic


def _kasa(x):
    """The algebraic (Kåsa) centre in float64: a start."""
    A = np.column_stack([2 * x, np.ones(len(x))])
    return np.linalg.lstsq(A, (x ** 2).sum(1), rcond=None)[0][:-1]


def _zone_at(x, c):
    d = np.sqrt(((x - c) ** 2).sum(axis=1))
    return float(d.max() - d.min()), d


def _lp_step(x, c, d, delta):
    """The linearised problem's step δ within the box |δ| ≤ delta, by constraint generation.

    min R − r subject to d_i + u_i·δ ≤ R and d_i + u_i·δ ≥ r: solved on the
    outermost and innermost points, then again with every point whose
    linearised distance falls outside the band, until none does — the
    solution of the linearised problem over all points, with small LPs.
    """
    dim = x.shape[1]
    u = (c - x) / d[:, None]
    k = min(len(d), 16)
    if len(d) > 2 * k:
        S = set(np.argpartition(d, k)[:k].tolist()) | set(np.argpartition(-d, k)[:k].tolist())
    else:
        S = set(range(len(d)))
    step = None
    for _ in range(50):
        idx = np.array(sorted(S))
        us, ds = u[idx], d[idx]
        m = len(idx)
        A = np.vstack([np.column_stack([us, -np.ones(m), np.zeros(m)]),
                       np.column_stack([-us, np.zeros(m), np.ones(m)])])
        b = np.concatenate([-ds, ds])
        res = linprog([0] * dim + [1, -1], A_ub=A, b_ub=b, bounds=[(-delta, delta)] * dim + [(None, None)] * 2,
                      method="highs")
        if res.status != 0:
            return step
        step, R, r = res.x[:dim], res.x[dim], res.x[dim + 1]
        lin = d + u @ step
        tol = 1e-13 * max(abs(R), 1.0)
        over = np.nonzero(lin > R + tol)[0]
        under = np.nonzero(lin < r - tol)[0]
        new = set(over[np.argsort(-lin[over])][:32].tolist()) | set(under[np.argsort(lin[under])][:32].tolist())
        new -= S
        if not new:
            return step
        S |= new
    return step


def _slp(x, c, scale, iters=80):
    """Sequential linear programming with a trust region for min (max d − min d)."""
    z, d = _zone_at(x, c)
    delta = 0.1 * scale
    for _ in range(iters):
        if delta < 1e-15 * scale:
            break
        step = _lp_step(x, c, d, delta)
        if step is None:
            break
        cn = c + step
        zn, dn = _zone_at(x, cn)
        if zn < z:
            c, z, d = cn, zn, dn
            if np.max(np.abs(step)) < 0.5 * delta:
                delta *= 0.5
        else:
            delta *= 0.25
    return c, z


def _rows(pts, outer, inner, sub, square):
    rows, rhs = [], []
    for group in (outer, inner):
        for j in group[1:]:
            rows.append([sub(a, b) for a, b in zip(pts[j], pts[group[0]])])
            rhs.append(square(pts[j]) - square(pts[group[0]]))
    return rows, rhs


def _float_centre(x, outer, inner):
    """The centre a contact pattern fixes, float64 (points shifted near the origin), or None."""
    rows, rhs = _rows(x, outer, inner, lambda a, b: a - b, lambda p: float((p ** 2).sum()))
    M = 2 * np.array(rows)
    big = np.abs(M).max()
    if not big > 0 or abs(np.linalg.det(M)) <= 1e-14 * big ** len(M):
        return None                  # coincident or aligned contacts fix no centre
    try:
        return np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        return None


def exact_centre(Q, outer, inner):
    """The exact rational centre a contact pattern fixes, or None when its equations are singular."""
    dim = len(Q[0])
    if len(outer) == 1 or len(inner) == 1:
        many = outer if len(outer) > 1 else inner
        return circumcentre([Q[i] for i in many])
    rows, rhs = _rows(Q, outer, inner, lambda a, b: a - b, lambda p: sum((v * v for v in p), 0 * p[0]))
    M = fmpq_mat(dim, dim, [2 * v for r in rows for v in r])
    try:
        s = M.solve(fmpq_mat(dim, 1, rhs))
    except ZeroDivisionError:
        return None
    return [s[k, 0] for k in range(dim)]


def zone_multipliers(Q, c, R2, r2, outer, inner, bits):
    """Arb balls of the weights (a_o, b_i): Σ a u_o = Σ b u_i, Σ a = Σ b = 1; None if singular."""
    dim = len(c)
    m = dim + 2
    with arb_precision(bits):
        R, r = arb(R2).sqrt(), arb(r2).sqrt()
        cols = [[(arb(c[k]) - arb(Q[i][k])) / R for k in range(dim)] + [arb(1), arb(0)] for i in outer]
        cols += [[-(arb(c[k]) - arb(Q[i][k])) / r for k in range(dim)] + [arb(0), arb(1)] for i in inner]
        M = arb_mat(m, m, [cols[j][k] for k in range(m) for j in range(m)])
        try:
            sol = M.solve(arb_mat(m, 1, [0] * dim + [1, 1]))
        except ZeroDivisionError:
            return None
        return [sol[k, 0] for k in range(m)]


def _patterns(top, bot, dim):
    """(outer, inner) index lists of every contact pattern, balanced splits first."""
    sizes = sorted(((j, dim + 2 - j) for j in range(1, dim + 2)), key=lambda s: (abs(s[0] - s[1]), -s[0]))
    out = []
    for no, ni in sizes:
        for o in combinations(top, no):
            for i in combinations(bot, ni):
                if not set(o) & set(i):
                    # by index, so that nothing published depends on the float64 order of near-equal distances
                    out.append((sorted(o), sorted(i)))
    return out


def concentric_zone(points, *, dim: int, feature: str, digits: int = 30, seed: int = 0,
                    degenerate: str, global_proof=None) -> ContactSolution:
    """The narrowest zone between two concentric circles or spheres holding every point (strict local minimum).

    ``global_proof(Q, c, R2, r2, outer, inner)``, when given, is tried on the
    proven local minimum and returns ``(failure, sentence, figures)``: with no
    failure the result is ``global`` and the sentence says how; otherwise it
    stays ``local`` and a warning carries the failure.
    """
    what = "circle" if dim == 2 else "sphere"
    pts = read_points(points, dim, dim + 2, f"minimum-zone {what}")
    x0 = pts.x
    x = x0 - x0.mean(axis=0)
    scale = float(np.max(np.sqrt((x ** 2).sum(1)))) or 1.0
    if np.linalg.matrix_rank(np.column_stack([x, np.ones(len(x))]), tol=1e-13 * scale) < dim + 1:
        raise DegenerateDataError(degenerate)
    Q = pts.q
    # every point on one circle or sphere: the zone 0 is its own global certificate
    for first in combinations(range(min(pts.n, dim + 1)), dim + 1):
        c = circumcentre([Q[i] for i in first])
        if c is not None:
            r2 = sq_dist(Q[0], c)
            if all(sq_dist(p, c) == r2 for p in Q):
                return _publish(pts, feature, digits, c, r2, r2, list(range(pts.n)), [], None, "global",
                                f"exact: every point lies on one {what}, so the zone 0 is the least possible")
    # --- float64 search: SLP from several starts -----------------------------------
    rng = np.random.default_rng(seed)
    starts = [_kasa(x), np.zeros(dim), (x.max(0) + x.min(0)) / 2]
    results = [_slp(x, s, scale) for s in starts]
    best_c, best_z = min(results, key=lambda t: t[1])
    for _ in range(STARTS_PERTURBED):
        s = best_c + rng.normal(size=dim) * max(best_z, 1e-6 * scale) * 3
        cz = _slp(x, s, scale)
        results.append(cz)
        if cz[1] < best_z:
            best_c, best_z = cz
    # --- the exchange: contact patterns among the near-active points ----------------
    _, d = _zone_at(x, best_c)
    k = min(NEAR_ACTIVE, pts.n)
    top = [int(i) for i in np.argsort(-d, kind="stable")[:k]]
    bot = [int(i) for i in np.argsort(d, kind="stable")[:k]]
    scored = []
    for o, i in _patterns(top, bot, dim):
        c = _float_centre(x, o, i)
        if c is not None:
            scored.append((_zone_at(x, c)[0], o, i))
    scored.sort(key=lambda t: (t[0], t[1], t[2]))
    pub = Publisher(digits, pts.extent)
    splits = ", ".join(f"{j}+{dim + 2 - j}" for j in range(1, dim + 2))
    for _, o, i in scored[:PROVED]:
        got = _prove(pts, o, i, pub.bits)
        if got is not None:
            c, R2, r2, outer_on, inner_on, mult = got
            optimality, proof, warnings = "local", None, []
            if global_proof is not None:
                failure, proof, _ = global_proof(Q, c, R2, r2, o, i)
                if failure is None:
                    optimality = "global"
                else:
                    warnings.append(f"the global certificate failed ({failure}); the result is certified local only")
            return _publish(pts, feature, digits, c, R2, r2, outer_on, inner_on, (o, i, mult), optimality,
                            f"the search ran sequential linear programming from {len(results)} starts (the "
                            f"algebraic {what}, the centroid, the box centre and perturbations of the best) and "
                            f"ranked the {splits} contact patterns of the {k} outermost and {k} innermost points",
                            proof=proof, extra_warnings=warnings)
    raise CertificationError(f"no contact pattern near the best float64 minimum-zone {what} could be proven optimal")


def _prove(pts, outer, inner, bits):
    Q = pts.q
    c = exact_centre(Q, outer, inner)
    if c is None:
        return None
    R2, r2 = sq_dist(Q[outer[0]], c), sq_dist(Q[inner[0]], c)
    if any(sq_dist(Q[j], c) != R2 for j in outer) or any(sq_dist(Q[j], c) != r2 for j in inner) or not R2 > r2:
        return None
    d2 = [sq_dist(p, c) for p in Q]
    if any(v > R2 or v < r2 for v in d2):
        return None
    mult = zone_multipliers(Q, c, R2, r2, outer, inner, bits)
    if mult is None or not all(m > 0 for m in mult):
        return None
    outer_on = [j for j in range(pts.n) if d2[j] == R2]
    inner_on = [j for j in range(pts.n) if d2[j] == r2]
    return c, R2, r2, outer_on, inner_on, mult


def _publish(pts, feature, digits, c, R2, r2, outer_on, inner_on, basis, optimality, search, proof=None,
             extra_warnings=()):
    pub = Publisher(digits, pts.extent)
    centre = [pub.rational(v, position=True) for v in c]
    radius = pub.ball(lambda: (arb(R2).sqrt() + arb(r2).sqrt()) / 2)
    # R − r = (R² − r²)/(R + r): no cancellation, full relative accuracy of the zone
    zone = pub.ball(lambda: arb(R2 - r2) / (arb(R2).sqrt() + arb(r2).sqrt())) if R2 != r2 else ("0", "0")
    warnings, mults, margin = [], (), "0"
    contacts = list(outer_on) + [j for j in inner_on if j not in outer_on]
    if basis is not None:
        o, i, mult = basis
        d2 = [sq_dist(p, c) for p in pts.q]
        rest = [v for v in d2 if v != R2 and v != r2]
        if rest:
            with arb_precision(pub.bits):
                m_out = arb(R2).sqrt() - arb(max(rest)).sqrt()
                m_in = arb(min(rest)).sqrt() - arb(r2).sqrt()
                margin = min(lower_str(m_out), lower_str(m_in), key=float)
        lows = dict(zip(o + i, (lower_str(m) for m in mult)))
        mults = tuple(lows.get(j, "0") for j in contacts)
        if len(contacts) > len(o) + len(i):
            warnings.append(f"{len(contacts)} points lie exactly on the zone's boundaries; the certificate uses the "
                            f"{len(o) + len(i)} contacts {o + i}, the others have multiplier 0")
        cert = (f"exact: every point lies within the zone, the outer contacts {o} and inner contacts {i} are "
                f"interlaced with positive multipliers (Arb balls) and independent constraint gradients, so this "
                f"is a strict local minimum; " + (f"{proof}; " if proof else "") + search)
    else:
        cert = search
    return ContactSolution(
        feature=feature, criterion="minimum_zone",
        parameters={"center": [s for s, _ in centre], "radius": radius[0], "zone": zone[0]},
        bounds={"center": [b for _, b in centre], "radius": radius[1], "zone": zone[1]},
        optimality=optimality, contacts=tuple(contacts),
        multipliers=mults, margin=margin, certificate=cert, warnings=tuple(warnings) + tuple(extra_warnings),
    )
