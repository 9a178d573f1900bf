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
    from .eigen import RELATIVE_GAP_WARNING, _enclose, enclose_narrowly
    from .fit import _failure, prepare_points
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
            got, why = enclose_narrowly(lambda dps: _enclose(S, d, dps), digits, mp.mpf(10) ** -(sig_digits + 6))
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
    return _result(feat, n, digits, bits, values, bounds, certified, rms, objective, cond, (cov, sig, src), warnings,
                   {"c0": tuple(c0), "mean": tuple(mean), "feature": feat, "certificate": METHOD})


def _result(feat, n, digits, bits, values, bounds, certified, rms, objective, cond, noise, warnings, internal):
    """The published FitResult of an exact scatter-matrix fit (the hyperplane's and the flat's)."""
    from .fit import STATUS_MESSAGES, FitResult

    cov, sig, src = noise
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
        warnings=tuple(warnings), coordinates="cartesian", known={}, noise_in=(), internal=internal,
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


# --------------------------------------------------------------------------------------------- the k-flat in n-D

FLAT_METHOD = ("exact scatter matrix; invariant subspace of the k largest eigenvalues by exact residual, proven gap "
               "(Sylvester inertia) and the Davis-Kahan sin-theta theorem")


def _dotq(a, b):
    return sum((x * y for x, y in zip(a, b)), fmpq(0))


def _enclose_flat(S, n, k, dps):
    """(U orthogonal rational columns, their squared norms D, sin Θ bound s as an mp upper bound, eigenvalue
    estimates descending) for the invariant subspace of the k largest eigenvalues of the exact S, or (None, why).

    With Q = U D^{-1/2} (orthonormal), M = QᵀSQ and R = SQ − QM:

    * ‖R‖_F² = Σ_m ‖(I − P̂) S u_m‖² / D_m, P̂ = Σ u_m u_mᵀ / D_m, exactly;
    * λ_min(M) > a: UᵀSU − a·diag(D) has k positive pivots (an exact LDLᵀ; M − aI is congruent to it);
    * exactly n − k eigenvalues of S lie below τ < a: S − τI has n − k negative pivots and no zero one;
    * Davis–Kahan: the sines of the angles between span U and the eigenvectors of the k largest eigenvalues
      satisfy ‖sin Θ‖_F ≤ ‖R‖_F / (a − τ), and ‖P − P̂‖₂ = ‖sin Θ‖₂ for the exact projector P.
    """
    from .eigen import _negative_pivots, _to_fmpq

    with mp.workdps(dps):
        E, Q = mp.eigsy(mp.matrix([[mp_of(S[i, j]) for j in range(n)] for i in range(n)]))
        order = sorted(range(n), key=lambda i: -E[i])
        lam = [E[i] for i in order]
        V = [[_to_fmpq(Q[j, order[m]]) for j in range(n)] for m in range(k)]
        a_est = lam[k - 1] - (lam[k - 1] - lam[k]) / 4
        tau_est = (lam[k] + a_est) / 2
        a, tau = _to_fmpq(a_est), _to_fmpq(tau_est)
    U = []
    for v in V:
        u = list(v)
        for w in U:
            c = _dotq(w, u) / _dotq(w, w)
            u = [x - c * y for x, y in zip(u, w)]
        U.append(u)
    D = [_dotq(u, u) for u in U]
    Um = fmpq_mat(n, k, [U[m][i] for i in range(n) for m in range(k)])
    SU = S * Um
    G = Um.transpose() * SU
    if not tau < a:
        return None, "the k-th and (k+1)-th eigenvalues of the scatter matrix are not separated"
    if _negative_pivots([[G[i, j] - (a * D[i] if i == j else 0) for j in range(k)] for i in range(k)]) != 0:
        return None, "the k-th largest eigenvalue of the scatter matrix could not be separated from the next one"
    pivots = _negative_pivots([[S[i, j] - (tau if i == j else 0) for j in range(n)] for i in range(n)])
    if pivots != n - k:
        return None, "the k-th largest eigenvalue of the scatter matrix could not be separated from the next one"
    RR = fmpq(0)
    for m in range(k):
        r = [SU[i, m] - sum((U[l][i] * G[l, m] / D[l] for l in range(k)), fmpq(0)) for i in range(n)]
        RR += _dotq(r, r) / D[m]
    s = iv_hi(iv.sqrt(interval(RR)) / interval(a - tau))
    return (U, D, s, lam), None


