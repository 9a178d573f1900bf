"""Every measure's standard uncertainty from the data's noise: the reference covariance propagated through it.

For a measure m(R, T) and the reference's covariance Σ (of its canonical
parameters, from the data's noise), the standard uncertainty is that of
m(R + ε, T) − m(R, T) with ε ~ N(0, Σ), to first order.  With the eigenpairs
(λ_k, v_k) of Σ and s_k = √λ_k it is evaluated at the 2n sigma points
R ± s_k v_k:

.. math::
   u^2 = \\sum_k \\tfrac12\\left[(m(R + s_k v_k) - m_0)^2 + (m(R - s_k v_k) - m_0)^2\\right],
   \\qquad m_0 = m(R, T).

For a measure smooth at R this is gᵀΣg, g = ∂m/∂R (the gradient, by central
differences along the principal axes).  The separations and tilts are norms
and angles, |L(ε) + δ| in the first order, with δ the deviation: where δ is far
larger than the noise the formula is again gᵀΣg, and where it is far smaller
(the submission equal to the reference up to rounding) it is E[L(ε)²] = the
RMS of |L(ε)|, which the gradient, undefined at δ = 0, cannot give.  A
Monte Carlo test checks both regimes.

A separation over the data (the axial extent for axes, the points' feet for
planes) is evaluated at the points that attain it (Danskin: the maximum's
change is its maximiser's): the two ends of the axial extent, and for a plane
the data's extreme points in eight directions within it (the separation is
affine over the plane, so its maximum over the data is at its hull).  Near
δ = 0 such a separation is a maximum of several |L_i(ε)|, whose RMS exceeds
what any one principal axis shows (a plane's offset and its two tilts add up
at the hull's corners): the sigma points understate it by up to a third.  So
the separation takes the larger of the sigma-point value and a seeded Monte
Carlo estimate of the same RMS over :data:`DRAWS` draws of ε (at most ~7 %
from the exact RMS by sampling; reproducible).

References
----------
JCGM 100:2008 (GUM) §5.1.2 (law of propagation of uncertainty);
JCGM 101:2008 (GUM Supplement 1), §7 (Monte Carlo);
S. J. Julier, J. K. Uhlmann, "Unscented filtering and nonlinear estimation",
Proc. IEEE 92 (2004) 401–422 (sigma points).
"""
from __future__ import annotations

import math

import numpy as np
from mpmath import mp

from . import measures as M

__all__ = ["propagated_uncertainties", "DRAWS"]

#: Monte Carlo draws for the separations' RMS near a zero deviation (seeded: the same report every time)
DRAWS = 96

# canonical parameter -> the geometry entry it moves (measures.geometry); angles in degrees become half-angles
_ENTRY = {"center": "pos", "point": "pos", "apex": "pos", "direction": "dir", "normal": "dir", "radius": "r",
          "major_radius": "r", "minor_radius": "rminor", "apex_angle_deg": "half"}


def _candidates(feature, P, Rm):
    """Indices of the points that attain the separation over the data (see the module's note)."""
    kind = M._SEPARATION[feature]
    if kind == "centre" or P.coordinates != "cartesian":
        return []
    X = P._memoised(("f64-points",), lambda: np.array([[float(x) for x in r] for r in P.rows]))
    n = np.array([float(x) for x in Rm["dir"]])
    n = n / np.linalg.norm(n)
    if kind == "axis":
        t = X @ n
        return sorted({int(np.argmin(t)), int(np.argmax(t))})
    # two axes within the plane, and their diagonals
    a = np.eye(len(n))[int(np.argmin(np.abs(n)))]
    e1 = a - (a @ n) * n
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    idx = set()
    for d in (e1, e2, e1 + e2, e1 - e2):
        s = X @ d
        idx.update((int(np.argmin(s)), int(np.argmax(s))))
    return sorted(idx)


def _perturbed(Rm, names, step):
    """The reference geometry moved by ``step`` (canonical units, in the covariance's order of ``names``)."""
    G = {k: (list(v) if isinstance(v, list) else v) for k, v in Rm.items()}
    for name, ds in zip(names, step):
        if ds == 0:
            continue
        base, _, idx = name.partition("[")
        entry = _ENTRY.get(base)
        if entry is None or G.get(entry) is None:
            continue
        d = mp.mpf(ds)
        if entry == "half":
            d = d * mp.pi / 360
        if idx:
            G[entry][int(idx.rstrip("]"))] += d
        else:
            G[entry] = G[entry] + d
    return G


