"""Solving: a float64 Levenberg-Marquardt-damped Newton, then mpmath Newton.

Low precision to start, high precision to polish (mpmath's ``MDNewton``
advice): the float64 phase uses the same analytic gradient and Hessian as the
polish, run on numpy float arrays, and switches the axis mode with Hopp's
thresholds at the points where no old derivative information is reused
(seed 001, "Modified Levenberg-Marquardt Algorithm", steps 2 and 5).  The
polish is Newton's method with the exact Hessian, which converges
quadratically also on problems with large residuals, where Gauss-Newton would
be linear.  On well-conditioned data :func:`polish_ddb` takes two simplified
Newton steps in double-double balls instead, to a ~32-digit centre for the
certificate, and encloses J for it on the way.  Every step is kept in a
trace, which is evidence for the certificate.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from mpmath import mp

from ..numerics.arith import F64, GM, MP, gm_precision, to_mp
from ..geometry.base import Chart, Feature

__all__ = ["Step", "FloatSolution", "BallPolish", "solve_float", "solve_from", "solve_starts", "polish", "polish_ddb"]


@dataclass(frozen=True)
class Step:
    """One entry of the iteration trace."""

    phase: str          # "float64", "mode-switch" or "newton"
    iteration: int
    objective: float
    step: float         # largest scaled step component
    mode: str | None


@dataclass(frozen=True)
class FloatSolution:
    q: np.ndarray
    chart: Chart
    objective: float
    converged: bool
    trace: tuple
    hessian: np.ndarray
    gradient: np.ndarray


def _scaled_norm(s, q, scales):
    return float(np.max(np.abs(s) / (np.abs(q) + scales)))


def solve_float(feature: Feature, X: np.ndarray, q0, chart: Chart, scales, max_iter: int = 300) -> FloatSolution:
    """Damped Newton (Levenberg-Marquardt on the exact Hessian) in float64."""
    q = np.asarray(q0, dtype=float)
    trace = []
    E, g, H = feature.system(q, chart, X, F64, 2)
    mu = 1e-4
    converged = False
    prev_step = math.inf
    for it in range(max_iter):
        q_new, chart_new = feature.renormalize(q, chart)
        if chart_new != chart:
            q, chart = np.asarray(q_new, dtype=float), chart_new
            E, g, H = feature.system(q, chart, X, F64, 2)
            trace.append(Step("mode-switch", it, float(E), 0.0, chart.mode))
        if not (np.all(np.isfinite(H)) and np.all(np.isfinite(g)) and math.isfinite(E)):
            break
        D = np.maximum(np.abs(np.diag(H)), 1e-300)
        accepted = False
        while mu < 1e20:
            A = H + mu * np.diag(D)
            try:
                L = np.linalg.cholesky(A)
            except np.linalg.LinAlgError:
                mu *= 10
                continue
            s = -np.linalg.solve(L.T, np.linalg.solve(L, g))
            q_try = q + s
            E_try, _, _ = feature.system(q_try, chart, X, F64, 0)
            if math.isfinite(E_try) and E_try <= E * (1 + 1e-15) + 1e-300:
                accepted = True
                break
            if math.isfinite(E_try) and abs(E_try - E) <= 1e-12 * abs(E):
                # Near the minimum the decrease of E drowns in its rounding; the
                # gradient still tells whether the step went toward the stationary point.
                _, g_try, _ = feature.system(q_try, chart, X, F64, 1)
                if np.linalg.norm(g_try) < 0.5 * np.linalg.norm(g):
                    accepted = True
                    break
            mu *= 10
        if not accepted:
            # no decrease possible at float64 resolution: at a minimum or stuck
            converged = _scaled_norm(-np.linalg.lstsq(H, g, rcond=None)[0], q, scales) < 1e-9
            break
        step = _scaled_norm(s, q, scales)
        q = q_try
        E, g, H = feature.system(q, chart, X, F64, 2)
        trace.append(Step("float64", it, float(E), step, chart.mode))
        mu = max(mu / 30, 1e-14)
        if step < 1e-14 or (step < 1e-11 and step > 0.5 * prev_step):
            # below 1e-11 a step that no longer halves is rounding noise in the gradient
            # (far from the origin, q can cycle between float64 neighbours): the start is as good as float64 gets
            converged = True
            break
        prev_step = step
    return FloatSolution(q, chart, float(E), converged, tuple(trace), H, g)


def _evaluate(feature: Feature, q, chart: Chart, X, B, order: int):
    """(E, F, J) at the mpf point q in backend B (MP or GM), returned as mpf values.

    GM evaluates the same formulas in MPFR at ``mp.prec`` bits with rounding
    to nearest, which is the arithmetic of MP (mpmath rounds each operation to
    nearest at ``mp.prec`` too), at about a tenth of the cost; q goes in and
    the results come out exactly.
    """
    if B is MP:
        return feature.system(q, chart, X, MP, order)
    with gm_precision(mp.prec):
        E, g, H = feature.system([GM.number(x) for x in q], chart, X, GM, order)
    E = to_mp(E)
    g = None if g is None else np.array([to_mp(x) for x in g], dtype=object)
    if H is not None:
        H = np.array([[to_mp(x) for x in row] for row in H], dtype=object)
    return E, g, H


#: above twice this many points a float64 start is first solved on an evenly strided subsample of about this
#: many (:func:`subsample`): the search among starts costs O(subsample) per step, and only the final steps of
#: each start, from near its minimum, run over every point
SUBSAMPLE = 2000


def subsample(X: np.ndarray, m: int = SUBSAMPLE) -> np.ndarray:
    """Every k-th row of X, k = ⌈n / m⌉, when n > 2·m; else X itself (deterministic)."""
    n = X.shape[0]
    if n <= 2 * m:
        return X
    return X[:: -(-n // m)]


def solve_from(feature: Feature, X: np.ndarray, params: dict, size: float, rough: np.ndarray | None = None
               ) -> FloatSolution:
    """``solve_float`` from canonical float64 starting values, in their conventional sign and mode.

    With ``rough`` (fewer rows of the same data, e.g. :func:`subsample`) the
    start is first solved on those, and that minimiser is then solved on all
    of X: the result is X's float64 minimum near the start, with most of the
    iterations paid at the subsample's size.  A start that fails on the
    subsample is solved on X directly.
    """
    params = feature.orient(params)
    chart = feature.chart_for(params)
    q0 = feature.from_canonical(params, chart)
    scales = feature.scales(q0, size)
    if rough is not None and rough.shape[0] < X.shape[0]:
        first = feature.solve_float(rough, q0, chart, scales)
        if first.converged and math.isfinite(first.objective) and np.all(np.isfinite(first.q)):
            return feature.solve_float(X, first.q, first.chart, scales)
    return feature.solve_float(X, q0, chart, scales)


#: a start whose subsample minimum has more than this many times the lowest subsample minimum's objective is
#: not solved on all points (:func:`solve_starts`)
HOPELESS = 4.0


#: with at least this many starts, :func:`solve_starts` solves each on a screen of about SCREEN points first
SCREEN_STARTS = 5
SCREEN = 500


def _ok(sol: FloatSolution) -> bool:
    return sol.converged and math.isfinite(sol.objective) and bool(np.all(np.isfinite(sol.q)))


def _solve_shared(feature: Feature, X: np.ndarray, prev: FloatSolution, scales, shared: list) -> FloatSolution:
    """X's solution from ``prev``'s minimiser, or the one already found from a minimiser within 1e-8 of it."""
    v = feature.comparable(prev.q, prev.chart)
    for w, sol in shared:
        if v.shape == w.shape and np.max(np.abs(v - w)) <= 1e-8 * max(1.0, float(np.max(np.abs(w)))):
            return sol
    sol = feature.solve_float(X, prev.q, prev.chart, scales)
    shared.append((v, sol))
    return sol


def solve_starts(feature: Feature, X: np.ndarray, starts: list[dict], size: float, rough: np.ndarray | None = None
                 ) -> list[FloatSolution]:
    """One float64 solution per start, as ``[solve_from(feature, X, p, size, rough) for p in starts]`` would give.

    Without ``rough`` (or when it is all of X) that is what it does.  With it,
    every start is first solved on ``rough``, and only then on X, with three
    savings that leave the starts tried and the minima told apart by
    ``fit._distinct`` (1e-6 in the geometry, 1e-6 in the objective) as they
    were:

    * with ``SCREEN_STARTS`` (5) starts or more, each is solved first on a
      screen of about ``SCREEN`` (500) evenly strided points of ``rough``, a
      Newton step there costing half of one on 2000 points for a torus or a
      cone (measured: the starts of the benchmark's tori, 10⁴ points, in
      0.07 s instead of 0.16 s), and then on ``rough`` from the screen's
      minimum; a start that fails on the screen is solved on ``rough`` from
      the start.  (With fewer starts little is shared, and a circle's start
      from its middle principal axis, which walks 90 steps on 2000 points,
      can walk 270 on 500.)
    * starts whose minima on the screen, or on ``rough``, agree to 1e-8 of
      their size (as ``feature.comparable`` gives them) share one solve on
      the next points, from the first of them: solving from two points that
      close reaches the same minimum.  On well-behaved data every start
      reaches one minimum, and X is solved once instead of once per start (9
      for a cylinder, 11 for a cone).
    * a subsample minimum whose objective is more than ``HOPELESS`` (4) times
      the lowest one's (twice its rms residual) is not solved on X: it is
      returned as a solution that has not converged, at its subsample
      minimiser, with X's objective, gradient and Hessian there.  Such a
      minimum of the subsample cannot be the lowest of X, nor one with nearly
      its objective, which are all that a fit keeps of its starts; solving it
      on X is the search's most expensive part (a bad minimum of the
      subsample can be 20 Newton steps on X from any minimum of X).  It is
      solved on X after all when its objective there is not above twice the
      lowest solved one's, so that it is never what the fit takes for its
      lowest minimum.

    A start that fails on the subsample is solved on X directly, as in
    :func:`solve_from`.
    """
    if rough is None or rough.shape[0] >= X.shape[0]:
        return [solve_from(feature, X, params, size) for params in starts]
    screen = subsample(rough, SCREEN) if len(starts) >= SCREEN_STARTS else rough
    on_rough = []
    firsts = []
    for params in starts:
        params = feature.orient(params)
        chart = feature.chart_for(params)
        q0 = feature.from_canonical(params, chart)
        scales = feature.scales(q0, size)
        first = feature.solve_float(screen, q0, chart, scales) if screen.shape[0] < rough.shape[0] else None
        if first is not None and _ok(first):
            first = _solve_shared(feature, rough, first, scales, on_rough)
        else:
            first = feature.solve_float(rough, q0, chart, scales)
        firsts.append((q0, chart, scales, first, _ok(first)))
    # above rounding level: on exact data every minimum's objective is rounding noise, and 4 times noise is noise
    floor = 1e-20 * size * size * rough.shape[0]
    lowest = min((f.objective for _, _, _, f, ok in firsts if ok), default=math.inf)
    shared = []
    out = []
    left = []
    for q0, chart, scales, first, ok in firsts:
        if not ok:
            out.append(feature.solve_float(X, q0, chart, scales))
        elif first.objective > HOPELESS * lowest + floor:
            E, g, H = feature.system(first.q, first.chart, X, F64, 2)
            left.append(len(out))
            out.append(FloatSolution(first.q, first.chart, float(E), False, first.trace, H, g))
        else:
            out.append(_solve_shared(feature, X, first, scales, shared))
    # a start left out must not be what the fit takes for its lowest minimum: solve it after all if it could be
    solved = min((s.objective for i, s in enumerate(out) if i not in left and math.isfinite(s.objective)),
                 default=math.inf)
    for i in left:
        if not out[i].objective > 2 * solved:
            out[i] = feature.solve_float(X, out[i].q, out[i].chart, firsts[i][2])
    return out


def polish(feature: Feature, X_mp, q0, chart: Chart, scales, tol_digits: int, max_iter: int = 30,
           hessian=None, with_objective: bool = False, backend=MP):
    """Newton's method in the current mpmath precision; damped only if E rises.

    Returns (q, converged, trace), and the objective at q last when
    ``with_objective``.  Convergence: the scaled Newton step is below
    10^-tol_digits.  Once the full step is below 10^-(tol_digits/2), Newton's
    method is in its quadratic regime and the step is taken as it is: the
    decrease of E is then smaller than E's own rounding when the data lie far
    from the origin of their frame (range data from a scanner at the origin).

    With ``hessian`` (a float64 matrix at the float64 solution) the Newton
    matrix is held fixed (simplified Newton): only E and the equations F are
    evaluated in extended precision, and each step multiplies the error by
    about ‖I − H₆₄⁻¹J‖ ≈ κ·10⁻¹⁵, so a well-conditioned fit gains 14 digits or
    more per step at the price of one gradient instead of one Hessian.  The
    caller decides when κ is small enough.

    ``backend`` is MP (``X_mp`` of mpf) or GM (``X_mp`` of mpfr at ``mp.prec``
    bits); q, E and F are mpf either way.
    """
    q = [mp.mpf(float(x)) if not isinstance(x, type(mp.mpf(0))) else x for x in q0]
    trace = []
    tol = mp.mpf(10) ** (-tol_digits)
    quadratic = mp.mpf(10) ** (-(tol_digits // 2))
    simplified = hessian is not None
    if simplified:
        H64 = np.asarray(hessian, dtype=float)
    E, g, H = _evaluate(feature, q, chart, X_mp, backend, 1 if simplified else 2)
    prev_full = mp.inf

    def done(ok):
        return (q, ok, tuple(trace), E) if with_objective else (q, ok, tuple(trace))

    for it in range(max_iter):
        if simplified:
            try:
                s64 = np.linalg.solve(H64, -np.array([float(x) for x in g]))
            except np.linalg.LinAlgError:
                return done(False)
            if not np.all(np.isfinite(s64)):
                return done(False)
            s = [mp.mpf(float(x)) for x in s64]
        else:
            try:
                s = mp.lu_solve(mp.matrix(H.tolist()), -mp.matrix(list(g)))
            except ZeroDivisionError:
                return done(False)
            s = [s[i] for i in range(len(q))]
        full = max(abs(si) / (abs(qi) + sc) for si, qi, sc in zip(s, q, scales))
        lam = mp.mpf(1)
        for _ in range(40):
            q_try = [qi + lam * si for qi, si in zip(q, s)]
            # simplified Newton needs F at the new point anyway: get it with E, except
            # after the last step (full < tol returns below), where only E is used
            order = 1 if simplified and not full < tol else 0
            E_try, g_try, _ = _evaluate(feature, q_try, chart, X_mp, backend, order)
            if full < quadratic or feature.accepts(E_try, E):
                break
            lam /= 2
        else:
            return done(False)
        q = q_try
        E = E_try
        trace.append(Step("newton", it, float(E_try), float(lam * full), chart.mode))
        # judged on the full step: a step shortened by the line search proves nothing
        if full < tol:
            return done(True)
        if simplified:
            # a linearly converging step that no longer shrinks has reached the
            # rounding noise of F at this precision; the certificate, not this
            # test, decides how many digits that point is worth
            if it > 0 and lam == 1 and full >= prev_full / 2 and prev_full < quadratic:
                return done(True)
            prev_full = full
            g = g_try
        else:
            E, g, H = _evaluate(feature, q, chart, X_mp, backend, 2)
    return done(False)


#: the double-double polish starts only from a float64 solution this close to a zero of F (scaled step);
#: farther away the MPFR polish, with its line search, takes over
DDB_START = 1e-10
#: half-width of the box over which the double-double polish's second evaluation encloses J, relative to
#: |q_j| + scale_j: wide enough to hold the final centre and Krawczyk's boxes around it (~1e-31 away), narrow
#: enough that the width it gives J (~κ·2⁻⁷⁰ relative) adds nothing to ‖I − Y J(X)‖ (~κ·10⁻¹⁵ from Y alone)
DDB_BOX = 2.0**-70


@dataclass(frozen=True)
class BallPolish:
    """:func:`polish_ddb`'s outcome: the centre q, and J enclosed over the box [mid ± rad] around the step before it."""

    q: list             # mpf, each exactly a double-double
    converged: bool
    trace: tuple
    box_mid: list       # mpf: the iterate at which J was enclosed
    box_rad: list       # float: the box's half-widths
    J: object           # p×p balls (a DDBall or an object array of ball scalars) over that box; None if not converged


