"""The exact reference fit of a linear least-squares criterion (height fields, squared lengths).

For a criterion Σ_i (a_iᵀθ − b_i)² whose rows are rational functions of the
points (:mod:`reference.geometry.linear_models`, :mod:`reference.geometry.paraboloid`),
the minimiser is the solution of the normal equations AᵀA θ = Aᵀb, a vector
of rationals: seed 002 §3.1–3.2 (height lines and planes), §5.2 eq. 39–49
(squared lengths), §9 eq. 169 (paraboloids).  This module

1. reads the points as exact decimals, shifted to the exact decimal origin c0
   (as :func:`reference.fitting.fit.fit` does; the criteria are translation
   equivariant, so the minimiser is the same in either frame);
2. solves the normal equations exactly in python-flint's ``fmpq_mat``
   (singular normal equations: the model's one-sentence DegenerateDataError);
3. maps θ to the canonical parameters, exactly where the map is rational and
   in mpmath interval arithmetic where it takes a square root;
4. publishes each value with ``digits + 6`` significant digits and its bound:
   the minimiser is exact, so the bound is the rounding of the published
   decimal (computed exactly for rationals; for a square root, from the
   interval that encloses it);
5. propagates the coordinate noise σ to the canonical parameters at
   :data:`reference.fitting.sensitivity.WORK_BITS` bits from exact sums: with
   G(θ, x) = Σ_i a_i r_i = 0 and B_i = ∂(a_i r_i)/∂x_i over the noisy
   coordinates, Cov θ = σ² N⁻¹ (Σ_i B_i B_iᵀ) N⁻¹ with N = AᵀA (seed 000 §2.2–2.3);
   for a height field only the last coordinate is noisy and this is the
   linear model's σ² (AᵀA)⁻¹.
"""
from __future__ import annotations

import math
from decimal import Decimal, localcontext

from flint import fmpq, fmpq_mat
from mpmath import iv, mp

from . import sensitivity
from ..errors import DegenerateDataError, InputError
from ..numerics.arith import iv_hi, iv_lo
from ..numerics.numbers import bound_string, decimals_for, fixed
from ..geometry.linear_models import mp_of

__all__ = ["fit_linear", "fit_exact"]

#: the certificate recorded for an exact minimiser
METHOD = "exact rational solution of the normal equations (python-flint fmpq_mat)"


def _rational(d: Decimal) -> fmpq:
    num, den = d.as_integer_ratio()
    return fmpq(num, den)


def _solve(feat, rows):
    """(θ as fmpq list, N = AᵀA, A, b) for the centred rational points, or the model's DegenerateDataError."""
    design = [feat.design(x) for x in rows]
    n, p = len(design), feat.n_params
    A = fmpq_mat(n, p, [v for a, _ in design for v in a])
    b = fmpq_mat(n, 1, [t for _, t in design])
    At = A.transpose()
    N = At * A
    try:
        sol = N.solve(At * b)
    except ZeroDivisionError:
        raise DegenerateDataError(feat.degenerate_sentence) from None
    return [sol[i, 0] for i in range(p)], N, A, b


def _round_rational(q: fmpq, places: int):
    """(decimal string, its exact value) of ``q`` rounded half up to ``places`` decimals (places may be < 0)."""
    scaled = q * fmpq(10) ** places
    k = int((scaled + fmpq(1, 2)).floor())
    with localcontext() as ctx:
        ctx.prec = len(str(abs(k))) + 10     # scaleb rounds to the context's precision: keep every digit
        s = format(Decimal(k).scaleb(-places), "f")
    if s.startswith("-") and Decimal(s) == 0:
        s = s[1:]
    return s, fmpq(k) / fmpq(10) ** places


def _magnitude(v):
    """|v| as an mp number: v an fmpq or an interval (its midpoint)."""
    if isinstance(v, fmpq):
        return abs(mp_of(v))
    return abs((iv_lo(v) + iv_hi(v)) / 2)


def _publish_value(v, places):
    """(string, bound as an mp number ≥ |string − v|) for an exact or enclosed value."""
    if isinstance(v, fmpq):
        s, exact = _round_rational(v, places)
        err = abs(exact - v)
        # rounded up: the quotient at the working precision, inflated by two ulps
        return s, (mp_of(err) * (1 + mp.mpf(2) ** (4 - mp.prec))) if err else mp.zero
    mid = (iv_lo(v) + iv_hi(v)) / 2
    s = fixed(mid, places)
    diff = iv.mpf(s) - v
    return s, max(abs(iv_lo(diff)), abs(iv_hi(diff)))


def _publish(feat, canon, extent, sig):
    """Decimal values, bound strings and certified digits (docs/architecture.md, conventions inside the library)."""
    values, bounds, digs = {}, {}, []
    for name, val in canon.items():
        vec = val if isinstance(val, list) else [val]
        mags = [_magnitude(v) for v in vec]
        if name in feat.position_entries:
            scales = [max(max(mags), extent)] * len(vec)
        elif name == feat.direction_entry:
            scales = [mp.one] * len(vec)
        elif isinstance(val, list):
            # entries of different units (a paraboloid's coefficients): each at its own magnitude
            scales = [m or extent for m in mags]
        else:
            scales = [mags[0] or extent]
        strs, bstrs = [], []
        for v, scale in zip(vec, scales):
            s, b = _publish_value(v, decimals_for(scale, sig))
            strs.append(s)
            bstrs.append(bound_string(b))
            digs.append(int(math.floor(float(mp.log10(scale / b)))) if b > 0 else sig)
        values[name] = strs if isinstance(val, list) else strs[0]
        bounds[name] = bstrs if isinstance(val, list) else bstrs[0]
    return values, bounds, min(digs)


