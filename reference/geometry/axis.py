"""Hopp's singularity-free minimal representation of axes and directions.

An oriented axis is given by two angles and two location coordinates
(seed 001, Hopp, section "A Better Representation"):

* **φ-θ mode** (pole +z), eq. (6), (10)–(12):

  .. math::
     n = (\\cos\\phi\\sin\\theta, \\sin\\phi\\sin\\theta, \\cos\\theta),\\quad
     x' = (\\cos\\phi\\cos\\theta, \\sin\\phi\\cos\\theta, -\\sin\\theta),\\quad
     y' = (-\\sin\\phi, \\cos\\phi, 0),\\quad a = e\\,x' + f\\,y'.

* **ξ-η mode** (pole +x), eq. (8), (13)–(15): the same construction after the
  cyclic relabelling of coordinates (x, y, z) → (y, z, x), so that
  ``n = (cos η, cos ξ sin η, sin ξ sin η)`` and ``a = g x'' + h y''``.

``a`` is the axis point nearest the fixed origin of the frame (the data
centroid, since fits work in centred coordinates), so (a, n) is a minimal,
non-redundant description.  The mode switches, with Hopp's well-separated
thresholds, when the declination comes within 30° of the current pole
(sin < 0.5); right after a switch the other mode's sine is at least 0.866.

The derivatives of n and a with respect to the four parameters (seed 001,
Appendix, eq. (16)–(17)) and their second derivatives are given here once;
every feature composes them with its own distance derivatives by the chain
rule.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = [
    "PHI_THETA",
    "XI_ETA",
    "SWITCH_SINE",
    "orientation",
    "orientation_derivatives",
    "axis_derivatives",
    "angles_from_direction",
    "choose_mode",
    "needs_switch",
]

PHI_THETA = "phi-theta"
XI_ETA = "xi-eta"
SWITCH_SINE = 0.5

# ξ-η mode is φ-θ mode in relabelled coordinates: world = _PERM @ local.
_PERM = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]])


def _to_world(mode, v):
    """Map a local (φ-θ frame) 3-vector to world coordinates for ``mode``."""
    if mode == PHI_THETA:
        return v
    return [v[2], v[0], v[1]]


def _to_local(mode, v):
    if mode == PHI_THETA:
        return v
    return [v[1], v[2], v[0]]


def orientation(mode, t1, t2, B):
    """Return (n, x', y') as three lists of three backend scalars.

    ``t1, t2`` are (φ, θ) in φ-θ mode and (ξ, η) in ξ-η mode.
    """
    s1, c1, s2, c2 = _trig(t1, t2, B)
    zero = B.number(0)
    n = [c1 * s2, s1 * s2, c2]
    xp = [c1 * c2, s1 * c2, -s2]
    yp = [-s1, c1, zero]
    return _to_world(mode, n), _to_world(mode, xp), _to_world(mode, yp)


def _trig(t1, t2, B):
    arr = np.array([t1, t2], dtype=B.dtype)
    s = B.sin(arr)
    c = B.cos(arr)
    return s[0], c[0], s[1], c[1]


def orientation_derivatives(mode, t1, t2, B):
    """Unit direction n(t1, t2) with its first and second derivatives.

    Returns ``n`` (3), ``dn`` (3×2), ``d2n`` (3×2×2) as object/float arrays.
    From seed 001 eq. (16): ∂n/∂φ = sin θ · y', ∂n/∂θ = x'.
    """
    s1, c1, s2, c2 = _trig(t1, t2, B)
    zero = B.number(0)
    n = [c1 * s2, s1 * s2, c2]
    d1 = [-s1 * s2, c1 * s2, zero]
    d2 = [c1 * c2, s1 * c2, -s2]
    d11 = [-c1 * s2, -s1 * s2, zero]
    d12 = [-s1 * c2, c1 * c2, zero]
    d22 = [-c1 * s2, -s1 * s2, -c2]
    n = np.array(_to_world(mode, n), dtype=B.dtype)
    dn = np.array([_to_world(mode, d1), _to_world(mode, d2)], dtype=B.dtype).T
    d2n = np.empty((3, 2, 2), dtype=B.dtype)
    d2n[:, 0, 0] = _to_world(mode, d11)
    d2n[:, 0, 1] = d2n[:, 1, 0] = _to_world(mode, d12)
    d2n[:, 1, 1] = _to_world(mode, d22)
    return n, dn, d2n


def axis_derivatives(mode, q, B):
    """Axis point a and direction n from q = (t1, t2, e, f), with derivatives.

    Returns ``a, n`` (3 each), ``da, dn`` (3×4) and ``d2a, d2n`` (3×4×4),
    the derivatives with respect to (t1, t2, e, f).  Seed 001 eq. (11), (17).
    """
    t1, t2, e, f = q
    s1, c1, s2, c2 = _trig(t1, t2, B)
    zero = B.number(0)
    L = lambda v: np.array(_to_world(mode, v), dtype=B.dtype)  # noqa: E731
    n = [c1 * s2, s1 * s2, c2]
    xp = [c1 * c2, s1 * c2, -s2]
    yp = [-s1, c1, zero]
    # derivatives of x' and y' (seed 001 eq. 16, written out by component)
    xp_1 = [-s1 * c2, c1 * c2, zero]          # = cos θ · y'
    xp_2 = [-c1 * s2, -s1 * s2, -c2]          # = -n
    xp_11 = [-c1 * c2, -s1 * c2, zero]
    xp_12 = [s1 * s2, -c1 * s2, zero]
    xp_22 = [-c1 * c2, -s1 * c2, s2]          # = -x'
    yp_1 = [-c1, -s1, zero]
    yp_11 = [s1, -c1, zero]
    _, dn2, d2n2 = orientation_derivatives(mode, t1, t2, B)
    dn = B.zeros((3, 4))
    dn[:, 0:2] = dn2
    d2n = B.zeros((3, 4, 4))
    d2n[:, 0:2, 0:2] = d2n2
    a = e * L(xp) + f * L(yp)
    da = B.zeros((3, 4))
    da[:, 0] = e * L(xp_1) + f * L(yp_1)
    da[:, 1] = e * L(xp_2)
    da[:, 2] = L(xp)
    da[:, 3] = L(yp)
    d2a = B.zeros((3, 4, 4))
    d2a[:, 0, 0] = e * L(xp_11) + f * L(yp_11)
    d2a[:, 0, 1] = d2a[:, 1, 0] = e * L(xp_12)
    d2a[:, 1, 1] = e * L(xp_22)
    d2a[:, 0, 2] = d2a[:, 2, 0] = L(xp_1)
    d2a[:, 1, 2] = d2a[:, 2, 1] = L(xp_2)
    d2a[:, 0, 3] = d2a[:, 3, 0] = L(yp_1)
    return a, L(n), da, dn, d2a, d2n


def angles_from_direction(mode, n):
    """Inverse of eq. (6)/(8) in float64: the two angles of a direction."""
    u = np.asarray(n, dtype=float)
    u = u / np.linalg.norm(u)
    lx, ly, lz = _to_local(mode, list(u))
    t2 = math.atan2(math.hypot(lx, ly), lz)
    t1 = math.atan2(ly, lx)
    return t1, t2


def location_from_point(mode, n, point):
    """Inverse of eq. (12)/(15): (e, f) of the axis point nearest the origin."""
    t1, t2 = angles_from_direction(mode, n)
    from ..numerics.arith import F64

    nn, xp, yp = orientation(mode, t1, t2, F64)
    p = np.asarray(point, dtype=float)
    return float(np.dot(p, xp)), float(np.dot(p, yp))


def mode_sine(mode, n) -> float:
    """sin of the declination from the pole of ``mode``."""
    u = np.asarray(n, dtype=float)
    u = u / np.linalg.norm(u)
    pole = u[2] if mode == PHI_THETA else u[0]
    return math.sqrt(max(0.0, 1.0 - pole * pole))


def choose_mode(n) -> str:
    """The mode whose pole is farthest from ``n`` (seed 001, Fitting Considerations)."""
    return PHI_THETA if mode_sine(PHI_THETA, n) >= mode_sine(XI_ETA, n) else XI_ETA


def needs_switch(mode, n) -> bool:
    """True when ``n`` has come within 30° of the pole of ``mode``."""
    return mode_sine(mode, n) < SWITCH_SINE


def other(mode) -> str:
    return XI_ETA if mode == PHI_THETA else PHI_THETA
