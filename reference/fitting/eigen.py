"""The certified fit of a smallest-eigenvector criterion: seed 002 §5.3 for circles and spheres.

The criterion (:mod:`reference.geometry.quadratic_coefficients`) is the unit
vector f minimising fᵀWf, W = Σ_i w_i w_iᵀ, w_i = (1, Y_i, |Y_i|²), Y_i the
points less their exact mean.  W is computed exactly (rationals); the
eigenpair is enclosed as follows, every step rigorous:

1. an approximate unit eigenvector v̂ of the smallest eigenvalue (mpmath's
   ``eigsy`` at ``digits + 40`` digits), taken as an exact rational vector;
   its Rayleigh quotient μ = v̂ᵀWv̂ / v̂ᵀv̂ and residual r = Wv̂ − μv̂ exactly;
   some eigenvalue of W lies within ρ = ‖r‖/‖v̂‖ of μ (W is symmetric);
2. a rational τ between μ + ρ and the second eigenvalue's estimate, and the
   exact LDLᵀ factorisation of W − τI: exactly one negative pivot (and no zero
   one) proves, by Sylvester's law of inertia, that exactly one eigenvalue lies
   below τ, so the eigenvalue near μ is the smallest, it is simple, and every
   other one is at least τ − μ away from μ;
3. the Davis–Kahan sin θ theorem then bounds the angle between v̂ and the
   true eigenvector v: sin θ ≤ ρ/(τ − μ), so ‖v − v̂/‖v̂‖‖ ≤ √2 ρ/(τ − μ) for
   the sign of v that makes v·v̂ > 0 (the circle does not depend on the sign);
4. C = Ā − f1/(2 f2) and r = √((|f1|² − 4 f0 f2)/(4 f2²)) in interval
   arithmetic over that enclosure.

(This replaces a Krawczyk iteration on (W − λI)v = 0, vᵀv = 1 with an a
posteriori residual bound: W is exact, so the residual is exact, and the
inertia count proves that the enclosed eigenvalue is the smallest.)

The covariance propagates isotropic coordinate noise through the eigenvector's
first-order perturbation dv = −(W − λ₁I)⁺ (dW) v, with the mean's own
dependence on every point, at :data:`reference.fitting.sensitivity.WORK_BITS` bits.
"""
from __future__ import annotations

import math

import gmpy2
from flint import fmpq, fmpq_mat
from mpmath import iv, mp

from . import sensitivity
from ..errors import DegenerateDataError, InputError
from ..geometry.linear_models import interval, mp_of
from ..numerics.arith import GM, gm_precision, iv_hi, iv_lo, to_mp

__all__ = ["fit_eigen", "enclose_narrowly", "RELATIVE_GAP_WARNING"]

#: below this relative separation (λ₂ − λ₁)/λ₂ of the two smallest eigenvalues a warning says the fit is fragile
RELATIVE_GAP_WARNING = 1e-6
METHOD = "exact moment matrix; eigenpair by residual bound, Sylvester inertia and Davis-Kahan"
# the extra working digits tried, in turn, by enclose_narrowly
NARROWING_EXTRA_DIGITS = (40, 80, 160)


def enclose_narrowly(enclose, digits: int, small, width=lambda got: got[-1]):
    """``enclose(digits + extra)`` for each extra of NARROWING_EXTRA_DIGITS until it fails or ``width(got) < small``.

    ``enclose(dps)`` returns (enclosure or None, why).  A small gap between the
    eigenvalues that an enclosure separates widens it; more working digits
    narrow it again.  The last attempt is returned whatever its width (the
    caller's publication then certifies fewer digits and says so).
    """
    for extra in NARROWING_EXTRA_DIGITS:
        got, why = enclose(digits + extra)
        if got is None or width(got) < small:
            break
    return got, why


def _to_fmpq(x) -> fmpq:
    """The mpf ``x`` as the exact rational it is."""
    sign, man, exp, _ = mp.mpf(x)._mpf_
    man = -int(man) if sign else int(man)
    exp = int(exp)
    return fmpq(man * 2**exp) if exp >= 0 else fmpq(man, 2**-exp)


