"""Datasets for the exact criteria of seed 002: ``height``, ``squared_lengths``, ``quadratic_coefficients``.

For these criteria the minimiser of any point set is computed exactly
(:mod:`reference.fitting.linear`, :mod:`reference.fitting.eigen`), so no
null-space construction is needed to know it:

1. noisy points are constructed at :data:`.generate.CONSTRUCTION_DIGITS`
   digits — for lines, planes, circles and spheres by the orthogonal
   construction of :func:`.generate.construct` (the same feet, extents and
   noise as the orthogonal datasets of the same design; its minimiser is
   irrelevant here), for the paraboloid by :func:`construct_paraboloid`;
2. the **truth** (``design.true_parameters``) is the criterion's exact
   minimiser of the *unrounded* points (50 significant digits), written with
   40 digits;
3. the points are rounded to the design's decimals and the **reference** is
   the certified exact minimiser of exactly those rounded points.

The reference differs from the truth by the effect of rounding the
coordinates alone.

Height data must be a graph: line directions and plane normals are taken
from orientations that keep the slopes moderate (:data:`HEIGHT_ORIENTATIONS`),
never the vertical ones of the orthogonal suites.

References
----------
seed 002 (Eberly, least-squares fitting) §3 (height fields), §5.2–5.3 (squared
lengths, quadratic coefficients), §9 (paraboloid, eq. 166–169).
"""
from __future__ import annotations

import math

import numpy as np
from mpmath import mp

from ..errors import GenerationError
from ..fitting.fit import fit
from ..numerics.numbers import decimals_for, fixed

__all__ = ["HEIGHT_ORIENTATIONS", "construct_paraboloid", "exact_document", "GENERATOR_NAME"]

#: orientations whose line (2D: the direction) or plane (the normal) is a graph over x (x, y)
HEIGHT_ORIENTATIONS = {"line2d": ("x", "xy45"), "plane": ("z", "xz45", "yz45", "xyz")}
GENERATOR_NAME = "reference.datasets.exact (the criterion's exact minimiser of the unrounded points)"
TRUTH_DIGITS = 40


def construct_paraboloid(design, dps: int):
    """Noisy points (mp lists) of z = q(x, y) over a rectangle, at ``dps`` digits.

    The rectangle is ``size`` by ``aspect·size``, centred ``position`` from the
    origin in a random direction and rolled by a random angle; in its local
    coordinates (u, v) the surface is z0 + c·(a1 u² + a2 u v + a3 v²)/size +
    s1 u + s2 v, with ``curvature`` = c and a, s drawn in [−1, 1] (the height
    varies by about c·size/4 over the rectangle); the noise is Gaussian along z,
    of rms ``residual``·size.
    """
    rng = np.random.default_rng(design.seed)
    n = design.n_points
    with mp.workdps(dps):
        where = rng.standard_normal(3)
        roll = float(rng.uniform(0, 2 * math.pi))
        a = [mp.mpf(float(x)) for x in rng.uniform(-1, 1, 3)]
        s = [mp.mpf(float(x)) for x in rng.uniform(-1, 1, 2)]
        uu, vv = rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n)
        noise = rng.standard_normal(n)
        size, aspect = mp.mpf(design.size), mp.mpf(design.aspect)
        w = [mp.mpf(float(x)) for x in where]
        norm = mp.sqrt(sum(x * x for x in w))
        origin = [mp.mpf(design.position) * x / norm for x in w]
        c, sn = mp.cos(roll), mp.sin(roll)
        k = mp.mpf(design.curvature) / size
        level = mp.mpf(design.residual) * size
        rms = mp.sqrt(sum(mp.mpf(float(e)) ** 2 for e in noise) / n) if n else mp.one
        pts = []
        for i in range(n):
            u, v = mp.mpf(float(uu[i])) * size, mp.mpf(float(vv[i])) * size * aspect
            z = k * (a[0] * u * u + a[1] * u * v + a[2] * v * v) + s[0] * u + s[1] * v
            z += level * mp.mpf(float(noise[i])) / rms if design.residual else 0
            x, y = c * u - sn * v, sn * u + c * v
            pts.append([origin[0] + x, origin[1] + y, origin[2] + z])
    return pts


def _constructed_points(design, dps):
    """The design's unrounded points (mp, ``dps`` digits) and the construction's own size."""
    from .generate import Design, construct

    if design.feature == "paraboloid":
        return construct_paraboloid(design, dps), mp.mpf(design.size)
    geometric = Design(**{**design.__dict__, "criterion": "orthogonal"})
    con = construct(geometric, dps)
    return con.points, mp.mpf(design.size)


def _strings(points, places):
    return [[fixed(x, places) for x in p] for p in points]


def exact_document(design, *, id: str, suite: str, difficulty: str, digits: int = 30) -> dict:
    """The dataset document of a design of an exact criterion (see the module docstring)."""
    from .dataset_file import document
    from .generate import CONSTRUCTION_DIGITS, GENERATOR_VERSION, UNROUNDED_DIGITS, describe

    design.validate()
    with mp.workdps(CONSTRUCTION_DIGITS):
        points, size = _constructed_points(design, CONSTRUCTION_DIGITS)
        big = max(abs(x) for p in points for x in p) or mp.one
        unrounded_places = max(decimals_for(big, UNROUNDED_DIGITS), decimals_for(size, UNROUNDED_DIGITS + 10))
        unrounded = _strings(points, unrounded_places)
        pts = _strings(points, design.decimals) if design.decimals is not None else unrounded
    truth = fit(design.feature, unrounded, criterion=design.criterion, digits=TRUTH_DIGITS)
    result = fit(design.feature, pts, criterion=design.criterion, digits=digits)
    for what, r in (("truth", truth), ("reference", result)):
        if r.status != "certified":
            raise GenerationError(f"dataset {id}: the {what} fit is {r.status} ({r.message})")
    design_doc = design.to_dict()
    design_doc["generator"] = GENERATOR_NAME
    design_doc["generator_version"] = GENERATOR_VERSION
    design_doc["construction_digits"] = CONSTRUCTION_DIGITS
    design_doc["true_parameters"] = truth.parameters
    design_doc["true_rms_residual"] = truth.rms_residual
    return document(id, suite, result, pts, difficulty=difficulty, description=describe(design), design=design_doc)
