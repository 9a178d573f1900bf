"""Time to a certified fit against a float64 ``scipy.optimize.least_squares`` fit, stage by stage.

Usage::

    .venv/bin/python benchmarks/fit.py [--features line2d,...,torus,sphere-directional] [--sizes 100,1000,10000]
                                       [--digits 30] [--max-seconds 900] [--baseline PATH] [--profile N]

For each feature (``line2d line3d plane circle2d circle3d sphere cylinder cone
torus`` and ``sphere-directional``, range data) and number of points n, the same
data are fitted

* by ``reference.fitting.fit.fit`` to ``--digits`` certified digits (float64 start
  search, extended-precision Newton polish, interval Krawczyk certificate,
  extended-precision covariance), and
* by ``scipy.optimize.least_squares`` (float64, MINPACK Levenberg-Marquardt,
  ``method='lm'``) given an analytic Jacobian and the start a user would take:
  a closed form (principal axes for lines and planes, the algebraic fit for
  circles and spheres, principal axes for the cylinder) or, for the cone and
  the torus, whose closed-form starts are not a few lines, the nominal (design)
  axis a CMM user has, with radius and angle from the data.

The data are realistic per feature: 5-decimal coordinates of a feature placed
away from the origin with 0.01 mm noise; the directional sphere is a simulated
scan (``reference.datasets.scanned.simulate``: polar rows ``d φ θ`` of a 111 mm target
16.4 m from the scanner, 1.4 mm range noise, the grid chosen for about n rays).

Columns: scipy's time, the certified fit's time, their ratio, where the
certified fit's time goes (start search = the feature's closed-form starts and the float64 solves, polish = the
extended-precision Newton steps, certificate = Krawczyk's test, covariance =
``sensitivity.canonical_covariance``, other = parsing the decimals, publishing
and the rest), and the relative difference of the two fits' rms residuals (the
same minimum: float64's ~1e-10 or below).  Stage times are measured by wrapping
``reference.fitting.fit``'s calls to ``solve_from``, ``polish`` (and ``polish_ddb``), ``krawczyk``
(and ``krawczyk_balls``) and ``sensitivity.canonical_covariance``.

``--baseline PATH`` (a checkout of another commit, e.g. ``git worktree add
/tmp/fit-baseline <commit>``) also runs each row's certified fit with that
checkout's ``reference`` package, in a subprocess right after this one's, and
adds its time and the speed-up: the machine's load changes between runs, and
only figures from the same run compare.  Before a feature's first timed fit,
each process fits 50 points of it untimed: the first fit in a process pays
one-time costs (lazy imports, first calls into the arithmetic libraries, about
0.2 s), which otherwise fell on this checkout's first row only, while every
baseline row runs in a fresh process.

``--profile N`` instead runs cProfile on one certified fit of
``--profile-feature`` at N points and prints the top functions.

Times are CPU times (``time.process_time``): the sandbox's two cores are
shared, and wall-clock times there vary by a factor of 3 with the load.  This
is a benchmark, not a test: nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import cProfile
import json
import math
import os
import pstats
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

HERE = Path(__file__).resolve()


def _impl_path(argv):
    """The checkout whose ``reference`` package is timed: --impl PATH, else this one."""
    if argv is not None and "--impl" in argv:
        return Path(argv[argv.index("--impl") + 1]).resolve()
    return HERE.parent.parent


FEATURE_NAMES = ("line2d", "line3d", "plane", "circle2d", "circle3d", "sphere", "cylinder", "cone", "torus",
                 "sphere-directional")
NOISE = 0.01


# --- data ---------------------------------------------------------------------
def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _basis(axis):
    e1 = _unit(np.cross(axis, [1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.cross(axis, [0, 1.0, 0]))
    return e1, np.cross(axis, e1)


def line2d_data(n, rng):
    p, d = np.array([412.3, -87.6]), _unit([np.cos(0.4), np.sin(0.4)])
    t = rng.uniform(0, 90, n)
    nrm = np.array([-d[1], d[0]])
    return p + t[:, None] * d + NOISE * rng.standard_normal((n, 1)) * nrm


def line3d_data(n, rng):
    p, d = np.array([150.0, 220.0, -35.0]), _unit([0.3, -0.2, 0.93])
    return p + rng.uniform(0, 95, n)[:, None] * d + NOISE * rng.standard_normal((n, 3))


def plane_data(n, rng):
    c, nrm = np.array([210.0, -130.0, 55.0]), _unit([0.2, 0.3, 0.93])
    e1, e2 = _basis(nrm)
    s = rng.uniform(-20, 20, (n, 2))
    return c + s[:, :1] * e1 + s[:, 1:] * e2 + NOISE * rng.standard_normal((n, 1)) * nrm


def circle2d_data(n, rng):
    c, r = np.array([312.5, -104.25]), 30.2
    a = rng.uniform(0, 2 * np.pi, n)
    return c + (r + NOISE * rng.standard_normal((n, 1))) * np.c_[np.cos(a), np.sin(a)]


def circle3d_data(n, rng):
    c, nrm, r = np.array([150.0, 220.0, -35.0]), _unit([0.3, -0.2, 0.93]), 23.9
    e1, e2 = _basis(nrm)
    a = rng.uniform(0, 2 * np.pi, n)
    return c + r * (np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2) + NOISE * rng.standard_normal((n, 3))


def sphere_data(n, rng):
    c, r = np.array([312.5, -104.25, 77.0]), 25.0
    d = rng.standard_normal((n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    d[:, 2] = np.abs(d[:, 2])  # a hemisphere, as probed on a CMM
    return c + (r + NOISE * rng.standard_normal((n, 1))) * d


CYLINDER = (np.array([150.0, 220.0, -35.0]), _unit([0.3, -0.2, 0.93]), 12.5, 60.0)


def cylinder_data(n, rng):
    a, axis, r, length = CYLINDER
    e1, e2 = _unit(np.cross(axis, [1.0, 0, 0])), None
    e2 = np.cross(axis, e1)
    t = rng.uniform(0, length, n)
    ang = rng.uniform(0, 2 * np.pi, n)
    rr = r + NOISE * rng.standard_normal(n)
    return a + t[:, None] * axis + rr[:, None] * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2)


CONE = (np.array([-60.0, 45.0, 30.0]), _unit([0.2, 0.9, -0.3]), math.radians(25.5))  # apex, axis, half angle


def cone_data(n, rng):
    apex, axis, alpha = CONE
    e1, e2 = _basis(axis)
    h = rng.uniform(15, 55, n)
    ang = rng.uniform(0, 2 * np.pi, n)
    radial = np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2
    surf = apex + h[:, None] * axis + (h * math.tan(alpha))[:, None] * radial
    normal = math.cos(alpha) * radial - math.sin(alpha) * axis
    return surf + NOISE * rng.standard_normal((n, 1)) * normal


TORUS = (np.array([38.0, -25.0, 22.0]), _unit([0.1, 0.95, 0.3]), 27.3, 10.4)  # centre, axis, R, r


def torus_data(n, rng):
    c, axis, R, r = TORUS
    e1, e2 = _basis(axis)
    u = rng.uniform(0, 2 * np.pi, n)
    v = rng.uniform(0, 2 * np.pi, n)
    radial = np.cos(u)[:, None] * e1 + np.sin(u)[:, None] * e2
    tube = np.cos(v)[:, None] * radial + np.sin(v)[:, None] * axis
    return c + R * radial + (r + NOISE * rng.standard_normal((n, 1))) * tube


SCAN = dict(radius=111.0, range_m=16.4, azimuth_deg=45.2, elevation_deg=-18.3, noise_mm=1.4)


def scan_design(n, seed):
    """A scan of a sphere target whose grid puts about n rays on it (reference.datasets.scanned.ScanDesign)."""
    from reference.datasets.scanned import ScanDesign

    probe = ScanDesign(points_per_revolution=8192, seed=seed, **SCAN)
    per_rev = max(360, int(round(8192 * math.sqrt(n / probe.expected_points()))))
    return ScanDesign(points_per_revolution=per_rev, seed=seed, **SCAN)


def decimal_rows(x):
    return [[f"{v:.5f}" for v in row] for row in x]


def dataset(feature, n, seed):
    """(rows for reference.fitting.fit.fit, float64 array for scipy, fit keyword arguments)."""
    if feature == "sphere-directional":
        from reference.datasets.scanned import simulate

        design = scan_design(n, seed)
        rows, _ = simulate(design)
        return rows, np.array([[float(v) for v in r] for r in rows]), {
            "criterion": "directional", "coordinates": "polar", "sigma": design.noise_mm}
    rng = np.random.default_rng(seed)
    rows = decimal_rows(DATA[feature](n, rng))
    return rows, np.array([[float(v) for v in r] for r in rows]), {}


DATA = {"line2d": line2d_data, "line3d": line3d_data, "plane": plane_data, "circle2d": circle2d_data,
        "circle3d": circle3d_data, "sphere": sphere_data, "cylinder": cylinder_data, "cone": cone_data,
        "torus": torus_data}


# --- float64 baselines (scipy, analytic Jacobian) -----------------------------
def _lm(res, jac, p0):
    return least_squares(res, p0, jac=jac, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)


def _rms(r):
    return float(np.sqrt(np.mean(r**2)))


def _frame(x, which):
    """Centroid and a rotation whose third column is the principal axis of largest ('max') or least ('min') spread."""
    c0 = x.mean(axis=0)
    u0 = x - c0
    w, V = np.linalg.eigh(u0.T @ u0)      # ascending
    R = V[:, [1, 2, 0]] if which == "min" else V[:, [0, 1, 2]]
    return c0, R, u0 @ R


def _frame_axis(x, axis):
    """Centroid and a rotation whose third column is ``axis``."""
    c0 = x.mean(axis=0)
    e1, e2 = _basis(_unit(axis))
    R = np.c_[e1, e2, _unit(axis)]
    return c0, R, (x - c0) @ R


class _Axis:
    """h, ρ and their derivatives for an axis through a (3) with direction m = (b1, b2, 1)/s, in a frame."""

    def __init__(self, u, a, b):
        m = np.array([b[0], b[1], 1.0])
        self.s = np.linalg.norm(m)
        self.n = m / self.s
        self.d = u - a
        self.h = self.d @ self.n
        self.perp = self.d - self.h[:, None] * self.n
        self.rho = np.linalg.norm(self.perp, axis=1)
        self.g = self.perp / self.rho[:, None]

    # ∂h/∂a = −n, ∂ρ/∂a = −g, ∂h/∂b_j = perp_j / s, ∂ρ/∂b_j = −h g_j / s
    def dh_db(self):
        return self.perp[:, :2] / self.s

    def drho_db(self):
        return -(self.h[:, None] * self.g[:, :2]) / self.s


def scipy_line2d(x):
    c0 = x.mean(axis=0)
    u = x - c0
    w, V = np.linalg.eigh(u.T @ u)
    d = V[:, 1]
    p0 = np.array([math.atan2(d[1], d[0]), 0.0])

    def res(p):
        return u @ np.array([-math.sin(p[0]), math.cos(p[0])]) - p[1]

    def jac(p):
        return np.c_[u @ np.array([-math.cos(p[0]), -math.sin(p[0])]), -np.ones(len(u))]

    out = _lm(res, jac, p0)
    return _rms(res(out.x))


def scipy_line3d(x):
    _, _, u = _frame(x, "max")

    def res(p):
        return _Axis(u, np.array([p[0], p[1], 0.0]), p[2:4]).rho

    def jac(p):
        A = _Axis(u, np.array([p[0], p[1], 0.0]), p[2:4])
        return np.c_[-A.g[:, :2], A.drho_db()]

    out = _lm(res, jac, np.zeros(4))
    return _rms(res(out.x))


def scipy_plane(x):
    _, _, u = _frame(x, "min")

    def res(p):
        m = np.array([p[0], p[1], 1.0])
        return u @ m / np.linalg.norm(m) - p[2]

    def jac(p):
        m = np.array([p[0], p[1], 1.0])
        s = np.linalg.norm(m)
        nv = m / s
        h = u @ nv
        perp = u - h[:, None] * nv
        return np.c_[perp[:, :2] / s, -np.ones(len(u))]

    out = _lm(res, jac, np.zeros(3))
    return _rms(res(out.x))


def _algebraic_circle(u):
    A = np.hstack([u, np.ones((len(u), 1))])
    sol = np.linalg.lstsq(A, -(u**2).sum(axis=1), rcond=None)[0]
    c = -sol[:-1] / 2
    return np.r_[c, math.sqrt(c @ c - sol[-1])]


def _scipy_round(x):
    """Circle (2D) or sphere: the algebraic start, then LM on the radial residuals."""
    d = x.shape[1]
    u = x - x.mean(axis=0)

    def res(p):
        return np.linalg.norm(u - p[:d], axis=1) - p[d]

    def jac(p):
        w = u - p[:d]
        rho = np.linalg.norm(w, axis=1)
        return np.hstack([-w / rho[:, None], -np.ones((len(w), 1))])

    out = _lm(res, jac, _algebraic_circle(u))
    return _rms(res(out.x))


scipy_circle2d = scipy_sphere = _scipy_round


def scipy_circle3d(x):
    """Principal plane, the algebraic circle in it; residuals (h, ρ − r) per point."""
    _, _, u = _frame(x, "min")
    c = _algebraic_circle(u[:, :2])
    p0 = np.array([c[0], c[1], 0.0, 0.0, 0.0, c[2]])
    n = len(u)

    def res(p):
        A = _Axis(u, p[:3], p[3:5])
        return np.r_[A.h, A.rho - p[5]]

    def jac(p):
        A = _Axis(u, p[:3], p[3:5])
        J = np.zeros((2 * n, 6))
        J[:n, :3] = -A.n
        J[:n, 3:5] = A.dh_db()
        J[n:, :3] = -A.g
        J[n:, 3:5] = A.drho_db()
        J[n:, 5] = -1.0
        return J

    out = _lm(res, jac, p0)
    return _rms(res(out.x)) * math.sqrt(2)   # per point: √(h² + (ρ − r)²)


def scipy_cylinder(x):
    """Axis a + t n with a = (a1, a2, 0), n ∝ (b1, b2, 1) in the frame whose z is the largest spread."""
    _, _, u = _frame(x, "max")
    p0 = np.array([0.0, 0.0, 0.0, 0.0, np.hypot(u[:, 0], u[:, 1]).mean()])

    def res(p):
        return _Axis(u, np.array([p[0], p[1], 0.0]), p[2:4]).rho - p[4]

    def jac(p):
        A = _Axis(u, np.array([p[0], p[1], 0.0]), p[2:4])
        return np.c_[-A.g[:, :2], A.drho_db(), -np.ones(len(u))]

    out = _lm(res, jac, p0)
    return _rms(res(out.x))


def scipy_cone(x):
    """d = (ρ − r0) cos α − h sin α, axis point at the centroid's section; start: the nominal axis."""
    _, _, u = _frame_axis(x, CONE[1])
    rho = np.hypot(u[:, 0], u[:, 1])
    p0 = np.array([0.0, 0.0, 0.0, 0.0, rho.mean(), CONE[2]])

    def res(p):
        A = _Axis(u, np.array([p[0], p[1], 0.0]), p[2:4])
        return (A.rho - p[4]) * math.cos(p[5]) - A.h * math.sin(p[5])

    def jac(p):
        A = _Axis(u, np.array([p[0], p[1], 0.0]), p[2:4])
        c, s = math.cos(p[5]), math.sin(p[5])
        return np.c_[-c * A.g[:, :2] + s * A.n[:2], c * A.drho_db() - s * A.dh_db(), -c * np.ones(len(u)),
                     -(A.rho - p[4]) * s - A.h * c]

    out = _lm(res, jac, p0)
    return _rms(res(out.x))


