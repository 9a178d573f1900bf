"""Maps from internal parameters q to naive parameters v, with derivatives.

Each builder returns ``(v, M, T)``: the naive vector (a list of backend
scalars), ``M = ∂v/∂q`` (k×p) and ``T = ∂²v/∂q²`` (k×p×p); M and T are
``None`` when ``order`` does not ask for them.
"""
from __future__ import annotations

import numpy as np

from . import axis as hopp

__all__ = ["identity_chart", "hopp_axis_chart", "center_normal_chart", "plane_chart", "line2d_chart"]


def identity_chart(q, B, order):
    """Sphere and 2D circle: the internal parameters are the naive ones."""
    p = len(q)
    v = list(q)
    if order == 0:
        return v, None, None
    M = B.zeros((p, p))
    for i in range(p):
        M[i, i] = B.number(1)
    return v, M, B.zeros((p, p, p))


def hopp_axis_chart(q, mode, n_extras, B, order):
    """q = (t1, t2, e, f, extras…) → v = (a, n, extras…): seed 001 eq. (10)–(17)."""
    a, n, da, dn, d2a, d2n = hopp.axis_derivatives(mode, q[:4], B)
    v = list(a) + list(n) + list(q[4:])
    if order == 0:
        return v, None, None
    p = 4 + n_extras
    k = 6 + n_extras
    M = B.zeros((k, p))
    M[0:3, 0:4] = da
    M[3:6, 0:4] = dn
    for j in range(n_extras):
        M[6 + j, 4 + j] = B.number(1)
    T = B.zeros((k, p, p))
    T[0:3, 0:4, 0:4] = d2a
    T[3:6, 0:4, 0:4] = d2n
    return v, M, T


def center_normal_chart(q, mode, n_extras, B, order):
    """q = (c(3), t1, t2, extras…) → v = (c, n, extras…) for 3D circles and tori."""
    n, dn, d2n = hopp.orientation_derivatives(mode, q[3], q[4], B)
    v = list(q[:3]) + list(n) + list(q[5:])
    if order == 0:
        return v, None, None
    p = 5 + n_extras
    k = 6 + n_extras
    M = B.zeros((k, p))
    for i in range(3):
        M[i, i] = B.number(1)
    M[3:6, 3:5] = dn
    for j in range(n_extras):
        M[6 + j, 5 + j] = B.number(1)
    T = B.zeros((k, p, p))
    T[3:6, 3:5, 3:5] = d2n
    return v, M, T


def plane_chart(q, mode, B, order):
    """q = (t1, t2, δ) → v = (a = δ n, n): the plane point nearest the origin."""
    n, dn, d2n = hopp.orientation_derivatives(mode, q[0], q[1], B)
    delta = q[2]
    a = delta * n
    v = list(a) + list(n)
    if order == 0:
        return v, None, None
    M = B.zeros((6, 3))
    M[0:3, 0:2] = delta * dn
    M[0:3, 2] = n
    M[3:6, 0:2] = dn
    T = B.zeros((6, 3, 3))
    T[0:3, 0:2, 0:2] = delta * d2n
    T[0:3, 0:2, 2] = dn
    T[0:3, 2, 0:2] = dn
    T[3:6, 0:2, 0:2] = d2n
    return v, M, T


def line2d_chart(q, B, order):
    """q = (ψ, δ) → v = (a = δ m, m), m = (cos ψ, sin ψ) the line's unit normal.

    The 2D case needs no mode switching (seed 001, Discussion).
    """
    psi, delta = q
    arr = np.array([psi], dtype=B.dtype)
    s, c = B.sin(arr)[0], B.cos(arr)[0]
    m = np.array([c, s], dtype=B.dtype)
    dm = np.array([-s, c], dtype=B.dtype)
    a = delta * m
    v = list(a) + list(m)
    if order == 0:
        return v, None, None
    M = B.zeros((4, 2))
    M[0:2, 0] = delta * dm
    M[0:2, 1] = m
    M[2:4, 0] = dm
    T = B.zeros((4, 2, 2))
    T[0:2, 0, 0] = -delta * m
    T[0:2, 0, 1] = dm
    T[0:2, 1, 0] = dm
    T[2:4, 0, 0] = -m
    return v, M, T
