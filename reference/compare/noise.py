"""The submission's numerical deviation beside the measurement's own uncertainty.

A reference pair carries the covariance of its parameters propagated from the
data's noise (seed 000 §2.3: cov = σ² Σ S_i S_iᵀ over the noisy coordinates;
for range data from a scanner, the ranges alone).  Scoring a submission gives
its numerical deviation from the reference.  Set side by side, the two say
whether the software's numerical error matters compared with what the
measurement itself cannot resolve: a deviation far below the standard
uncertainty from the noise is irrelevant to the user of the measurement, one
near or above it is not.

For a measure m with deviation δ and noise standard uncertainty u_noise,

.. math::
   \\rho = |δ| / u_{\\mathrm{noise}}, \\qquad
   \\sqrt{u_{\\mathrm{noise}}^2 + δ^2} = u_{\\mathrm{noise}} \\sqrt{1 + \\rho^2},

so that, counted as an extra error in quadrature, the software's deviation
enlarges the combined standard uncertainty by the factor √(1 + ρ²) − 1
(0.5 % at ρ = 0.1).  u_noise per measure:

* ``separation`` of centres (sphere, circles, torus): the standard deviation of
  the noise-driven centre displacement along the deviation,
  :math:`u = \\sqrt{e^T Σ_c e}`, e = (c_T − c_R)/‖c_T − c_R‖, Σ_c the centre's
  covariance (along the direction of largest variance when c_T = c_R).  Range
  data give strongly anisotropic Σ_c (the centre is better determined along the
  line of sight than across it), so the direction matters;
* ``radius_difference`` (sphere, circles, cylinder; the torus's major radius)
  and ``minor_radius_difference``: :math:`u = \\sqrt{Σ_{rr}}`; a radius held at
  a known value has none.

Tilts, axis and plane separations and apex angles are not propagated here.

References
----------
seed 000 (Witzgall & Franaszek), §2.3 (variances of the fitted parameters from
range noise), §5 (the sensitivities as a tool for judging a fit); GUM
(JCGM 100:2008) §5.1 (combination in quadrature).
"""
from __future__ import annotations

import functools

from mpmath import mp

from .assess import DIFFERENT_ANSWER
from .propagate import propagated_uncertainties
from .uncertainty import NON_CONFORMANCE

__all__ = ["noise_comparison", "RATIO_NEGLIGIBLE", "NOISE_MEASURES"]

#: Below this ratio the deviation adds less than 0.5 % to the combined standard uncertainty.
RATIO_NEGLIGIBLE = mp.mpf("0.1")

# measure -> (features, covariance entry); "center" means the centre's 2x2 or 3x3 block
NOISE_MEASURES = {
    "separation": ({"sphere", "circle2d", "circle3d", "torus"}, "center"),
    "radius_difference": ({"sphere", "circle2d", "circle3d", "cylinder", "torus"}, None),
    "minor_radius_difference": ({"torus"}, "minor_radius"),
}


def _matrix(cov: dict):
    """(names, mp matrix) of a reference's covariance block, or None when it has none usable."""
    if not isinstance(cov, dict):
        return None
    names, rows = cov.get("parameters"), cov.get("matrix")
    if not isinstance(names, list) or not isinstance(rows, list) or len(rows) != len(names):
        return None
    if not names:       # an empty block (a contact-based reference gives none): no covariance
        return None
    try:
        key = (tuple(names), tuple(tuple(str(x) for x in row) for row in rows), mp.prec)
        return _matrix_of(key)
    except TypeError:       # a row that is not a list, a name that is not a string
        return None


@functools.lru_cache(maxsize=256)
def _matrix_of(key):
    # one reference is scored many times: its covariance is read once (the result is never modified)
    names, rows, _ = key
    try:
        M = [[mp.mpf(x) for x in row] for row in rows]
    except (TypeError, ValueError):
        return None
    if any(len(r) != len(names) or not all(mp.isfinite(x) for x in r) for r in M):
        return None
    return list(names), M


def _block(names, M, prefix):
    idx = [i for i, n in enumerate(names) if n == prefix or n.startswith(prefix + "[")]
    return [[M[i][j] for j in idx] for i in idx]


def _largest_eigenvalue(S):
    return max(mp.eigsy(mp.matrix(S))[0])


def _u_separation(S, Rpos, Tpos):
    e = [t - r for t, r in zip(Tpos, Rpos)]
    norm = mp.sqrt(sum(x * x for x in e))
    if norm == 0:
        return mp.sqrt(max(_largest_eigenvalue(S), 0))
    e = [x / norm for x in e]
    q = sum(e[i] * S[i][j] * e[j] for i in range(len(e)) for j in range(len(e)))
    return mp.sqrt(max(q, 0))