def _reference_f64(feature, Rm, X, names, eps):
    """The reference's side of :func:`_separations_f64`: R moved by each draw, and what that gives over X alone."""
    pos = np.array([float(x) for x in Rm["pos"]])
    d = np.array([float(x) for x in Rm["dir"]])
    dim = len(pos)
    dpos, ddir = np.zeros((len(eps), dim)), np.zeros((len(eps), dim))
    for j, name in enumerate(names):
        base, _, i = name.partition("[")
        if not i:
            continue
        i = int(i.rstrip("]"))
        if _ENTRY.get(base) == "pos":
            dpos[:, i] = eps[:, j]
        elif _ENTRY.get(base) == "dir":
            ddir[:, i] = eps[:, j]
    a = pos + dpos                                               # draws × dim
    n = d + ddir
    n /= np.linalg.norm(n, axis=1)[:, None]
    t = np.einsum("dik,dk->di", X[None, :, :] - a[:, None, :], n)       # draws × points
    if M._SEPARATION[feature] == "axis":
        return [a + tt[:, None] * n for tt in (t.min(axis=1), t.max(axis=1))], n
    return X[None, :, :] - t[:, :, None] * n[:, None, :], n        # the feet: draws × points × dim


def _separations_f64(feature, Tm, reference):
    """The separation for R moved by each draw (``reference``: :func:`_reference_f64`), in float64.

    The same formulas as :func:`measures.axis_separation` and
    :func:`measures.plane_separations`, vectorised over the draws; float64
    suffices for an RMS of changes the size of the noise.
    """
    aT = np.array([float(x) for x in Tm["pos"]])
    nT = np.array([float(x) for x in Tm["dir"]])
    nT_hat = nT / np.linalg.norm(nT)
    if M._SEPARATION[feature] == "axis":
        ends, _ = reference
        best = np.zeros(len(ends[0]))
        for foot in ends:
            w = foot - aT
            if len(aT) == 2:
                dist = np.abs(w[:, 0] * nT_hat[1] - w[:, 1] * nT_hat[0])
            else:
                dist = np.linalg.norm(np.cross(w, nT_hat), axis=1)
            best = np.maximum(best, dist)
        return best
    feet, n = reference
    num = np.abs((feet - aT) @ nT)
    den = np.abs(n @ nT)
    return (num / den[:, None]).max(axis=1)


def propagated_uncertainties(feature, names, cov, Rm, Tm, P, *, centroid=None, values=None) -> dict:
    """u per measure (mp) from the covariance ``cov`` (rows of mp numbers) over parameters ``names``.

    ``Rm``, ``Tm`` are the mp geometries (:func:`measures.geometry`), ``P``
    the prepared points.  A measure whose sigma points all leave it unchanged
    gets 0.  Evaluated at 20 digits: the changes are those of the noise, and
    three digits of u are reported.  The reference's side (the eigenpairs, the
    sigma points, the perturbed references' parts of every measure and the
    Monte Carlo draws) is made once per dataset, reference and covariance and
    kept with the prepared points.

    The sigma points are first evaluated in float64, all at once (:func:`_propagated_f64`), with a bound on that
    rounding; the result is taken when every string the report prints from it (u to 3 digits; with ``values``,
    the measures' values, the ratio |value|/u to 3 and 2 digits, its share in quadrature to 2 digits and its side
    of 0.1 and 1: :func:`.noise.noise_comparison`) is the same at both ends of the bound, else the mpmath sums at
    20 digits decide, as they did alone before.
    """
    with mp.workdps(20):
        Rm = {k: ([+x for x in v] if isinstance(v, list) else (+v if v is not None else None)) for k, v in Rm.items()}
        Tm = {k: ([+x for x in v] if isinstance(v, list) else (+v if v is not None else None)) for k, v in Tm.items()}
        key = ("propagation", feature, tuple(names), _exact_key(cov), _exact_key(sorted(Rm.items())),
               _exact_key(centroid), mp.prec)
        ref = P._memoised(key, lambda: _reference_side(feature, names, cov, Rm, P, centroid))
        out = _propagated(feature, Rm, Tm, ref, values)
    return {k: +v for k, v in out.items()}


