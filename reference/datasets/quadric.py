"""Datasets of the quadratic-form ellipse and ellipsoid (seed 002 §6.1), with an independent 100-digit truth.

1. Noisy points are constructed at :data:`.generate.CONSTRUCTION_DIGITS` digits (:func:`construct_quadric`):
   on an ellipse of semi-axes (size, aspect·size), or an ellipsoid of semi-axes (size, minor_ratio·size,
   aspect·size), over an arc (ellipse) or a cap about a random direction (ellipsoid) of ``extent_deg``,
   rotated by the design's orientation, at ``position`` from the origin, each point moved along its normal by
   Gaussian noise of rms ``residual``·size.
2. The **truth** is the criterion's minimiser of the *unrounded* points computed by :func:`solve_quadratic_form`,
   which shares no code with the fit: Newton's method at 100 digits in mpmath on the unconstrained form
   v = (c, A) (A symmetric), the gradient ∇E = 2 Σ g ∇g written directly, its Jacobian by central differences
   (h = 10⁻⁴⁰), then the semi-axes and axes from mpmath's symmetric eigensolver.
3. The points are rounded to the design's decimals; the **reference** is the certified fit of exactly those
   points, and the generator checks it against :func:`solve_quadratic_form` of the same rounded points: every
   published value must lie within its bound of the independent solution.

References
----------
seed 002 §6 (the ellipse/ellipsoid (x − c)ᵀ R D Rᵀ (x − c) = 1) and §6.1 (the quadratic-form error).
"""
from __future__ import annotations

import math

import numpy as np
from mpmath import mp

from ..errors import GenerationError
from ..numerics.numbers import decimals_for, fixed

__all__ = ["QUADRIC_FEATURES", "construct_quadric", "solve_quadratic_form", "quadric_document", "GENERATOR_NAME"]

QUADRIC_FEATURES = {"ellipse": 2, "ellipsoid": 3}
GENERATOR_NAME = ("reference.datasets.quadric (the criterion's minimiser of the unrounded points by an "
                  "independent 100-digit Newton solve)")
TRUTH_DIGITS = 40


def _rotation(design, rng, d):
    """A float64 rotation for the design's orientation (its major axis along the named direction)."""
    from .generate import ORIENTATIONS_2D  # noqa: F401  (the names the design validated against)

    if d == 2:
        th = {"x": 0.0, "y": math.pi / 2, "xy45": math.pi / 4}.get(design.orientation)
        if th is None:
            th = float(rng.uniform(0, 2 * math.pi))
        return [[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]]
    target = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1), "xy45": (1, 1, 0), "xz45": (1, 0, 1),
              "yz45": (0, 1, 1), "xyz": (1, 1, 1)}.get(design.orientation)
    M = rng.standard_normal((3, 3))
    if target is not None:
        M[:, 0] = target
    Q, Rr = np.linalg.qr(M)
    Q = Q * np.sign(np.diag(Rr))[None, :]
    if np.linalg.det(Q) < 0:
        Q[:, 2] = -Q[:, 2]
    return Q.tolist()