def _canonical_basis(P, n, k, B):
    """Pivoted Gram–Schmidt of the columns of the projector P (rows of B-numbers: iv or mp): (rows, pivot axes).

    Each step takes the axis whose remaining projection is longest (decided on midpoints; ties to the lower
    index); the direction has a positive component along its own axis, since the remaining projection of e_j
    has e_j-component equal to its squared length.
    """
    def mid(x):
        return (mp.mpf(x.a) + mp.mpf(x.b)) / 2 if hasattr(x, "a") else x

    cols = [[P[i][j] for i in range(n)] for j in range(n)]
    basis, axes = [], []
    for _ in range(k):
        best, best_len = None, None
        for j in range(n):
            if j in axes:
                continue
            r = cols[j]
            for b in basis:
                c = sum((x * y for x, y in zip(b, cols[j])), B.mpf(0))
                r = [x - c * y for x, y in zip(r, b)]
            ln = sum((x**2 for x in r), B.mpf(0))
            if best is None or mid(ln) > mid(best_len):
                best, best_len, best_j = r, ln, j
        norm = B.sqrt(best_len)
        basis.append([x / norm for x in best])
        axes.append(best_j)
    return basis, axes


def fit_flat(feat, points, *, digits: int = 30, sigma=None):
    """The certified orthogonal k-flat in n-D (seed 002 §4.3, "Fitting by a Flat") as a FitResult."""
    from .eigen import RELATIVE_GAP_WARNING, enclose_narrowly
    from .fit import _failure, prepare_points
    from .linear import _publish, _rational

    dec, c0, centred, _ = prepare_points(points, feat.dim, centre=True)
    N, n, k = len(dec), feat.dim, feat.k
    if N < feat.min_points:
        raise InputError(f"a flat of dimension {k} needs at least {feat.min_points} points, got {N}")
    rows = [[_rational(v) for v in x] for x in centred]
    c0q = [_rational(c) for c in c0]
    mean, Y, S = scatter_matrix(rows)
    if S.rank() < k:
        raise DegenerateDataError(feat.degenerate_sentence)
    sig_digits = digits + 6
    bits = int((sig_digits + 30) * 3.33) + 64
    warnings = []
    saved = iv.prec
    try:
        with mp.workprec(bits):
            iv.prec = bits
            got, why = enclose_narrowly(lambda dps: _enclose_flat(S, n, k, dps), digits,
                                        mp.mpf(10) ** -(sig_digits + 8), width=lambda got: got[2])
            if got is None:
                return _failure(feat, feat.criterion, N, "uncertified", why)
            U, D, s, lam = got
            width = iv.mpf([-s, s])
            P = [[interval(sum((U[m][i] * U[m][j] / D[m] for m in range(k)), fmpq(0))) + width for j in range(n)]
                 for i in range(n)]
            basis, axes = _canonical_basis(P, n, k, iv)
            point = [m + c for m, c in zip(mean, c0q)]
            canon = {"point": point, "directions": [x for row in basis for x in row]}
            extent = max((abs(mp_of(v)) for x in rows for v in x), default=mp.zero) or mp.one
            values, bounds, certified = _publish(feat, canon, extent, sig_digits)
            values["directions"] = [values["directions"][m * n:(m + 1) * n] for m in range(k)]
            bounds["directions"] = [bounds["directions"][m * n:(m + 1) * n] for m in range(k)]
            rest = mp_of(sum((S[i, i] for i in range(n)), fmpq(0))) - sum(lam[:k])
            rest = max(rest, mp.zero)
            rms = mp.nstr(mp.sqrt(rest / N), 20)
            objective = mp.nstr(rest, 25)
            gap = (lam[k - 1] - lam[k]) / lam[k - 1] if lam[k - 1] > 0 else mp.zero
            if gap < RELATIVE_GAP_WARNING:
                warnings.append(f"the k-th and (k+1)-th eigenvalues of the scatter matrix are only {float(gap):.1e} "
                                f"apart (relative): the flat is fragile, and float64 software loses digits on it")
            cond = float((lam[0] - lam[-1]) / (lam[k - 1] - lam[k]))
    finally:
        iv.prec = saved
    noise = _flat_covariance(feat, S, n, k, N, axes, rest, sigma, warnings)
    return _result(feat, N, digits, bits, values, bounds, certified, rms, objective, cond, noise, warnings,
                   {"c0": tuple(c0), "mean": tuple(mean), "feature": feat, "certificate": FLAT_METHOD,
                    "axes": tuple(axes), "dimension": k})


