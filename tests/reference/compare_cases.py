"""Constructed references, points and submissions for the comparison tests.

Geometry is built in mpmath at 60 digits and written with 45 decimal places, so that a constructed submission's exact measure is known to far
below any bound under test.
"""
from __future__ import annotations

from contextlib import contextmanager

import numpy as np
from mpmath import mp

from reference.compare import measures as M
from reference.compare import prepare
from reference.compare.submission import parse_reference, parse_submission
from reference.numerics.numbers import fixed

DIGITS = 45


def s(x, digits=DIGITS):
    """``x`` written with ``digits`` decimal places (so its quantization is ½·10^-digits)."""
    with mp.workdps(digits + 20):
        return fixed(mp.mpf(x), digits)


def strs(params, digits=DIGITS):
    return {k: ([s(x, digits) for x in v] if isinstance(v, (list, tuple, np.ndarray)) else s(v, digits))
            for k, v in params.items()}


def ref_block(params, bound="0"):
    """A reference block with the given canonical parameters and a uniform bound."""
    p = strs(params)
    b = {k: ([bound] * len(v) if isinstance(v, list) else bound) for k, v in p.items()}
    return {"parameters": p, "bounds": b}


def sub(feature, params, digits=DIGITS, **extra):
    doc = {"feature": feature, "parameters": strs(params, digits)}
    doc.update(extra)
    return doc


def rot_y(v, a):
    """Rotate a 3-vector by angle a about the y axis (mp)."""
    c, sn = mp.cos(a), mp.sin(a)
    return [c * v[0] + sn * v[2], v[1], -sn * v[0] + c * v[2]]


def cylinder_points(r, L, n=24, seed=0, offset=(0, 0, 0)):
    """Points on the z-axis cylinder of radius r with z spanning exactly [0, L]."""
    rng = np.random.default_rng(seed)
    ang = rng.uniform(0, 2 * np.pi, n)
    z = np.concatenate([[0.0, L], rng.uniform(0, L, n - 2)])
    return [[f"{r * np.cos(t) + offset[0]:.5f}", f"{r * np.sin(t) + offset[1]:.5f}", f"{zz + offset[2]:.5f}"]
            for t, zz in zip(ang, z)]


def sphere_points(c, r, n=20, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.standard_normal((n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    return [[f"{x:.5f}" for x in np.asarray(c, float) + r * row] for row in d]


@contextmanager
def geometries(feature, ref, subm, pts, digits, coordinates="cartesian"):
    """Within ``digits`` of mpmath: the prepared points, the arithmetic, and R's and T's geometry (centred frame)."""
    with mp.workdps(digits):
        P = prepare(feature, pts, coordinates=coordinates)
        B = M.Arith(mp)
        yield (P, B, M.geometry(parse_reference(feature, ref), B, P.c0, False),
               M.geometry(parse_submission(feature, subm), B, P.c0, False))
