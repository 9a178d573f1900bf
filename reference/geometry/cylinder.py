"""Cylinder: an axis (point, direction) and a radius; distance ρ − r.

The axis is in Hopp's representation and the radius is the one extra,
q = (t1, t2, e, f, r) (seed 001).  With ρ = √P the distance of a point from
the axis, φ = (√P − r)², whose partials are those of
:func:`reference.geometry.common.radial_partials`:

.. math::
   F_P = \\frac{ρ - r}{ρ}, \\quad F_{PP} = \\frac{r}{2ρ^3}, \\quad
   F_r = -2(ρ - r), \\quad F_{Pr} = -\\frac1ρ, \\quad F_{rr} = 2 .

Starting values (seed 002 §7): for a trial direction W the algebraic
criterion Σ(r_i² − r²)² is minimised in closed form over the centre
(eq. (130)) and the squared radius (eq. (117)); what remains is a function
G(W) of the direction alone (eq. (132), evaluated through the precomputed
moments of eq. (133)–(137)).  G is sampled on a hemisphere grid, its lowest
separate basins are refined, and each gives a start; the eigenvectors of
the scatter matrix (§7.6) give three more.  Unlike the scatter, the grid
search finds the axis of short cylinders and of partial arcs.

References
----------
seed 002 §7.1–7.7, eq. (111)–(137);
seed 001, "A Better Representation" and "Experiments" (cylinders fitted in
Hopp's representation, both modes exercised).
"""
from __future__ import annotations

import math

import numpy as np

from .common import AxisFeature, check_rank, principal_axes, radial_partials, require_points
from .charts import hopp_axis_chart

__all__ = ["Cylinder", "FEATURE", "eberly_moments", "eberly_G", "profile_circles", "direction_search",
           "cylinder_for_direction", "cylinder_starts"]

# (i, j) of the upper-triangular entries of P = I − WWᵀ in the order of eq. (134)
_UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def eberly_moments(X: np.ndarray):
    """The direction-independent sums of seed 002 eq. (133)–(136) for points X.

    Returns (mean, mu, F0, F1, F2) with the points taken relative to their mean.
    """
    mean = X.mean(axis=0)
    Y = X - mean
    x, y, z = Y[:, 0], Y[:, 1], Y[:, 2]
    xi = np.stack([x * x, 2 * x * y, 2 * x * z, y * y, 2 * y * z, z * z], axis=1)
    mu = xi.mean(axis=0)
    delta = xi - mu
    n = Y.shape[0]
    F0 = Y.T @ Y / n
    F1 = Y.T @ delta / n
    F2 = delta.T @ delta / n
    return mean, mu, F0, F1, F2


def eberly_G(W: np.ndarray, moments):
    """G(W), the centre P·C and r² for every unit row of W (m×3): seed 002 eq. (137).

    The centre is relative to the points' mean.
    """
    _, mu, F0, F1, F2 = moments
    W = np.atleast_2d(W)
    m = W.shape[0]
    P = np.eye(3)[None, :, :] - W[:, :, None] * W[:, None, :]
    S = np.zeros((m, 3, 3))
    S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -W[:, 2], W[:, 1], -W[:, 0]
    S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = W[:, 2], -W[:, 1], W[:, 0]
    A = P @ F0 @ P
    Ahat = S @ A @ S.transpose(0, 2, 1)
    tr = np.einsum("mij,mji->m", Ahat, A)
    with np.errstate(divide="ignore", invalid="ignore"):
        Q = Ahat / tr[:, None, None]
    p = np.stack([P[:, i, j] for i, j in _UPPER], axis=1)
    alpha = p @ F1.T
    beta = np.einsum("mij,mj->mi", Q, alpha)
    G = (np.einsum("mi,ij,mj->m", p, F2, p) - 4 * np.einsum("mi,mi->m", alpha, beta)
         + 4 * np.einsum("mi,ij,mj->m", beta, F0, beta))
    r2 = p @ mu + np.einsum("mi,mi->m", beta, beta)
    G = np.where(np.isfinite(G) & (tr > 0), G, np.inf)
    return G, beta, r2


def _unit(s0, s1):
    return np.stack([np.cos(s0) * np.sin(s1), np.sin(s0) * np.sin(s1), np.cos(s1)], axis=-1)