def construct_quadric(design, dps: int):
    """The design's unrounded noisy points (mp lists) at ``dps`` digits."""
    d = QUADRIC_FEATURES[design.feature]
    rng = np.random.default_rng(design.seed)
    n = design.n_points
    R = _rotation(design, rng, d)
    with mp.workdps(dps):
        size = mp.mpf(repr(design.size))
        semi = [size, size * mp.mpf(repr(design.aspect))] if d == 2 else \
            [size, size * mp.mpf(repr(design.minor_ratio)), size * mp.mpf(repr(design.aspect))]
        where = rng.standard_normal(d)
        w = [mp.mpf(float(x)) for x in where]
        norm = mp.sqrt(sum(x * x for x in w))
        centre = [mp.mpf(repr(design.position)) * x / norm for x in w]
        ext = math.radians(design.extent_deg if design.extent_deg is not None else 360.0)
        noise = rng.standard_normal(n)
        rms = math.sqrt(float(np.mean(noise**2))) if n else 1.0
        level = mp.mpf(repr(design.residual)) * size
        if d == 2:
            start = float(rng.uniform(0, 2 * math.pi))
            ts = start + (np.arange(n) + rng.uniform(0.1, 0.9, n)) * ext / n
            units = [[mp.cos(mp.mpf(float(t))), mp.sin(mp.mpf(float(t)))] for t in ts]
        else:
            pole = rng.standard_normal(3)
            pole /= np.linalg.norm(pole)
            units = []
            cos_lim = math.cos(ext / 2)
            while len(units) < n:
                u = rng.standard_normal(3)
                u /= np.linalg.norm(u)
                if ext >= 2 * math.pi or float(u @ pole) >= cos_lim:
                    units.append([mp.mpf(float(x)) for x in u])
        Rm = [[mp.mpf(float(x)) for x in row] for row in R]
        pts = []
        for i, u in enumerate(units):
            loc = [semi[j] * u[j] for j in range(d)]                 # on the surface, principal frame
            nrm = [u[j] / semi[j] for j in range(d)]                 # ∝ the normal there
            nn = mp.sqrt(sum(x * x for x in nrm))
            off = level * mp.mpf(float(noise[i])) / rms if design.residual else 0
            loc = [loc[j] + off * nrm[j] / nn for j in range(d)]
            pts.append([centre[r] + sum(Rm[r][j] * loc[j] for j in range(d)) for r in range(d)])
    return pts


def solve_quadratic_form(points, d: int, start: dict, dps: int = 100, digits: int = 45) -> dict:
    """The minimiser of Σ[(x − c)ᵀ A (x − c) − 1]² by Newton's method on v = (c, A) at ``dps`` digits.

    ``points`` are decimal strings; ``start`` canonical float parameters (``center``, ``semi_axes`` and
    ``axis`` or ``axes``).  Returns canonical parameters as mpf (semi-axes descending, axes oriented with their
    largest component positive), independent of :mod:`reference.geometry.quadric`.
    """
    P = [(j, k) for j in range(d) for k in range(j, d)]
    with mp.workdps(dps):
        X = [[mp.mpf(str(x)) for x in p] for p in points]
        m = [sum(p[j] for p in X) / len(X) for j in range(d)]
        Xc = [[p[j] - m[j] for j in range(d)] for p in X]
        if d == 2:
            ax = [float(x) for x in start["axis"]]
            V = [[ax[0], -ax[1]], [ax[1], ax[0]]]
        else:
            rows = np.array(start["axes"], float).reshape(3, 3)
            V = rows.T.tolist()
        semi = [float(x) for x in start["semi_axes"]]
        A0 = [[sum(V[j][s] * V[k][s] / semi[s] ** 2 for s in range(d)) for k in range(d)] for j in range(d)]
        v = [mp.mpf(float(start["center"][j])) - m[j] for j in range(d)] + [mp.mpf(A0[j][k]) for j, k in P]

        def grad(v):
            c = v[:d]
            A = [[None] * d for _ in range(d)]
            for r, (j, k) in enumerate(P):
                A[j][k] = A[k][j] = v[d + r]
            G = [mp.zero] * len(v)
            for p in Xc:
                y = [p[j] - c[j] for j in range(d)]
                Ay = [mp.fsum(A[j][k] * y[k] for k in range(d)) for j in range(d)]
                g = mp.fsum(y[j] * Ay[j] for j in range(d)) - 1
                for l in range(d):
                    G[l] += 2 * g * (-2 * Ay[l])
                for r, (j, k) in enumerate(P):
                    G[d + r] += 2 * g * y[j] * y[k] * (1 if j == k else 2)
            return G

        h = mp.mpf(10) ** -40
        for _ in range(60):
            G = grad(v)
            J = mp.matrix(len(v), len(v))
            for s in range(len(v)):
                vp, vm = list(v), list(v)
                vp[s] += h
                vm[s] -= h
                Gp, Gm = grad(vp), grad(vm)
                for r in range(len(v)):
                    J[r, s] = (Gp[r] - Gm[r]) / (2 * h)
            step = mp.lu_solve(J, -mp.matrix(G))
            v = [v[i] + step[i] for i in range(len(v))]
            if max(abs(step[i]) for i in range(len(v))) < mp.mpf(10) ** (-(digits + 10)):
                break
        else:
            raise GenerationError("the independent quadratic-form solve did not converge")
        A = mp.matrix(d, d)
        for r, (j, k) in enumerate(P):
            A[j, k] = A[k, j] = v[d + r]
        E, Q = mp.eigsy(A)
        order = sorted(range(d), key=lambda i: E[i])          # smallest eigenvalue = largest semi-axis
        semi_axes = [1 / mp.sqrt(E[i]) for i in order]
        dirs = []
        for i in order:
            col = [Q[j, i] for j in range(d)]
            big = max(range(d), key=lambda j: abs(col[j]))
            if col[big] < 0:
                col = [-x for x in col]
            dirs.append(col)
        out = {"center": [v[j] + m[j] for j in range(d)], "semi_axes": semi_axes}
        if d == 2:
            out["axis"] = dirs[0]
        else:
            out["axes"] = [x for row in dirs for x in row]
        return out


