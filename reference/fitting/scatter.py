"""The certified orthogonal hyperplane in n dimensions: the smallest eigenvector of the exact scatter matrix.

Seed 002 §4.2 ("Fitting by a Hyperplane"): the hyperplane minimising
Σ_i ((x_i − A)·N)² passes through the mean Ā of the points, and its unit
normal N is the eigenvector of the smallest eigenvalue of the scatter matrix
S = Σ_i (x_i − Ā)(x_i − Ā)ᵀ.  Both are computed from the exact decimals:

1. Ā and S are exact rationals (python-flint ``fmpq``);
2. the eigenvector is enclosed by :func:`reference.fitting.eigen._enclose`
   (residual bound of a rational approximation, Sylvester inertia of an
   exact LDLᵀ of S − τI proving the eigenvalue smallest and simple,
   Davis–Kahan sin θ), the same certificate as seed 002 §5.3's circles;
3. the published ``point`` is Ā itself (exact), the ``normal`` the enclosed
   unit vector with its largest component positive.

Covariance, first order, isotropic coordinate noise σ: with the spectrum
λ₁ < λ₂ ≤ … ≤ λ_n and eigenvectors v_k of S, dN = −(S − λ₁I)⁺ dS N and
Σ_i y_i = 0 give Cov Ā = σ² I/n, Cov(Ā, N) = 0 and
Cov N = σ² Σ_{k≥2} (λ₁ + λ_k)/(λ_k − λ₁)² v_k v_kᵀ, computed at
:data:`reference.fitting.sensitivity.WORK_BITS` bits.
"""
from __future__ import annotations

from flint import fmpq, fmpq_mat
from mpmath import iv, mp

from . import sensitivity
from ..errors import DegenerateDataError, InputError
from ..geometry.linear_models import interval, mp_of
from ..numerics.arith import iv_hi, iv_lo

__all__ = ["fit_scatter", "scatter_matrix"]

METHOD = "exact scatter matrix; eigenpair by residual bound, Sylvester inertia and Davis-Kahan"


def scatter_matrix(rows):
    """(exact mean, centred rows, S = Σ y yᵀ) of rational points ``rows``."""
    n, d = len(rows), len(rows[0])
    mean = [sum((x[j] for x in rows), fmpq(0)) / n for j in range(d)]
    Y = [[v - m for v, m in zip(x, mean)] for x in rows]
    Ym = fmpq_mat(n, d, [v for y in Y for v in y])
    return mean, Y, Ym.transpose() * Ym