def _flat_covariance(feat, S, n, k, N, axes, rest, sigma, warnings):
    """σ² × (I/N for the point; J G Jᵀ for the directions), point and directions uncorrelated (Σ y_i = 0).

    J = ∂(directions)/∂(S_ab, a ≤ b): the projector's first-order change
    dP = Σ_{a top, b rest} (v_bᵀ dS v_a)/(λ_a − λ_b)(v_a v_bᵀ + v_b v_aᵀ), carried through the pivoted
    Gram–Schmidt (the pivots held) by central differences at 60 digits; G = Σ_i Σ_c ∂S/∂x_ic ∂S/∂x_icᵀ has
    entries δ_ad S_be + δ_ae S_bd + δ_bd S_ae + δ_be S_ad.
    """

    class _MP:
        mpf = staticmethod(mp.mpf)
        sqrt = staticmethod(mp.sqrt)

    def basis_of(P):
        cols = [[P[i][j] for i in range(n)] for j in range(n)]
        out = []
        for j in axes:
            r = cols[j]
            for b in out:
                c = mp.fsum(x * y for x, y in zip(b, cols[j]))
                r = [x - c * y for x, y in zip(r, b)]
            nr = mp.sqrt(mp.fsum(x * x for x in r))
            out.append([x / nr for x in r])
        return [x for row in out for x in row]

    with mp.workdps(60):
        Sm = [[mp_of(S[i, j]) for j in range(n)] for i in range(n)]
        E, Q = mp.eigsy(mp.matrix(Sm))
        order = sorted(range(n), key=lambda i: -E[i])
        lam = [E[i] for i in order]
        V = [[Q[j, i] for j in range(n)] for i in order]
        P0 = [[mp.fsum(V[m][i] * V[m][j] for m in range(k)) for j in range(n)] for i in range(n)]
        pairs = [(a, b) for a in range(n) for b in range(a, n)]
        h = mp.mpf(10) ** -20
        J = []
        for a, b in pairs:
            dP = [[mp.zero] * n for _ in range(n)]
            for t in range(k):
                for r in range(k, n):
                    # v_rᵀ E_ab v_t with E_ab symmetric (1 at (a, b) and (b, a))
                    c = V[r][a] * V[t][b] + (V[r][b] * V[t][a] if a != b else 0)
                    c /= lam[t] - lam[r]
                    for i in range(n):
                        for j in range(n):
                            dP[i][j] += c * (V[t][i] * V[r][j] + V[r][i] * V[t][j])
            plus = basis_of([[P0[i][j] + h * dP[i][j] for j in range(n)] for i in range(n)])
            minus = basis_of([[P0[i][j] - h * dP[i][j] for j in range(n)] for i in range(n)])
            J.append([(x - y) / (2 * h) for x, y in zip(plus, minus)])
        G = [[(Sm[b][e] if a == d else 0) + (Sm[b][d] if a == e else 0) + (Sm[a][e] if b == d else 0)
              + (Sm[a][d] if b == e else 0) for d, e in pairs] for a, b in pairs]
        if sigma is None:
            source = "residuals"
            dof = N * (n - k) - (k + 1) * (n - k)
            if rest <= 0 or dof <= 0:
                sig = mp.zero
                warnings.append("the residuals vanish, so the noise estimated from them and the covariance are 0; "
                                "state a coordinate uncertainty (sigma) for a covariance")
            else:
                sig = mp.sqrt(rest / dof)
        else:
            source, sig = "stated", mp.mpf(sigma)
        s2 = sig**2
        m = len(pairs)
        JG = [[mp.fsum(J[p][x] * G[p][q] for p in range(m)) for q in range(m)] for x in range(k * n)]
        C = [[mp.fsum(JG[x][q] * J[q][y] for q in range(m)) for y in range(k * n)] for x in range(k * n)]
        floor = sensitivity.CORRELATION_FLOOR
        size = n + k * n
        out = [[0.0] * size for _ in range(size)]
        for a in range(n):
            out[a][a] = float(s2 / N)
        for x in range(k * n):
            for y in range(k * n):
                c = C[x][y]
                if x != y and abs(c) <= floor * mp.sqrt(abs(C[x][x] * C[y][y])):
                    c = mp.zero
                out[n + x][n + y] = float(c * s2)
    return out, float(sig), source