def _negative_pivots(S):
    """Negative pivots of the exact symmetric LDLᵀ of S (lists of fmpq), or None at a zero pivot."""
    S = [list(row) for row in S]
    n = len(S)
    neg = 0
    for k in range(n):
        piv = S[k][k]
        if piv == 0:
            return None
        neg += piv < 0
        for i in range(k + 1, n):
            f = S[i][k] / piv
            if f:
                for j in range(k + 1, n):
                    S[i][j] -= f * S[k][j]
    return neg


def _moment_matrix(feat, rows):
    n = len(rows)
    mean = [sum((x[j] for x in rows), fmpq(0)) / n for j in range(feat.dim)]
    Y = [[v - m for v, m in zip(x, mean)] for x in rows]
    Wr = fmpq_mat(n, feat.dim + 2, [v for y in Y for v in feat.row(y)])
    return mean, Y, Wr.transpose() * Wr


def _enclose(W, k, dps):
    """(enclosure of the unit eigenvector as intervals, μ, eigenvalue estimates, τ, ε) or a reason it failed.

    ``dps``: the digits of the approximate eigenvector; the enclosure's radius ε shrinks with them
    (by the relative gap between the two smallest eigenvalues).
    """
    with mp.workdps(dps):
        E, Q = mp.eigsy(mp.matrix([[mp_of(W[i, j]) for j in range(k)] for i in range(k)]))
        order = sorted(range(k), key=lambda i: E[i])
        lam = [E[i] for i in order]
        v = [_to_fmpq(Q[j, order[0]]) for j in range(k)]
    vm = fmpq_mat(k, 1, v)
    vv = (vm.transpose() * vm)[0, 0]
    mu = (vm.transpose() * W * vm)[0, 0] / vv
    r = W * vm - vm * mu
    rr = (r.transpose() * r)[0, 0]
    # τ halfway to the second eigenvalue's estimate, as a rational
    tau = (mu + _to_fmpq(lam[1])) / 2
    if not tau > mu or (tau - mu) ** 2 * vv <= rr:
        return None, "the smallest eigenvalue of the moment matrix is not separated from the next one"
    S = [[W[i, j] - (tau if i == j else 0) for j in range(k)] for i in range(k)]
    if _negative_pivots(S) != 1:
        return None, "the smallest eigenvalue of the moment matrix could not be proved simple"
    rho = iv.sqrt(interval(rr) / interval(vv))
    eps = iv.sqrt(2) * rho / interval(tau - mu)
    norm = iv.sqrt(interval(vv))
    unit = [interval(x) / norm for x in v]
    box = [u + iv.mpf([-iv_hi(eps), iv_hi(eps)]) for u in unit]
    return (box, mu, lam, tau, iv_hi(eps)), None