def polish_ddb(feature: Feature, X_ddb, q0, chart: Chart, scales, hessian) -> BallPolish:
    """Two steps of simplified Newton in double-double balls from the float64 solution ``q0``.

    F is evaluated in :data:`~reference.numerics.ddball.DDB` (about 106 bits,
    at numpy speed) with Newton's matrix held at its float64 value
    ``hessian``, as in :func:`polish`'s simplified mode.  From a converged
    float64 solution (q scaled-accurate to ~1e-16) the first step reaches the
    rounding noise of F in double-double (~1e-32 relative on well-conditioned
    data).  The second evaluation takes q as balls of half-width
    :data:`DDB_BOX`·(|q_j| + scale_j): its midpoints give F at the iterate (the
    midpoint arithmetic is that of a point), and the same pass encloses J over
    the whole box, which is what Krawczyk's test needs for every box it tries
    around the final point — enclosed to ~1e-24 relative instead of the float64
    intervals' γ_n Σ|·| (~1e-12 at 10⁴ points), so the certificate's box is as
    narrow as when the centre is polished to the working precision.  Converged
    when the second step is no larger than the step F's rounding alone could
    cause; that point is only a centre for Krawczyk's test
    (:mod:`reference.fitting.certify`), and the caller takes the MPFR route
    whenever this does not converge or the certificate is not as good.  A
    formula the balls cannot evaluate (a comparison on a ball) raises
    TypeError, ValueError or ArithmeticError, which the caller treats the
    same way.
    """
    from ..numerics.ddball import DDB, DDBall, ddb, to_mpf

    H64 = np.asarray(hessian, dtype=float)
    sc = np.asarray(scales, dtype=float)
    q = [mp.mpf(float(x)) for x in q0]
    trace = []
    failed = BallPolish(q, False, (), q, [], None)
    try:
        Hinv = np.linalg.inv(H64)
    except np.linalg.LinAlgError:
        return failed
    if not np.all(np.isfinite(Hinv)):
        return failed
    noise = math.inf
    for it in range(2):
        q_abs = np.abs(np.array([float(x) for x in q]))
        if it == 0:
            balls_q = [ddb(x) for x in q]
        else:
            rad = DDB_BOX * (q_abs + sc)
            balls_q = [DDBall(b.hi, b.lo, np.float64(r)) for b, r in zip((ddb(x) for x in q), rad)]
        E, F, J = feature.system(balls_q, chart, X_ddb, DDB, 1 if it == 0 else 2)
        balls = [ddb(f) for f in F]
        mid = np.array([float(b.hi) for b in balls])
        s64 = -(Hinv @ mid)
        if not np.all(np.isfinite(s64)):
            return failed
        full = float(np.max(np.abs(s64) / (q_abs + sc)))
        if it == 0:
            if not full < DDB_START:
                return failed
            # the largest step F's rounding alone could cause (|H⁻¹| times the radii), scaled
            radii = np.array([float(b.rad) for b in balls])
            noise = float(np.max((np.abs(Hinv) @ radii) / (q_abs + sc)))
            if not math.isfinite(noise):
                return failed
        else:
            box_mid, box_rad = q, [float(r) for r in rad]
        # q + s rounded to a double-double: the centre is then exactly what ddb() evaluates
        q = [to_mpf(ddb(qi + mp.mpf(float(si)))) for qi, si in zip(q, s64)]
        trace.append(Step("newton-dd", it, float(ddb(E).hi), full, chart.mode))
    if not full <= 2 * noise:
        return BallPolish(q, False, tuple(trace), q, [], None)
    return BallPolish(q, True, tuple(trace), box_mid, box_rad, J)
