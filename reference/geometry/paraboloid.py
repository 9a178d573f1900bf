"""Paraboloid as a height field: z = p1 x² + p2 xy + p3 y² + p4 x + p5 y + p6.

The criterion is ``height`` only: Σ_i (P·Q(x_i, y_i) − z_i)² with
Q(x, y) = (x², xy, y², x, y, 1), vertical offsets along z (seed 002 §9,
eq. 166–169: the normal equations (Σ Q_i Q_iᵀ) P = Σ z_i Q_i).  The fit works
in the frame centred on the exact decimal origin c0 = (cx, cy, cz), where
z − cz = Σ q_k Q_k(x − cx, y − cy); the published ``coefficients`` are those of
the data's own frame, an exact (rational, linear) function of q:

    p1 = q1, p2 = q2, p3 = q3,
    p4 = q4 − 2 q1 cx − q2 cy,  p5 = q5 − q2 cx − 2 q3 cy,
    p6 = q6 + cz + q1 cx² + q2 cx cy + q3 cy² − q4 cx − q5 cy.

The surface is any quadric height field (elliptic, hyperbolic or degenerate
paraboloid, or a plane when p1 = p2 = p3 = 0): the name is seed 002's.
"""
from __future__ import annotations

from flint import fmpq
from mpmath import mp

from .linear_models import LinearModel

__all__ = ["Paraboloid", "FEATURE"]


class Paraboloid(LinearModel):
    name = "paraboloid"
    criterion = "height"
    dim = 3
    n_params = 6
    min_points = 6
    canonical_shape = {"coefficients": 6}
    position_entries = ()
    direction_entry = None
    noise_coordinates = (2,)
    target_noise_only = True
    residual_text = "vertical offset (along z)"
    degenerate_sentence = ("the points' (x, y) lie on one conic (or fewer than six are distinct), so the six "
                           "coefficients of z as a quadratic in x and y are not determined")

    def design(self, x):
        u, v, z = x
        return [u * u, u * v, v * v, u, v, fmpq(1)], z

    @staticmethod
    def _frame_matrix(cx, cy):
        """L with p = L q + (0, …, 0, cz): the coefficients in the data's frame from the centred ones."""
        return [
            [1, 0, 0, 0, 0, 0],
            [0, 1, 0, 0, 0, 0],
            [0, 0, 1, 0, 0, 0],
            [-2 * cx, -cy, 0, 1, 0, 0],
            [0, -cx, -2 * cy, 0, 1, 0],
            [cx * cx, cx * cy, cy * cy, -cx, -cy, 1],
        ]

    def canonical_exact(self, theta, c0):
        cx, cy, cz = c0
        L = self._frame_matrix(cx, cy)
        p = [sum((L[i][j] * theta[j] for j in range(6)), fmpq(0)) for i in range(6)]
        p[5] += cz
        return {"coefficients": p}

    def canonical_jacobian(self, theta, exact, c0):
        # constant, L: the map is linear in q (its entries rounded once at the working precision)
        cx, cy = (mp.mpf(int(c.p)) / int(c.q) for c in c0[:2])
        return [[mp.mpf(e) for e in row] for row in self._frame_matrix(cx, cy)]


FEATURE = Paraboloid()