def fit_eigen(feat, points, *, digits: int = 30, sigma=None):
    """The certified ``quadratic_coefficients`` fit as a FitResult (see the module docstring)."""
    from .fit import STATUS_MESSAGES, FitResult, prepare_points
    from .linear import _publish, _rational

    dec, c0, centred, _ = prepare_points(points, feat.dim, centre=True)
    n = len(dec)
    if n < feat.min_points:
        raise InputError(f"a {feat.name} needs at least {feat.min_points} points, got {n}")
    rows = [[_rational(v) for v in x] for x in centred]
    c0q = [_rational(c) for c in c0]
    mean, Y, W = _moment_matrix(feat, rows)
    k = feat.dim + 2
    sig_digits = digits + 6
    bits = int((sig_digits + 30) * 3.33) + 64
    warnings = []
    saved = iv.prec
    try:
        with mp.workprec(bits):
            iv.prec = bits
            # a small gap between the two smallest eigenvalues widens the enclosure: more digits then
            got, why = enclose_narrowly(lambda dps: _enclose(W, k, dps), digits, mp.mpf(10) ** -(sig_digits + 6))
            if got is None:
                from .fit import _failure

                return _failure(feat, feat.criterion, n, "uncertified", why)
            box, mu, lam, tau, _ = got
            f0, f1, f2 = box[0], box[1:-1], box[-1]
            if iv_lo(f2) <= 0 <= iv_hi(f2):
                raise DegenerateDataError(feat.flat_sentence)
            r2 = (sum(x * x for x in f1) - 4 * f0 * f2) / (4 * f2 * f2)
            if iv_lo(r2) <= 0:
                raise DegenerateDataError(feat.imaginary_sentence)
            centre = [interval(m + c) - x / (2 * f2) for m, c, x in zip(mean, c0q, f1)]
            canon = {"center": centre, "radius": iv.sqrt(r2)}
            extent = max((abs(mp_of(v)) for x in rows for v in x), default=mp.zero) or mp.one
            values, bounds, certified = _publish(feat, canon, extent, sig_digits)
            lam1 = mp_of(mu)
            rms = mp.nstr(mp.sqrt(max(lam1, 0) / n), 20)
            objective = mp.nstr(lam1, 25)
            gap = (lam[1] - lam[0]) / lam[1] if lam[1] > 0 else mp.zero
            if gap < RELATIVE_GAP_WARNING:
                warnings.append(f"the two smallest eigenvalues of the moment matrix are only {float(gap):.1e} apart "
                                f"(relative): the fit is fragile, and float64 software loses digits on it")
            cond = float((lam[-1] - lam[0]) / (lam[1] - lam[0]))
    finally:
        iv.prec = saved
    cov, names, sig, src = _covariance(feat, W, Y, k, sigma, n, warnings)
    ill = not (cond < 1e8)
    if ill:
        warnings.append(f"the problem is ill-conditioned (scaled condition number {cond:.1e})")
    status = "certified" if certified >= digits else "uncertified"
    short = "" if status == "certified" else f" (certified {certified} of {digits} digits)"
    message = STATUS_MESSAGES[status] + short
    return FitResult(
        feature=feat.name, criterion=feat.criterion, n_points=n, parameters=values, bounds=bounds,
        certified_digits=certified, rms_residual=rms, objective=objective, condition=cond, status=status,
        message=message, covariance=cov, covariance_parameters=names, sigma=sig, sigma_source=src,
        working_digits=int(bits / 3.33), starts=1, distinct_minima=1, mode=None, ill_conditioned=ill,
        warnings=tuple(warnings), coordinates="cartesian", known={}, noise_in=(),
        internal={"c0": tuple(c0), "mean": tuple(mean), "feature": feat, "certificate": METHOD},
    )