def _exact_key(x):
    """A hashable key of nested lists/tuples of mp numbers that tells every two distinct values apart (cheaply)."""
    if isinstance(x, (list, tuple)):
        return tuple(_exact_key(v) for v in x)
    if isinstance(x, mp.mpf):
        return x._mpf_
    return x


def _reference_side(feature, names, cov, Rm, P, centroid):
    """Everything :func:`_propagated` needs that the submission does not change."""
    B = M.Arith(mp)
    S = np.array([[float(x) for x in row] for row in cov])
    S = (S + S.T) / 2
    lam, V = np.linalg.eigh(S)
    idx = _candidates(feature, P, Rm)
    pts = P.mp_points(idx) if idx else []
    if feature == "cone" and centroid is None:
        centroid = P.centroid(B)
    sigma = []       # per sigma point: (moved reference, its parts of the measures)
    top = max(float(lam.max()), 0.0)
    for k in range(len(lam)):
        if not lam[k] > 1e-30 * top:      # the directions Σ does not move (a unit vector's length, a known radius)
            continue
        s = float(np.sqrt(lam[k]))
        for sign in (1, -1):
            G = _perturbed(Rm, names, sign * s * V[:, k])
            sigma.append((G, M.reference_parts(feature, G, pts, B, centroid=centroid)))
    f64 = None
    if M._SEPARATION[feature] != "centre" and idx:
        rng = np.random.default_rng(20261216)
        L = V * np.sqrt(np.clip(lam, 0, None))
        eps = rng.standard_normal((DRAWS, len(lam))) @ L.T
        f64 = _reference_f64(feature, Rm, np.array([[float(x) for x in p] for p in pts]), names, eps)
    parts = M.reference_parts(feature, Rm, pts, B, centroid=centroid)
    return {"pts": pts, "centroid": centroid, "parts": parts, "sigma": sigma, "f64": f64, "separated": bool(idx),
            "sigma_f64": _sigma_f64(feature, Rm, parts, sigma, centroid)}


# the float64 sigma-point sums are used when their rounding (bounded below) is at most this fraction of u, and the
# report's strings of u (and of the deviation's ratio to it) are the same at both ends of that bound
_F64_REL = 1e-6
_EPS = float(np.finfo(float).eps)


def _floats(v):
    return None if v is None else (np.array([float(x) for x in v]) if isinstance(v, list) else float(v))


def _sigma_f64(feature, Rm, parts, sigma, centroid):
    """The reference's side of :func:`_propagated_f64`: R (row 0) and each sigma point (rows 1…) as float64 arrays.

    Per row: what :func:`measures.measures` takes from the reference (the axis's ends a + t n̂ over the candidates,
    or the plane's feet and n̂; the direction; the radii; a cone's radius at the centroid and half angle), and per
    measure whether any sigma point moves its inputs at all (an unmoved measure has u = 0 exactly, as in mpmath).
    """
    rows = [(Rm, parts)] + list(sigma)
    kind = M._SEPARATION[feature]
    out = {"n": len(rows) - 1}
    if not sigma or (kind != "centre" and not parts.get("feet") and "extent" not in parts):
        return {"n": 0}
    if Rm["dir"] is not None:
        out["dir"] = np.array([_floats(G["dir"]) for G, _ in rows])
    if kind == "centre":
        out["pos"] = np.array([_floats(G["pos"]) for G, _ in rows])
    elif kind == "axis":
        ends = []
        for G, pt in rows:
            a, n = G["pos"], pt["nR"]
            tmin, tmax = pt["extent"]
            ends.append([[float(x + tmin * y) for x, y in zip(a, n)], [float(x + tmax * y) for x, y in zip(a, n)]])
        out["ends"] = np.array(ends)                                       # rows × 2 × dim
    elif kind == "plane":
        out["feet"] = np.array([[_floats(f) for f in pt["feet"]] for _, pt in rows])   # rows × candidates × dim
        out["nR"] = np.array([_floats(pt["nR"]) for _, pt in rows])
    for entry in ("r", "rminor", "half"):
        if Rm.get(entry) is not None:
            out[entry] = np.array([float(G[entry]) for G, _ in rows])
    if feature == "cone":
        out["radius_at"] = np.array([float(pt["radius_at"]) for _, pt in rows])
        out["centroid"] = _floats(centroid)

    def moved(*entries):
        return any(G.get(e) != Rm.get(e) for G, _ in sigma for e in entries)

    out["moved"] = {"separation": moved("pos", "dir"), "tilt": moved("dir"),
                    "radius_difference": moved("r", "pos", "dir", "half") if feature == "cone" else moved("r"),
                    "minor_radius_difference": moved("rminor"), "apex_angle_difference": moved("half")}
    return out