def noise_comparison(feature: str, reference: dict, Rm: dict, Tm: dict, values: dict, points=None, *,
                     verdict=None, kind=None, kind_sentence=None):
    """The noise standard uncertainty and ratio per measure, and the sentence that judges them.

    Parameters
    ----------
    feature : str
    reference : dict
        The dataset's reference block; its ``covariance`` (``parameters``,
        ``matrix``, ``sigma``, ``sigma_source``, ``noise_in``) and ``known``
        are used.
    Rm, Tm : dict
        Reference and submission geometry in mp (:func:`measures.geometry`).
    values : dict
        The measures' values (mp).
    points : PreparedPoints, optional
        The data, for the measures propagated through :mod:`.propagate`
        (without it only the closed forms above are given).
    verdict, kind, kind_sentence : optional
        The overall verdict and :func:`.assess.deviation_kind`'s answer: the
        words then match them — a non-conforming result's deviation is never
        called negligible, a different answer's never a numerical error, and
        the kind's sentence follows the assessment.

    Returns
    -------
    dict or None
        ``None`` when the reference has no usable covariance.  Otherwise
        ``{"per_measure": {name: (u_noise or None, ratio or None)}, "sigma",
        "sigma_source", "noise", "largest_ratio", "assessment"}``.
    """
    cov = reference.get("covariance") if isinstance(reference, dict) else None
    parsed = _matrix(cov)
    if parsed is None:
        return None
    names, M = parsed
    known = reference.get("known") or {}
    noise_in = cov.get("noise_in")
    noise = "range noise" if noise_in == ["d"] else (
        f"noise in {', '.join(noise_in)}" if noise_in else "coordinate noise")
    try:
        sigma = mp.mpf(str(cov.get("sigma")))
    except (TypeError, ValueError):
        sigma = mp.nan
    per = {}
    propagated = None
    for name, v in values.items():
        feats, entry = NOISE_MEASURES.get(name, (set(), None))
        u = None
        if feature not in feats and points is not None:
            if propagated is None:
                propagated = propagated_uncertainties(feature, names, M, Rm, Tm, points, values=values)
            u = propagated.get(name)
        elif feature in feats:
            if name == "separation":
                S = _block(names, M, "center")
                if S and Rm.get("pos") is not None and len(S) == len(Rm["pos"]):
                    u = _u_separation(S, Rm["pos"], Tm["pos"])
            else:
                key = entry or ("major_radius" if feature == "torus" else "radius")
                if key not in known and key in names:
                    i = names.index(key)
                    u = mp.sqrt(max(M[i][i], 0))
        ratio = abs(v) / u if u is not None and u > 0 and mp.isfinite(v) else None
        per[name] = (u, ratio)

    judged = {k: r for k, (u, r) in per.items() if r is not None}
    sig_text = f"σ = {mp.nstr(sigma, 3)}, {'stated' if cov.get('sigma_source') == 'stated' else 'estimated from the residuals'}"
    if not judged:
        if any(u is not None for u, _ in per.values()):
            text = (f"The data carry no {noise} ({sig_text}), so the numerical deviation cannot be set against a "
                    f"measurement uncertainty.")
        else:
            text = "No measure of this feature has a standard uncertainty propagated from the noise."
        largest = None
    else:
        worst = max(judged, key=lambda k: judged[k])
        largest = judged[worst]
        label = worst.replace("_", " ")
        grow = (mp.sqrt(1 + largest**2) - 1) * 100
        ratio_s = mp.nstr(largest, 2)
        what = "deviation" if kind == DIFFERENT_ANSWER else "numerical error"
        if largest < RATIO_NEGLIGIBLE and verdict == NON_CONFORMANCE:
            text = (f"The software's {what} is small beside the measurement's own, but not negligible: its largest "
                    f"deviation, in the {label}, is {ratio_s} of the standard uncertainty propagated from the {noise} "
                    f"({sig_text}), yet the result does not conform to the MPE you set.")
        elif largest < RATIO_NEGLIGIBLE:
            text = (f"The software's {what} does not matter: its largest deviation, in the {label}, is "
                    f"{ratio_s} of the standard uncertainty propagated from the {noise} ({sig_text}) and adds "
                    f"{mp.nstr(grow, 2)} % to it in quadrature.")
        elif largest < 1:
            text = (f"The software's {what} is noticeable beside the measurement's own: its {label} "
                    f"deviation is {ratio_s} of the standard uncertainty propagated from the {noise} ({sig_text}) "
                    f"and adds {mp.nstr(grow, 2)} % to it in quadrature.")
        else:
            text = (f"The software's {what} matters: its {label} deviation is {ratio_s} times the standard "
                    f"uncertainty propagated from the {noise} ({sig_text}), larger than the measurement's own.")
        if kind_sentence:
            text = f"{text} {kind_sentence}"
    return {"per_measure": per, "sigma": sigma, "sigma_source": cov.get("sigma_source"), "noise": noise,
            "largest_ratio": largest, "assessment": text}