def scipy_torus(x):
    """d = √(h² + (ρ − R)²) − r about a centre a (3); start: the nominal axis, R and r from the data."""
    _, _, u = _frame_axis(x, TORUS[1])
    rho = np.hypot(u[:, 0], u[:, 1])
    R0 = rho.mean()
    p0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, R0, math.sqrt(np.mean(u[:, 2] ** 2 + (rho - R0) ** 2))])

    def parts(p):
        A = _Axis(u, p[:3], p[3:5])
        t = A.rho - p[5]
        return A, t, np.sqrt(A.h**2 + t**2)

    def res(p):
        return parts(p)[2] - p[6]

    def jac(p):
        A, t, D = parts(p)
        wh, wr = (A.h / D)[:, None], (t / D)[:, None]
        return np.c_[-wh * A.n - wr * A.g, wh * A.dh_db() + wr * A.drho_db(), -(t / D), -np.ones(len(u))]

    out = _lm(res, jac, p0)
    return _rms(res(out.x))


def scipy_sphere_directional(rows):
    """Polar rows d φ θ: residual d − t(c, r), t the near intersection of the ray with the sphere."""
    d, phi, th = rows[:, 0], rows[:, 1], rows[:, 2]
    e = np.c_[np.cos(phi) * np.cos(th), np.sin(phi) * np.cos(th), np.sin(th)]
    x = d[:, None] * e
    c0 = x.mean(axis=0)
    p0 = _algebraic_circle(x - c0)
    p0[:3] += c0

    def parts(p):
        w = e @ p[:3]
        sq = np.sqrt(np.maximum(w**2 - p[:3] @ p[:3] + p[3] ** 2, 0.0))
        return w, sq

    def res(p):
        w, sq = parts(p)
        return d - (w - sq)

    def jac(p):
        w, sq = parts(p)
        dt_dc = e - (w[:, None] * e - p[:3]) / sq[:, None]
        return -np.c_[dt_dc, -p[3] / sq]

    out = _lm(res, jac, p0)
    return _rms(res(out.x))