def _strings(points, places):
    return [[fixed(x, places) for x in p] for p in points]


def check_within_bounds(result, independent: dict, what: str) -> None:
    """Raise unless every published value lies within its bound of the independent solution."""
    for key, val in result.parameters.items():
        vals = val if isinstance(val, list) else [val]
        bnds = result.bounds[key] if isinstance(val, list) else [result.bounds[key]]
        ind = independent[key] if isinstance(independent[key], list) else [independent[key]]
        for s, b, x in zip(vals, bnds, ind):
            if abs(mp.mpf(s) - x) > mp.mpf(b):
                raise GenerationError(f"{what}: {key} = {s} is {mp.nstr(abs(mp.mpf(s) - x), 3)} from the "
                                      f"independent solution, beyond its bound {b}")


def quadric_document(design, *, id: str, suite: str, difficulty: str, digits: int = 30) -> dict:
    """The dataset document of a quadratic-form ellipse or ellipsoid design (see the module docstring)."""
    from ..fitting.fit import fit
    from .dataset_file import document
    from .generate import CONSTRUCTION_DIGITS, GENERATOR_VERSION, UNROUNDED_DIGITS, describe

    design.validate()
    d = QUADRIC_FEATURES[design.feature]
    with mp.workdps(CONSTRUCTION_DIGITS):
        points = construct_quadric(design, CONSTRUCTION_DIGITS)
        big = max(abs(x) for p in points for x in p) or mp.one
        places = max(decimals_for(big, UNROUNDED_DIGITS), decimals_for(mp.mpf(design.size), UNROUNDED_DIGITS + 10))
        unrounded = _strings(points, places)
        pts = _strings(points, design.decimals) if design.decimals is not None else unrounded
    result = fit(design.feature, pts, criterion=design.criterion, digits=digits)
    if result.status != "certified":
        raise GenerationError(f"dataset {id}: the reference fit is {result.status} ({result.message})")
    start = {k: (np.array([float(x) for x in v]) if isinstance(v, list) else float(v))
             for k, v in result.parameters.items()}
    with mp.workdps(100):
        check_within_bounds(result, solve_quadratic_form(pts, d, start), f"dataset {id}")
        truth = solve_quadratic_form(unrounded, d, start)
        true_params = {k: [mp.nstr(x, TRUTH_DIGITS, strip_zeros=False) for x in v] for k, v in truth.items()}
    design_doc = design.to_dict()
    design_doc["generator"] = GENERATOR_NAME
    design_doc["generator_version"] = GENERATOR_VERSION
    design_doc["construction_digits"] = CONSTRUCTION_DIGITS
    design_doc["true_parameters"] = true_params
    return document(id, suite, result, pts, difficulty=difficulty, description=describe(design), design=design_doc)