def _covariance(feat, theta, N, rows, c0, sigma, S, n, A, r):
    """(matrix as float lists, names, σ, source, scaled condition number, warnings), all at WORK_BITS."""
    warnings = []
    p = feat.n_params
    with mp.workprec(sensitivity.WORK_BITS):
        th = [mp_of(t) for t in theta]
        Ninv_q = N.inv()
        Ninv = mp.matrix([[mp_of(Ninv_q[i, j]) for j in range(p)] for i in range(p)])
        if feat.target_noise_only:
            # B_i = −a_i, so Σ B_i B_iᵀ = N and N⁻¹ N N⁻¹ = N⁻¹
            cov_theta = Ninv
        else:
            # N⁻¹ (Σ B_i B_iᵀ) N⁻¹ exactly, rounded once
            exact = Ninv_q * feat.mixed_gram(rows, theta, A, r) * Ninv_q
            cov_theta = mp.matrix([[mp_of(exact[i, j]) for j in range(p)] for i in range(p)])
        G = mp.matrix(feat.canonical_jacobian(th, theta, c0))
        cov = G * cov_theta * G.T
        if sigma is None:
            source = "residuals"
            if S == 0:
                sig = mp.zero
                warnings.append("the residuals vanish, so the noise estimated from them and the covariance are 0; "
                                "state a coordinate uncertainty (sigma) for a covariance")
            else:
                sig = feat.sigma_from_residuals(mp_of(S), n - p, th)
        else:
            source, sig = "stated", mp.mpf(sigma)
        s2 = sig**2
        floor = sensitivity.CORRELATION_FLOOR
        matrix = []
        for i in range(cov.rows):
            row = []
            for j in range(cov.cols):
                c = cov[i, j]
                if i != j and abs(c) <= floor * mp.sqrt(abs(cov[i, i] * cov[j, j])):
                    c = mp.zero
                row.append(float(c * s2))
            matrix.append(row)
        cond = sensitivity.scaled_condition([[mp_of(N[i, j]) for j in range(p)] for i in range(p)])
    return matrix, sensitivity.canonical_names(feat), float(sig), source, cond, warnings


def fit_linear(feat, points, *, digits: int = 30, sigma=None):
    """The exact reference fit of the linear criterion ``feat`` (see the module docstring) as a FitResult."""
    from .fit import STATUS_MESSAGES, FitResult, prepare_points

    dec, c0, centred, _ = prepare_points(points, feat.dim, centre=True)
    n = len(dec)
    if n < feat.min_points:
        raise InputError(f"a {feat.name} needs at least {feat.min_points} points, got {n}")
    rows = [[_rational(v) for v in x] for x in centred]
    c0q = [_rational(c) for c in c0]
    theta, N, A, b = _solve(feat, rows)
    feat.check_solution(theta)
    r = A * fmpq_mat(feat.n_params, 1, theta) - b
    S = (r.transpose() * r)[0, 0]
    sig_digits = digits + 6
    bits = int((sig_digits + 30) * 3.33) + 64
    saved = iv.prec
    try:
        with mp.workprec(bits):
            iv.prec = bits
            canon = feat.canonical_exact(theta, c0q)
            extent = max((abs(mp_of(v)) for x in rows for v in x), default=mp.zero) or mp.one
            values, bounds, certified = _publish(feat, canon, extent, sig_digits)
            rms = mp.nstr(mp.sqrt(mp_of(S) / n), 20)
            objective = mp.nstr(mp_of(S), 25)
    finally:
        iv.prec = saved
    cov, names, sig, src, cond, warnings = _covariance(feat, theta, N, rows, c0q, sigma, S, n, A, r)
    ill = not (cond < 1e8)
    if ill:
        warnings.append(f"the problem is ill-conditioned (scaled condition number {cond:.1e})")
    status = "certified" if certified >= digits else "uncertified"
    short = "" if status == "certified" else f" (certified {certified} of {digits} digits)"
    message = STATUS_MESSAGES[status] + short
    noisy = feat.noise_coordinates
    return FitResult(
        feature=feat.name, criterion=feat.criterion, n_points=n, parameters=values, bounds=bounds,
        certified_digits=certified, rms_residual=rms, objective=objective, condition=cond, status=status,
        message=message, covariance=cov, covariance_parameters=names, sigma=sig, sigma_source=src,
        working_digits=int(bits / 3.33), starts=1, distinct_minima=1, mode=None, ill_conditioned=ill,
        warnings=tuple(warnings), coordinates="cartesian", known={},
        noise_in=() if noisy is None else tuple(feat.data_coordinates[i] for i in noisy),
        internal={"theta": tuple(theta), "c0": tuple(c0), "feature": feat, "certificate": METHOD},
    )


def fit_exact(feat, points, *, digits: int = 30, sigma=None):
    """The fit of a model that names its exact route: ``linear`` (here) or ``eigen`` (:mod:`.eigen`)."""
    if feat.exact_route == "eigen":
        from .eigen import fit_eigen

        return fit_eigen(feat, points, digits=digits, sigma=sigma)
    if feat.exact_route in ("scatter", "flat"):     # the orthogonal hyperplane and flat in n-D (issue 15)
        from .scatter import fit_flat, fit_scatter

        return (fit_scatter if feat.exact_route == "scatter" else fit_flat)(feat, points, digits=digits, sigma=sigma)
    return fit_linear(feat, points, digits=digits, sigma=sigma)