def _covariance(feat, W, Y, k, sigma, n, warnings):
    """σ² Σ_i S_i S_iᵀ with S_i = ∂(centre, radius)/∂x_i from the eigenvector's perturbation, at WORK_BITS."""
    d = feat.dim
    with mp.workprec(sensitivity.WORK_BITS):
        Wm = mp.matrix([[mp_of(W[i, j]) for j in range(k)] for i in range(k)])
        E, Q = mp.eigsy(Wm)
        order = sorted(range(k), key=lambda i: E[i])
        lam = [E[i] for i in order]
        V = [[Q[j, i] for j in range(k)] for i in order]
        f = V[0]
        f0, f1, f2 = f[0], f[1:-1], f[-1]
        # (W − λ₁I)⁺ on the complement of f
        P = mp.matrix(k, k)
        for lk, vk in zip(lam[1:], V[1:]):
            vv = mp.matrix(vk)
            P += vv * vv.T / (lk - lam[0])
        # S_i = ∂(centre, radius)/∂x_i = G (−P) (T_i − T̄) + ∂Ā/∂x_i, with
        # T_j = e_j D_j + w_j (f1 + 2 f2 Y_j)ᵀ (k×d), D_j = [0; I; 2 Y_jᵀ], e_j = w_j·f, T̄ the mean of the T_j;
        # Σ_j (T_j − T̄) = 0, so Σ S_i S_iᵀ = G P Q P Gᵀ + n (∂Ā)(∂Ā)ᵀ with Q = Σ_j T_j T_jᵀ − n T̄ T̄ᵀ (k×k),
        # accumulated in MPFR at the same precision, in a fixed order (a tenth of mpmath's cost per point)
        with gm_precision(sensitivity.WORK_BITS):
            fg = [GM.number(x) for x in f]
            f1g, f2g = fg[1:-1], fg[-1]
            zero = gmpy2.mpfr(0)
            Tsum = [[zero] * d for _ in range(k)]
            Qs = [[zero] * k for _ in range(k)]
            for y in Y:
                y = [gmpy2.mpfr(gmpy2.mpq(int(v.p), int(v.q))) for v in y]
                w = [gmpy2.mpfr(1)] + y + [sum(v * v for v in y)]
                e = sum(a * b for a, b in zip(w, fg))
                g = [a + 2 * f2g * b for a, b in zip(f1g, y)]
                Tj = [[w[a] * g[c] for c in range(d)] for a in range(k)]
                for c in range(d):
                    Tj[1 + c][c] += e
                    Tj[k - 1][c] += 2 * e * y[c]
                for a in range(k):
                    ta, sa = Tj[a], Tsum[a]
                    for c in range(d):
                        sa[c] += ta[c]
                    qa = Qs[a]
                    for b in range(a, k):
                        tb = Tj[b]
                        qa[b] += sum(ta[c] * tb[c] for c in range(d))
            Tsum = [[to_mp(x) for x in row] for row in Tsum]
            Qs = [[to_mp(x) for x in row] for row in Qs]
        Q = mp.matrix(k, k)
        for a in range(k):
            for b in range(a, k):
                Q[a, b] = Q[b, a] = Qs[a][b] - sum(Tsum[a][c] * Tsum[b][c] for c in range(d)) / n
        # canonical: C = Ā − f1/(2 f2), r = √((|f1|² − 4 f0 f2)/(4 f2²))
        r2 = (sum(x * x for x in f1) - 4 * f0 * f2) / (4 * f2 * f2)
        r = mp.sqrt(r2)
        G = mp.matrix(d + 1, k)
        for c in range(d):
            G[c, 1 + c] = -1 / (2 * f2)
            G[c, k - 1] = f1[c] / (2 * f2 * f2)
        dr2 = [-1 / f2] + [x / (2 * f2 * f2) for x in f1] + [
            (-4 * f0 * 4 * f2 * f2 - (sum(x * x for x in f1) - 4 * f0 * f2) * 8 * f2) / (16 * f2**4)]
        for a in range(k):
            G[d, a] = dr2[a] / (2 * r)
        GP = G * P
        gram = GP * Q * GP.T
        for c in range(d):
            gram[c, c] += mp.one / n       # n (∂Ā/∂x_i)(∂Ā/∂x_i)ᵀ, ∂Ā/∂x_i = I/n on the centre rows
        if sigma is None:
            source = "residuals"
            lam1 = max(lam[0], mp.zero)
            dof = n - (d + 1)
            if lam1 == 0 or dof <= 0:
                sig = mp.zero
                warnings.append("the residuals vanish, so the noise estimated from them and the covariance are 0; "
                                "state a coordinate uncertainty (sigma) for a covariance")
            else:
                # f·w ≈ 2 r f2 times the point's distance from the circle
                sig = mp.sqrt(lam1 / dof) / (2 * r * abs(f2))
        else:
            source, sig = "stated", mp.mpf(sigma)
        s2 = sig**2
        floor = sensitivity.CORRELATION_FLOOR
        matrix = []
        for i in range(d + 1):
            row = []
            for j in range(d + 1):
                c = gram[i, j]
                if i != j and abs(c) <= floor * mp.sqrt(abs(gram[i, i] * gram[j, j])):
                    c = mp.zero
                row.append(float(c * s2))
            matrix.append(row)
    return matrix, sensitivity.canonical_names(feat), float(sig), source
