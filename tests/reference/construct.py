"""Helpers for constructed data with known answers (shared by the circle3d and torus tests)."""
from __future__ import annotations

import numpy as np


def quaternion_matrix(a, b, c, d):
    """Integer M with M / (a² + b² + c² + d²) a rotation, so rational data stay exact decimals."""
    return np.array([
        [a*a + b*b - c*c - d*d, 2*(b*c - a*d), 2*(b*d + a*c)],
        [2*(b*c + a*d), a*a - b*b + c*c - d*d, 2*(c*d - a*b)],
        [2*(b*d - a*c), 2*(c*d + a*b), a*a - b*b - c*c + d*d],
    ], dtype=object)


def frame(normal):
    """Unit normal n and an orthonormal pair (u, w) spanning the plane normal to it."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    t = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(n, t)
    u /= np.linalg.norm(u)
    return n, u, np.cross(n, u)