def fit_scatter(feat, points, *, digits: int = 30, sigma=None):
    """The certified orthogonal hyperplane (see the module docstring) as a FitResult."""
    from .eigen import RELATIVE_GAP_WARNING, _enclose
    from .fit import STATUS_MESSAGES, FitResult, _failure, prepare_points
    from .linear import _publish, _rational

    dec, c0, centred, _ = prepare_points(points, feat.dim, centre=True)
    n, d = len(dec), feat.dim
    if n < feat.min_points:
        raise InputError(f"a {feat.name} in {d} dimensions needs at least {feat.min_points} points, got {n}")
    rows = [[_rational(v) for v in x] for x in centred]
    c0q = [_rational(c) for c in c0]
    mean, Y, S = scatter_matrix(rows)
    sig_digits = digits + 6
    bits = int((sig_digits + 30) * 3.33) + 64
    warnings = []
    saved = iv.prec
    try:
        with mp.workprec(bits):
            iv.prec = bits
            for extra in (40, 80, 160):
                got, why = _enclose(S, d, digits + extra)
                if got is None or got[-1] < mp.mpf(10) ** -(sig_digits + 6):
                    break
            if got is None:
                if "not separated" in why and _rank_deficient(S, d):
                    raise DegenerateDataError(feat.degenerate_sentence)
                return _failure(feat, feat.criterion, n, "uncertified",
                                why.replace("moment matrix", "scatter matrix"))
            box, mu, lam, tau, _ = got
            # the largest component positive, decided on the enclosure
            k = max(range(d), key=lambda i: (abs((iv_lo(box[i]) + iv_hi(box[i])) / 2), -i))
            if iv_lo(box[k]) <= 0 <= iv_hi(box[k]):
                return _failure(feat, feat.criterion, n, "uncertified",
                                "the sign of the normal's largest component could not be decided")
            if iv_hi(box[k]) < 0:
                box = [-b for b in box]
            point = [m + c for m, c in zip(mean, c0q)]
            canon = {"point": point, "normal": box}
            extent = max((abs(mp_of(v)) for x in rows for v in x), default=mp.zero) or mp.one
            values, bounds, certified = _publish(feat, canon, extent, sig_digits)
            lam1 = mp_of(mu)
            rms = mp.nstr(mp.sqrt(max(lam1, 0) / n), 20)
            objective = mp.nstr(lam1, 25)
            gap = (lam[1] - lam[0]) / lam[1] if lam[1] > 0 else mp.zero
            if gap < RELATIVE_GAP_WARNING:
                warnings.append(f"the two smallest eigenvalues of the scatter matrix are only {float(gap):.1e} apart "
                                f"(relative): the normal is fragile, and float64 software loses digits on it")
            cond = float((lam[-1] - lam[0]) / (lam[1] - lam[0]))
    finally:
        iv.prec = saved
    cov, sig, src = _covariance(feat, S, d, n, sigma, warnings)
    ill = not (cond < 1e8)
    if ill:
        warnings.append(f"the problem is ill-conditioned (scaled condition number {cond:.1e})")
    status = "certified" if certified >= digits else "uncertified"
    short = "" if status == "certified" else f" (certified {certified} of {digits} digits)"
    return FitResult(
        feature=feat.name, criterion=feat.criterion, n_points=n, parameters=values, bounds=bounds,
        certified_digits=certified, rms_residual=rms, objective=objective, condition=cond, status=status,
        message=STATUS_MESSAGES[status] + short, covariance=cov,
        covariance_parameters=sensitivity.canonical_names(feat), sigma=sig, sigma_source=src,
        working_digits=int(bits / 3.33), starts=1, distinct_minima=1, mode=None, ill_conditioned=ill,
        warnings=tuple(warnings), coordinates="cartesian", known={}, noise_in=(),
        internal={"c0": tuple(c0), "mean": tuple(mean), "feature": feat, "certificate": METHOD},
    )


def _rank_deficient(S, d) -> bool:
    """Whether the exact scatter matrix has rank below d − 1 (the points lie in a lower flat)."""
    return S.rank() < d - 1


def _covariance(feat, S, d, n, sigma, warnings):
    """(covariance rows of (point, normal), σ, source): the closed form of the module docstring at WORK_BITS."""
    with mp.workprec(sensitivity.WORK_BITS):
        E, Q = mp.eigsy(mp.matrix([[mp_of(S[i, j]) for j in range(d)] for i in range(d)]))
        order = sorted(range(d), key=lambda i: E[i])
        lam = [E[i] for i in order]
        V = [[Q[j, i] for j in range(d)] for i in order]
        if sigma is None:
            source = "residuals"
            dof = n - d
            if lam[0] <= 0 or dof <= 0:
                sig = mp.zero
                warnings.append("the residuals vanish, so the noise estimated from them and the covariance are 0; "
                                "state a coordinate uncertainty (sigma) for a covariance")
            else:
                sig = mp.sqrt(lam[0] / dof)
        else:
            source, sig = "stated", mp.mpf(sigma)
        s2 = sig**2
        CN = [[mp.zero] * d for _ in range(d)]
        for lk, vk in zip(lam[1:], V[1:]):
            w = (lam[0] + lk) / (lk - lam[0]) ** 2
            for a in range(d):
                for b in range(d):
                    CN[a][b] += w * vk[a] * vk[b]
        floor = sensitivity.CORRELATION_FLOOR
        out = [[0.0] * (2 * d) for _ in range(2 * d)]
        for a in range(d):
            out[a][a] = float(s2 / n)
            for b in range(d):
                c = CN[a][b]
                if a != b and abs(c) <= floor * mp.sqrt(abs(CN[a][a] * CN[b][b])):
                    c = mp.zero
                out[d + a][d + b] = float(c * s2)
    return out, float(sig), source
