"""A numerical error or a different answer: what the relative objective excess says about a result.

The objective excess x = (E_T − E_R)/E_R is relative: E = Σ d_i², the sum of
the squared orthogonal distances (the criterion's), E_R the minimum.  For a
least-squares minimum with noise σ in the data, E_R ≈ (n − p)σ² and the
reference's covariance is σ²H⁻¹ with H = JᵀJ, so a result displaced by δ from
the minimiser has E_T − E_R ≈ δᵀHδ = σ²·δᵀΣ⁻¹δ: the excess times the degrees
of freedom, χ² = x·(n − p), is the squared Mahalanobis length of the
displacement in units of the noise's standard deviation.

* χ² ≤ :data:`CHI2_DIFFERENT` (the result within five standard deviations of
  the minimiser): a **near-minimiser of the same objective** — its deviation is
  a numerical error (stopping early, rounding, conditioning), whatever its size
  beside an MPE;
* χ² above it: a **different answer** — the result minimises something else
  (another criterion, an algebraic fit), sits in another local minimum, or is
  an unrefined model (a RANSAC sample), and its deviation is not a numerical
  error of this fit.

No judgement when E_R is 0 (exact data: every deviation is infinitely many
standard deviations) or the excess is unknown.

References
----------
Seed 000 §2.3 (the covariance σ²H⁻¹); NIST StRD, "Certification Method &
Definitions" (residual sum of squares and degrees of freedom).
"""
from __future__ import annotations

from mpmath import mp

__all__ = ["NUMERICAL_ERROR", "DIFFERENT_ANSWER", "CHI2_DIFFERENT", "FREE_PARAMETERS", "deviation_kind"]

NUMERICAL_ERROR = "numerical error"
DIFFERENT_ANSWER = "different answer"
#: χ² = excess·(n − p) above which the result is no near-minimiser: five standard deviations
CHI2_DIFFERENT = 25
#: free parameters of each feature's fit (its minimal parameterisation)
FREE_PARAMETERS = {"sphere": 4, "circle2d": 3, "circle3d": 6, "line2d": 2, "line3d": 4, "plane": 3,
                   "cylinder": 5, "cone": 6, "torus": 7, "paraboloid": 6,
                   "ellipse": 5, "ellipsoid": 9}


def deviation_kind(feature: str, excess, reference_objective, n_points: int, known: int = 0):
    """(kind, sentence) for a result's objective excess, or (None, None) when it cannot be told.

    ``known`` counts the parameters held fixed (a known radius).
    """
    dof = n_points - FREE_PARAMETERS.get(feature, 0) + known
    if excess is None or not mp.isfinite(excess) or not reference_objective > 0 or dof < 1:
        return None, None
    chi2 = max(excess, 0) * dof
    x = mp.nstr(excess, 3)
    if chi2 <= CHI2_DIFFERENT:
        return NUMERICAL_ERROR, (
            f"The result is a near-minimiser of the same objective: its sum of squared distances exceeds the "
            f"reference's by {x} (relative), what a displacement of {mp.nstr(mp.sqrt(chi2), 2)} noise standard "
            f"deviations from the minimum gives, so its deviation is a numerical error (or that of another "
            f"criterion agreeing with this one within the noise), not a different answer.")
    return DIFFERENT_ANSWER, (
        f"The result is a different answer, not a numerical error of this fit: its sum of squared distances "
        f"exceeds the reference's by {x} (relative), what a displacement of {mp.nstr(mp.sqrt(chi2), 2)} noise "
        f"standard deviations from the minimum would give; another criterion, another local minimum or an "
        f"unrefined model (a RANSAC sample) gives such results.")