SCIPY = {"line2d": scipy_line2d, "line3d": scipy_line3d, "plane": scipy_plane, "circle2d": scipy_circle2d,
         "circle3d": scipy_circle3d, "sphere": scipy_sphere, "cylinder": scipy_cylinder, "cone": scipy_cone,
         "torus": scipy_torus, "sphere-directional": scipy_sphere_directional}


def time_best(f, *args, repeat=5, budget=2.0):
    best, t_all = math.inf, time.process_time()
    for _ in range(repeat):
        t = time.process_time()
        out = f(*args)
        best = min(best, time.process_time() - t)
        if time.process_time() - t_all > budget:
            break
    return best, out


# --- the certified fit, stage by stage ---------------------------------------
STAGES = ("start", "polish", "certificate", "covariance")


class _StageTimer:
    """Wraps reference.fitting.fit's stage functions and adds up their CPU time."""

    def __init__(self):
        import reference.fitting.fit as rf

        self.rf = rf
        self.times = dict.fromkeys(STAGES, 0.0)
        self.patches = [(rf, "solve_from", "start"), (rf, "polish", "polish"), (rf, "krawczyk", "certificate"),
                        (rf.sensitivity, "canonical_covariance", "covariance")]
        if hasattr(rf, "solve_starts"):         # the starts solved together (a checkout from before has none)
            self.patches.append((rf, "solve_starts", "start"))
        # the double-double polish and the certificate centred there (where the checkout has them)
        self.patches += [(rf, name, stage) for name, stage in (("polish_ddb", "polish"), ("krawczyk_balls", "certificate"))
                         if hasattr(rf, name)]

    def _wrap(self, fn, stage):
        def timed(*a, **k):
            t = time.process_time()
            try:
                return fn(*a, **k)
            finally:
                self.times[stage] += time.process_time() - t
        return timed

    def __enter__(self):
        self.saved = [(m, name, getattr(m, name)) for m, name, _ in self.patches]
        for (m, name, stage), (_, _, fn) in zip(self.patches, self.saved):
            setattr(m, name, self._wrap(fn, stage))
        # the feature's closed-form starts are part of the start search too
        self.features = []
        get_feature = self.rf.get_feature

        def timed_feature(*a, **k):
            feat = get_feature(*a, **k)
            if "initial_estimates" not in vars(feat):
                object.__setattr__(feat, "initial_estimates", self._wrap(feat.initial_estimates, "start"))
                self.features.append(feat)
            return feat

        self.saved_get_feature = get_feature
        self.rf.get_feature = timed_feature
        return self

    def __exit__(self, *exc):
        for m, name, fn in self.saved:
            setattr(m, name, fn)
        self.rf.get_feature = self.saved_get_feature
        for feat in self.features:
            object.__delattr__(feat, "initial_estimates")