def _perpendicular_frames(W):
    """Unit U, V with (U, V, W) right-handed orthonormal, one per row of W."""
    a = np.where(np.abs(W[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    U = np.cross(W, a)
    U /= np.linalg.norm(U, axis=1)[:, None]
    return U, np.cross(W, U)


def profile_circles(W, beta, r2, Y, iterations: int = 8):
    """The orthogonal criterion minimised over centre and radius, one per direction.

    For each direction W the points are projected on the plane normal to it
    and a circle is fitted to the projections by Gauss-Newton on the
    orthogonal distances, started from the closed-form centre and radius of
    eq. (130) and (117).  Eberly's G ranks directions by the algebraic
    criterion, which favours small radii on noisy partial arcs; this profile of
    Σ(ρ_i − r)² ranks them by the criterion actually fitted.  ``Y`` are the
    points relative to their mean; the centres returned are relative to it too.

    Returns (E, centres (m×3), radii), E = inf where the circle fit failed.
    """
    m = W.shape[0]
    U, V = _perpendicular_frames(W)
    mu, nu = U @ Y.T, V @ Y.T                                    # m×n
    n = mu.shape[1]
    smu, snu = mu.sum(axis=1), nu.sum(axis=1)
    cx, cy = (beta * U).sum(axis=1), (beta * V).sum(axis=1)
    r = np.sqrt(np.maximum(r2, 0.0))
    eye = 1e-12 * np.eye(3)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(iterations):
            dx, dy = mu - cx[:, None], nu - cy[:, None]
            rho = np.sqrt(dx * dx + dy * dy)
            # J = −(dx/ρ, dy/ρ, 1) per point; the normal equations summed by hand, with
            # Σ c_b² = n − Σ c_a², Σ c_a (ρ − r) = Σ dx − r Σ c_a and Σ c_b (ρ − r) = Σ dy − r Σ c_b
            ca = dx / rho
            cb = dy / rho
            sa, sb, saa, sab = ca.sum(1), cb.sum(1), np.einsum("ij,ij->i", ca, ca), np.einsum("ij,ij->i", ca, cb)
            JtJ = np.empty((m, 3, 3))
            JtJ[:, 0, 0], JtJ[:, 1, 1], JtJ[:, 2, 2] = saa, n - saa, n
            JtJ[:, 0, 1] = JtJ[:, 1, 0] = sab
            JtJ[:, 0, 2] = JtJ[:, 2, 0] = sa
            JtJ[:, 1, 2] = JtJ[:, 2, 1] = sb
            JtJ += eye
            Jtr = -np.stack([smu - n * cx - r * sa, snu - n * cy - r * sb, rho.sum(1) - n * r], axis=1)
            ok = np.all(np.isfinite(JtJ), axis=(1, 2)) & np.all(np.isfinite(Jtr), axis=1)
            step = np.zeros((m, 3))
            if np.any(ok):
                step[ok] = -np.linalg.solve(JtJ[ok], Jtr[ok][:, :, None])[:, :, 0]
            cx, cy, r = cx + step[:, 0], cy + step[:, 1], r + step[:, 2]
        rho = np.sqrt((mu - cx[:, None]) ** 2 + (nu - cy[:, None]) ** 2)
        E = ((rho - r[:, None]) ** 2).sum(axis=1)
    E = np.where(np.isfinite(E) & (r > 0), E, np.inf)
    return E, cx[:, None] * U + cy[:, None] * V, np.abs(r)


def _basins(W, score, n_best, separation_deg=15.0):
    """Indices of the lowest scores whose directions are pairwise more than ``separation_deg`` apart."""
    picked = []
    for idx in np.argsort(score):
        if not np.isfinite(score[idx]) or len(picked) == n_best:
            break
        if all(abs(W[idx] @ W[j]) < math.cos(math.radians(separation_deg)) for j in picked):
            picked.append(idx)
    return picked


def _local_grid(w, spacing, k=5):
    """(2k+1)² unit directions within ±spacing (radians) of w."""
    U, V = _perpendicular_frames(w[None, :])
    t = np.linspace(-spacing, spacing, 2 * k + 1)
    A, B = np.meshgrid(t, t)
    D = w[None, :] + A.ravel()[:, None] * U + B.ravel()[:, None] * V
    return D / np.linalg.norm(D, axis=1)[:, None]


def _near(W, centres, radius_deg):
    """Indices of the rows of W within ``radius_deg`` of any of ``centres`` (as undirected axes)."""
    c = np.cos(np.radians(radius_deg))
    return np.flatnonzero(np.max(np.abs(W @ W[centres].T), axis=1) >= c)


def direction_search(X: np.ndarray, n_best: int = 3, n_polar: int = 18, n_azimuth: int = 72,
                     max_points: int = 500, coarse_points: int = 125, moments=None) -> list[dict]:
    """Cylinder starts from a hemisphere grid of directions (seed 002 §7.5, §7.7).

    Every grid direction W gets the closed-form centre and radius of
    eq. (130), (117) and two scores: Eberly's G(W) (eq. (137)) and the
    orthogonal criterion minimised over centre and radius
    (:func:`profile_circles`).  The lowest separate basins of each score are
    refined by rounds of finer local grids, and each gives a start with its
    own centre and radius.  The profile uses at most ``max_points`` evenly
    spaced points, so the search costs O(n) for the moments plus a constant.

    Above ``max_points`` points the profile, which is most of the search's
    cost (directions × points × Gauss-Newton steps), is staged:

    * the grid has as many azimuths per ring as keep the equator's 5°
      spacing (835 directions instead of 1297, whose rings near the pole are
      up to 18 times denser than they need be);
    * the profile is first taken on ``coarse_points`` of the points (5 steps
      from eq. (130), (117)), then on all ``max_points`` only for the grid
      directions within 12° of that coarse profile's 8 lowest separate
      basins, from the coarse circles (4 steps): the 3 basins kept lie among
      those 8 neighbourhoods, whose centres are more than 15° apart, so the
      search returns as many starts;
    * the basins are refined in three rounds of 7 × 7 directions (spacing ÷
      3.5 each round) instead of two of 11 × 11, each round's circles from
      the last round's best (4 steps; eq. (130), (117) where that fails).

    At or below ``max_points`` points the search is the single-stage one.
    ``moments`` are X's :func:`eberly_moments`, when the caller has them.
    """
    mom = eberly_moments(X) if moments is None else moments
    Y = X - mom[0]
    staged = Y.shape[0] > max_points
    if staged:
        Y = Y[np.linspace(0, Y.shape[0] - 1, max_points).astype(int)]
    s1 = (np.arange(n_polar) + 0.5) * (math.pi / 2) / n_polar
    if staged:
        # as many azimuths per ring as keep them n_azimuth-per-turn apart on the equator: the same largest
        # spacing as the full grid, whose rings near the pole are 18 times denser than they need be
        rings = [(t, np.arange(k) * (2 * math.pi) / k)
                 for t in s1 for k in [max(3, int(math.ceil(n_azimuth * math.sin(t))))]]
        S0 = np.concatenate([a for _, a in rings])
        S1 = np.concatenate([np.full(a.shape, t) for t, a in rings])
    else:
        s0 = np.arange(n_azimuth) * (2 * math.pi) / n_azimuth
        S0, S1 = np.meshgrid(s0, s1)
    W = np.vstack([_unit(S0.ravel(), S1.ravel()), [0.0, 0.0, 1.0]])
    G, beta, r2 = eberly_G(W, mom)
    if staged:
        Yc = Y[np.linspace(0, Y.shape[0] - 1, coarse_points).astype(int)]
        coarse, cc, rc = profile_circles(W, beta, r2, Yc, iterations=5)
        near = _near(W, _basins(W, coarse, 8), 12.0)
        # on all max_points from the coarse circles (a few steps), or from eq. (130), (117) where that failed
        warm = np.isfinite(coarse[near])
        b0 = np.where(warm[:, None], cc[near], beta[near])
        rr0 = np.where(warm, rc[near] ** 2, r2[near])
        E = np.full(W.shape[0], np.inf)
        E[near], circles, radii = profile_circles(W[near], b0, rr0, Y, iterations=4)
        best_circle = {int(i): (circles[j], radii[j]) for j, i in enumerate(near)}
        k, rounds, shrink = 3, 3, 3.5
    else:
        E, _, _ = profile_circles(W, beta, r2, Y)
        k, rounds, shrink = 5, 2, 5.0
    spacing = (math.pi / 2) / n_polar
    out = []
    for score_name, score in (("G", G), ("profile", E)):
        basins = _basins(W, score, n_best)
        if score_name == "profile" and staged:
            found = _refine_staged(W, basins, best_circle, Y, mom, spacing, k, rounds, shrink)
        else:
            found = []
            for idx in basins:
                w, h = W[idx], spacing
                for _ in range(rounds):
                    D = _local_grid(w, h, k)
                    g, b, rr = eberly_G(D, mom)
                    if score_name == "G":
                        j = int(np.argmin(g))
                        cand = (b[j], math.sqrt(rr[j]) if rr[j] > 0 else math.nan)
                    else:
                        e, c, r = profile_circles(D, b, rr, Y)
                        j = int(np.argmin(e))
                        cand = (c[j], r[j])
                    w, h = D[j], h / shrink
                found.append((w, cand))
        for w, cand in found:
            if math.isfinite(cand[1]) and cand[1] > 0:
                out.append({"point": mom[0] + cand[0], "direction": w, "radius": float(cand[1])})
    return out


def _refine_staged(W, basins, best_circle, Y, mom, spacing, k, rounds, shrink):
    """The profile basins refined together, one :func:`profile_circles` per round over all their local grids.

    Each basin's circles start from its last round's best circle (its grid
    point's circle in the first round): 4 Gauss-Newton steps, and eq. (130),
    (117) with 8 steps where that fails.  Returns (direction, (centre, radius)) per basin.
    """
    ws = [W[i] for i in basins]
    cands = [best_circle[int(i)] for i in basins]
    h = spacing
    for _ in range(rounds):
        grids = [_local_grid(w, h, k) for w in ws]
        D = np.vstack(grids)
        c0 = np.vstack([np.tile(c, (g.shape[0], 1)) for g, (c, _r) in zip(grids, cands)])
        r0 = np.concatenate([np.full(g.shape[0], r * r) for g, (_c, r) in zip(grids, cands)])
        e, c, r = profile_circles(D, c0, r0, Y, iterations=4)
        bad = ~np.isfinite(e)
        if np.any(bad):
            _, b, rr = eberly_G(D[bad], mom)
            e[bad], c[bad], r[bad] = profile_circles(D[bad], b, rr, Y)
        start = 0
        for i, g in enumerate(grids):
            j = start + int(np.argmin(e[start:start + g.shape[0]]))
            ws[i], cands[i] = D[j], (c[j], r[j])
            start += g.shape[0]
        h /= shrink
    return list(zip(ws, cands))


def cylinder_for_direction(X: np.ndarray, W: np.ndarray, moments=None):
    """Centre (eq. 130) and radius (eq. 117) for a given direction, or None (``moments``: X's, if known)."""
    mom = eberly_moments(X) if moments is None else moments
    W = np.asarray(W, float) / np.linalg.norm(W)
    G, beta, r2 = eberly_G(W[None, :], mom)
    if not (np.isfinite(G[0]) and r2[0] > 0):
        return None
    return {"point": mom[0] + beta[0], "direction": W, "radius": math.sqrt(r2[0])}


class Cylinder(AxisFeature):
    name = "cylinder"
    dim = 3
    n_extras = 1
    n_params = 5
    min_points = 5
    canonical_shape = {"point": 3, "direction": 3, "radius": 0}
    param_names = ("t1", "t2", "e", "f", "r")
    param_kinds = ("angle", "angle", "length", "length", "length")
    direction_entry = "direction"

    def F(self, h, P, ext, B, order):
        return radial_partials(P, ext[0], B, order)

    def signed_distance(self, h, P, ext, B):
        return B.sqrt(P) - ext[0]

    def naive(self, q, chart, B, order):
        return hopp_axis_chart(q, chart.mode, 1, B, order)

    def canonical(self, q, chart, B):
        v, _, _ = hopp_axis_chart(q, chart.mode, 1, B, 0)
        return {"point": list(v[:3]), "direction": list(v[3:6]), "radius": v[6]}

    def from_canonical(self, params, chart):
        q = self.axis_q(params["point"], params["direction"], chart)
        return np.array(q + [float(params["radius"])])

    def check_points(self, X):
        require_points(X, "cylinder", 5)
        check_rank(X, 2, "the points are collinear, so no cylinder is defined")
        check_rank(X, 3, "the points are coplanar, so no cylinder is defined")

    def initial_estimates(self, X):
        return cylinder_starts(X)



def cylinder_starts(X: np.ndarray, n_search: int = 3) -> list[dict]:
    """Cylinder starting values: scatter eigenvectors and Eberly's direction search."""
    _, V = principal_axes(X)
    mom = eberly_moments(X)          # once for all four
    out = []
    for k in (2, 0, 1):
        c = cylinder_for_direction(X, V[:, k], mom)
        if c is not None:
            out.append(c)
    return out + direction_search(X, n_best=n_search, moments=mom)


FEATURE = Cylinder()
