"""Shared checks for range-data sphere fits (the scanned suite and the directional cusp tests)."""
from __future__ import annotations

import numpy as np
from mpmath import mp


def assert_sensitivities_predict_refits(points, sensitivity_rows, refit, cases):
    """Published ∂(centre, radius)/∂(d, φ, θ) agree with central differences of certified refits.

    ``refit(rows)`` returns the fitted (cx, cy, cz, r) as mpf; ``cases`` lists
    (point index, column, step h as a decimal string): the reading is moved by
    ±h and the difference quotient compared to 1e-3.
    """
    for i, k, h in cases:
        moved = []
        for sign in (1, -1):
            rows = [list(r) for r in points]
            rows[i][k] = mp.nstr(mp.mpf(rows[i][k]) + sign * mp.mpf(h), 30)
            moved.append(refit(rows))
        got = np.array([float(x) for x in (moved[0] - moved[1]) / (2 * mp.mpf(h))])
        want = np.array([float(sensitivity_rows[i][c][k]) for c in range(4)])
        assert np.allclose(got, want, rtol=1e-3, atol=1e-3 * np.max(np.abs(want))), (i, k, got, want)