def certified(feature, rows, kw, digits):
    """(CPU seconds, stage seconds, result) of one reference.fitting.fit.fit."""
    from reference.fitting.fit import fit

    name = "sphere" if feature == "sphere-directional" else feature
    with _StageTimer() as st:
        t = time.process_time()
        r = fit(name, rows, digits=digits, **kw)
        total = time.process_time() - t
    return total, st.times, r


def warm_up(feature, args):
    """One untimed 50-point fit of ``feature``, so that no timed fit pays a process's one-time costs."""
    rows, _, kw = dataset(feature, 50, args.seed)
    certified(feature, rows, kw, args.digits)


def _run_baseline(path, feature, n, args):
    """The same row's certified fit with the checkout at ``path`` (a subprocess), as a dict."""
    env = {**os.environ, "PYTHONPATH": str(path)}
    cmd = [sys.executable, str(HERE), "--impl", str(path), "--one", feature, "--sizes", str(n),
           "--digits", str(args.digits), "--seed", str(args.seed)]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=str(path))
    if done.returncode != 0:
        return {"error": done.stderr.strip().splitlines()[-1] if done.stderr.strip() else f"exit {done.returncode}"}
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    sys.path.insert(0, str(_impl_path(argv)))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--features", default=",".join(FEATURE_NAMES))
    ap.add_argument("--sizes", default="100,1000,10000")
    ap.add_argument("--digits", type=int, default=30)
    ap.add_argument("--max-seconds", type=float, default=900.0)
    ap.add_argument("--baseline", metavar="PATH", help="a checkout whose certified fits run alongside, for comparison")
    ap.add_argument("--impl", metavar="PATH", help=argparse.SUPPRESS)
    ap.add_argument("--one", metavar="FEATURE", help=argparse.SUPPRESS)  # one certified fit, as JSON (for --baseline)
    ap.add_argument("--profile", type=int, default=0, metavar="N")
    ap.add_argument("--profile-feature", default="sphere")
    ap.add_argument("--seed", type=int, default=20240601)
    args = ap.parse_args(argv)
    features = args.features.split(",")
    unknown = [f for f in features + ([args.one] if args.one else []) if f not in FEATURE_NAMES]
    if unknown:
        ap.error(f"unknown feature(s) {', '.join(unknown)}; known: {', '.join(FEATURE_NAMES)}")
    sizes = [int(s) for s in args.sizes.split(",")]

    if args.one:
        rows, _, kw = dataset(args.one, sizes[0], args.seed + sizes[0])
        warm_up(args.one, args)
        total, stages, r = certified(args.one, rows, kw, args.digits)
        print(json.dumps({"total": total, "stages": stages, "status": r.status, "n": len(rows)}))
        return 0

    if args.profile:
        rows, _, kw = dataset(args.profile_feature, args.profile, args.seed + args.profile)
        pr = cProfile.Profile()
        t = time.process_time()
        pr.enable()
        _, stages, r = certified(args.profile_feature, rows, kw, args.digits)
        pr.disable()
        print(f"{args.profile_feature} n={len(rows)}: {time.process_time() - t:.2f} s, {r.status}, "
              f"{r.certified_digits} digits, working {r.working_digits}; "
              + ", ".join(f"{k} {v:.2f} s" for k, v in stages.items()))
        pstats.Stats(pr).sort_stats("cumulative").print_stats(30)
        pstats.Stats(pr).sort_stats("tottime").print_stats(20)
        return 0

    print(f"certified {args.digits}-digit fit (reference.fitting.fit.fit) vs scipy.optimize.least_squares (float64, "
          "analytic Jacobian, method='lm'), same data, same run; CPU seconds (time.process_time)")
    print("stages of the certified fit: start search / polish / certificate / covariance / other")
    head = (f"{'feature':<18} {'n':>6} {'scipy':>7} {'fitref':>7} {'ratio':>6}  {'start/polish/cert/cov/other':<30} "
            f"{'status':<10} {'digits':>6} {'Δrms':>8}")
    if args.baseline:
        head += f"  {'baseline':>8} {'ratio':>6} {'speed-up':>8}  {'baseline stages':<30}"
    print(head)
    for feature in features:
        too_slow = False
        warm_up(feature, args)
        for n in sizes:
            if too_slow:
                print(f"{feature:<18} {n:>6} skipped: the previous size exceeded --max-seconds")
                continue
            rows, x, kw = dataset(feature, n, args.seed + n)
            t_sp, sp_rms = time_best(SCIPY[feature], x)
            t_ref, st, r = certified(feature, rows, kw, args.digits)
            other = t_ref - sum(st.values())
            stages = "/".join(f"{st[k]:.2f}" for k in STAGES) + f"/{other:.2f}"
            if r.status == "certified":
                drms = abs(float(r.rms_residual) - sp_rms) / float(r.rms_residual)
            else:
                drms = math.nan
            line = (f"{feature:<18} {len(rows):>6} {t_sp:>7.4f} {t_ref:>7.2f} {t_ref / t_sp:>6.0f}  {stages:<30} "
                    f"{r.status:<10} {r.certified_digits:>6} {drms:>8.0e}")
            if args.baseline:
                b = _run_baseline(args.baseline, feature, n, args)
                if "error" in b:
                    line += f"  baseline failed: {b['error']}"
                else:
                    bs = "/".join(f"{b['stages'][k]:.2f}" for k in STAGES) + f"/{b['total'] - sum(b['stages'].values()):.2f}"
                    line += (f"  {b['total']:>8.2f} {b['total'] / t_sp:>6.0f} {b['total'] / t_ref:>7.2f}×  {bs:<30}"
                             + ("" if b["status"] == "certified" else f" {b['status']}"))
            print(line, flush=True)
            if t_ref > args.max_seconds:
                too_slow = True
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