def _cross_norm(u, v):
    """‖u × v‖ (3D) or |u₀v₁ − u₁v₀| (2D) over the last axis of u, v one vector."""
    if len(v) == 2:
        return np.abs(u[..., 0] * v[1] - u[..., 1] * v[0])
    x = u[..., 1] * v[2] - u[..., 2] * v[1]
    y = u[..., 2] * v[0] - u[..., 0] * v[2]
    z = u[..., 0] * v[1] - u[..., 1] * v[0]
    return np.sqrt(x * x + y * y + z * z)


def _propagated_f64(feature, Tm, ref):
    """(u per measure, the separation at R) from the sigma points in float64, or None when its rounding could show
    in u's digits.

    The same formulas as :func:`measures.measures`, on all the sigma points at once.  Each difference
    m(R ± s_k v_k) − m(R) is of the size of the noise; its float64 rounding is at most a few dozen ulps of the
    largest magnitude entering the measure (``scale``), so |u_f64 − u| ≤ 64 ε · scale · √(2n) and the result is
    used only when that is below ``_F64_REL`` of u (else, and for u = 0 from moved inputs, the mpmath sums decide).
    """
    sf = ref.get("sigma_f64")
    if not sf or not sf["n"]:
        return None
    kind = M._SEPARATION[feature]
    aT = _floats(Tm["pos"])
    dT = _floats(Tm["dir"])
    m, scale = {}, {}
    if kind == "centre":
        m["separation"] = np.linalg.norm(aT - sf["pos"], axis=1)
        scale["separation"] = float(np.max(np.abs(sf["pos"])) + np.max(np.abs(aT)))
    elif kind == "axis":
        nT = dT / np.linalg.norm(dT)
        w = sf["ends"] - aT                                                # rows × 2 × dim
        m["separation"] = _cross_norm(w, nT).max(axis=1)
        scale["separation"] = float(np.max(np.abs(sf["ends"])) + np.max(np.abs(aT)))
    else:
        den = sf["nR"] @ dT                                                # rows
        if not np.all(np.abs(den) > 0.5 * np.linalg.norm(dT)):
            return None
        num = (sf["feet"] - aT) @ dT                                       # rows × candidates
        m["separation"] = np.abs(num / den[:, None]).max(axis=1)
        scale["separation"] = float((np.max(np.abs(sf["feet"])) + np.max(np.abs(aT))) * np.linalg.norm(dT)
                                    / np.min(np.abs(den)))
    if "dir" in sf:
        dR = sf["dir"]
        s = _cross_norm(dR, dT)
        c = dR @ dT
        m["tilt"] = np.arctan2(s, c if feature == "cone" else np.abs(c))
        scale["tilt"] = 4.0
    if feature == "cone":
        g = sf["centroid"]
        nT = dT / np.linalg.norm(dT)
        r_sub = float(Tm["r"]) + float((g - aT) @ nT) * np.tan(float(Tm["half"]))
        m["radius_difference"] = r_sub - sf["radius_at"]
        scale["radius_difference"] = float(abs(r_sub) + np.max(np.abs(sf["radius_at"])))
        m["apex_angle_difference"] = 2 * (float(Tm["half"]) - sf["half"])
        scale["apex_angle_difference"] = 4.0
    else:
        if "r" in sf:
            m["radius_difference"] = float(Tm["r"]) - sf["r"]
            scale["radius_difference"] = float(abs(float(Tm["r"])) + np.max(np.abs(sf["r"])))
        if "rminor" in sf:
            m["minor_radius_difference"] = float(Tm["rminor"]) - sf["rminor"]
            scale["minor_radius_difference"] = float(abs(float(Tm["rminor"])) + np.max(np.abs(sf["rminor"])))
    out, rel = {}, {}
    room = 64 * _EPS * np.sqrt(2 * sf["n"])
    for name, v in m.items():
        if not sf["moved"][name]:
            out[name], rel[name] = mp.zero, 0.0
            continue
        d = v[1:] - v[0]
        u = float(np.sqrt(np.sum(d * d) / 2))
        if not (np.isfinite(u) and u > 0 and room * scale[name] <= _F64_REL * u):
            return None
        out[name], rel[name] = mp.mpf(u), room * scale[name] / u
    return out, rel, float(m["separation"][0]), 64 * _EPS * scale["separation"]


def _same_digits(lo: float, hi: float, n: int) -> bool:
    """Whether every number in [lo, hi] (0 < lo ≤ hi) rounds to the same n significant digits (``mp.nstr(x, n)``);
    conservative: the ends are widened by 1e-12 of themselves for this float64 arithmetic's own rounding."""
    lo, hi = lo * (1 - 1e-12), hi * (1 + 1e-12)
    if not (0 < lo <= hi < math.inf):
        return False
    e = math.floor(math.log10(hi))
    if math.floor(math.log10(lo)) != e:
        return False
    step = 10.0 ** (e - n + 1)
    return math.floor(lo / step + 0.5) == math.floor(hi / step + 0.5)


def _same_strings(u, rel, value) -> bool:
    """Whether u·(1 ± rel) prints as u does in the report, and so does its ratio to ``value`` (None: u alone):
    u to 3 digits; the ratio to 3 and 2, its share in quadrature (√(1 + r²) − 1, in per cent) to 2 and its side of
    0.1 and 1 (:func:`.noise.noise_comparison`)."""
    if u == 0:
        return rel == 0
    u = float(u)
    lo, hi = u * (1 - rel), u * (1 + rel)
    if not _same_digits(lo, hi, 3):
        return False
    if value is None:
        return True
    if not mp.isfinite(value):
        return False
    if value == 0:
        return True
    v = abs(float(value))
    r_lo, r_hi = v / hi * (1 - 1e-12), v / lo * (1 + 1e-12)
    grow = lambda r: 100 * r * r / (math.sqrt(1 + r * r) + 1)      # = (√(1 + r²) − 1)·100, without cancellation  # noqa: E501,E731
    return (_same_digits(r_lo, r_hi, 3) and _same_digits(r_lo, r_hi, 2)
            and _same_digits(grow(r_lo), grow(r_hi), 2)
            and (r_lo < 0.1) == (r_hi < 0.1) and (r_lo < 1) == (r_hi < 1))


def _propagated(feature, Rm, Tm, ref, values=None):
    fast = _propagated_f64(feature, Tm, ref)
    if fast is not None:
        out, rel, m0, e0 = fast
        if M._SEPARATION[feature] != "centre" and ref["separated"]:
            # the draws' separations as before; R's own in float64 too, off by at most e0 (so the RMS is)
            seps = _separations_f64(feature, Tm, ref["f64"])
            mc = mp.sqrt(mp.mpf(float(np.mean((seps - m0) ** 2))))
            if mc > 0:
                rel["separation"] = max(rel["separation"], e0 / float(mc))
            out["separation"] = max(out["separation"], mc)
        if all(_same_strings(out[k], rel[k], None if values is None else values.get(k)) for k in out):
            return out
    return _propagated_mp(feature, Rm, Tm, ref)


def _propagated_mp(feature, Rm, Tm, ref):
    B = M.Arith(mp)
    pts, centroid = ref["pts"], ref["centroid"]
    tparts = M.submission_parts(feature, Tm, B, centroid=centroid)
    m0 = M.measures(feature, Rm, Tm, pts, B, centroid=centroid, parts=ref["parts"], tparts=tparts)
    acc = {k: mp.zero for k in m0}
    for G, parts in ref["sigma"]:
        m = M.measures(feature, G, Tm, pts, B, centroid=centroid, parts=parts, tparts=tparts)
        for name in acc:
            acc[name] += (m[name] - m0[name]) ** 2 / 2
    out = {name: mp.sqrt(v) for name, v in acc.items()}
    if M._SEPARATION[feature] != "centre" and "separation" in m0 and ref["separated"]:
        seps = _separations_f64(feature, Tm, ref["f64"])
        mc = mp.sqrt(mp.mpf(float(np.mean((seps - float(m0["separation"])) ** 2))))
        out["separation"] = max(out["separation"], mc)
    return out
