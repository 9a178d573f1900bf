"""Time to a certified fit against a float64 ``scipy.optimize.least_squares`` fit.

Usage::

    .venv/bin/python benchmarks/fit.py [--features sphere,cylinder] [--sizes 100,1000,10000,100000]
                                       [--digits 30] [--max-seconds 900] [--profile N]

For each feature and number of points n, the same data (5-decimal coordinates
of a feature far from the origin, with 0.01 mm noise) are fitted

* by ``reference.fit.fit`` to ``--digits`` certified digits (float64 start,
  mpmath Newton polish, interval Krawczyk certificate, sensitivities), and
* by ``scipy.optimize.least_squares`` (float64, MINPACK Levenberg-Marquardt,
  analytic Jacobian) from the same algebraic/closed-form start a user would take,

and the table gives both times and their ratio, plus the time per point of
the certified fit (linear growth in n means a constant column).  Features not
registered yet are listed and skipped.  Once a certified fit takes longer than
``--max-seconds``, larger n for that feature are skipped (the table says so).

``--profile N`` instead runs cProfile on one certified sphere fit (or
``--profile-feature``) at N points and prints the top functions.

Times are CPU times of this process (``time.process_time``): the sandbox's two
cores are shared, and wall-clock times there vary by a factor of 3 with the
load.  This is a benchmark, not a test: nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import cProfile
import math
import pstats
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from reference.fit import fit  # noqa: E402
from reference.geometry import FEATURES  # noqa: E402


# --- data ---------------------------------------------------------------------
def _unit(v):
    return v / np.linalg.norm(v)


def sphere_data(n, rng):
    c, r = np.array([312.5, -104.25, 77.0]), 25.0
    d = rng.standard_normal((n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    d[:, 2] = np.abs(d[:, 2])  # a hemisphere, as probed on a CMM
    x = c + (r + 0.01 * rng.standard_normal((n, 1))) * d
    return x


def cylinder_data(n, rng):
    a, axis, r, length = np.array([150.0, 220.0, -35.0]), _unit(np.array([0.3, -0.2, 0.93])), 12.5, 60.0
    e1 = _unit(np.cross(axis, [1.0, 0, 0]))
    e2 = np.cross(axis, e1)
    t = rng.uniform(0, length, n)
    ang = rng.uniform(0, 2 * np.pi, n)
    rr = r + 0.01 * rng.standard_normal(n)
    return a + t[:, None] * axis + rr[:, None] * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2)


DATA = {"sphere": sphere_data, "cylinder": cylinder_data}


def decimal_rows(x):
    return [[f"{v:.5f}" for v in row] for row in x]


# --- float64 baselines (scipy, analytic Jacobian) -----------------------------
def scipy_sphere(x):
    c0 = x.mean(axis=0)
    u = x - c0
    A = np.hstack([u, np.ones((len(u), 1))])
    sol = np.linalg.lstsq(A, -(u**2).sum(axis=1), rcond=None)[0]
    c = -sol[:3] / 2
    p0 = np.r_[c, math.sqrt(c @ c - sol[3])]

    def res(p):
        return np.linalg.norm(u - p[:3], axis=1) - p[3]

    def jac(p):
        w = u - p[:3]
        rho = np.linalg.norm(w, axis=1)
        return np.hstack([-w / rho[:, None], -np.ones((len(w), 1))])

    out = least_squares(res, p0, jac=jac, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    return out.x[:3] + c0, out.x[3]


def scipy_cylinder(x):
    """Axis a + t n with a = (a1, a2, 0), n ∝ (b1, b2, 1) in a frame whose z is the start axis."""
    c0 = x.mean(axis=0)
    u0 = x - c0
    w, V = np.linalg.eigh(u0.T @ u0)
    R = V[:, ::-1]  # columns: largest-spread direction first -> becomes z
    R = R[:, [1, 2, 0]]
    u = u0 @ R
    rho0 = np.hypot(u[:, 0], u[:, 1])
    p0 = np.array([0.0, 0.0, 0.0, 0.0, rho0.mean()])

    def parts(p):
        a = np.array([p[0], p[1], 0.0])
        m = np.array([p[2], p[3], 1.0])
        s = np.linalg.norm(m)
        nvec = m / s
        d = u - a
        h = d @ nvec
        perp = d - h[:, None] * nvec
        rho = np.linalg.norm(perp, axis=1)
        return s, h, perp, rho

    def res(p):
        return parts(p)[3] - p[4]

    def jac(p):
        s, h, perp, rho = parts(p)
        g = perp / rho[:, None]
        J = np.empty((len(u), 5))
        J[:, 0:2] = -g[:, 0:2]
        J[:, 2:4] = -(h[:, None] * g[:, 0:2]) / s
        J[:, 4] = -1.0
        return J

    out = least_squares(res, p0, jac=jac, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    p = out.x
    n = R @ _unit(np.array([p[2], p[3], 1.0]))
    return R @ np.array([p[0], p[1], 0.0]) + c0, n, p[4]


SCIPY = {"sphere": scipy_sphere, "cylinder": scipy_cylinder}


def time_best(f, *args, repeat=5, budget=2.0):
    best, t_all = math.inf, time.process_time()
    for _ in range(repeat):
        t = time.process_time()
        out = f(*args)
        best = min(best, time.process_time() - t)
        if time.process_time() - t_all > budget:
            break
    return best, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--features", default="sphere,cylinder")
    ap.add_argument("--sizes", default="100,1000,10000,100000")
    ap.add_argument("--digits", type=int, default=30)
    ap.add_argument("--max-seconds", type=float, default=900.0)
    ap.add_argument("--profile", type=int, default=0, metavar="N")
    ap.add_argument("--profile-feature", default="sphere")
    ap.add_argument("--seed", type=int, default=20240601)
    args = ap.parse_args(argv)

    if args.profile:
        rng = np.random.default_rng(args.seed)
        rows = decimal_rows(DATA[args.profile_feature](args.profile, rng))
        pr = cProfile.Profile()
        t = time.process_time()
        pr.enable()
        r = fit(args.profile_feature, rows, digits=args.digits)
        pr.disable()
        print(f"{args.profile_feature} n={args.profile}: {time.process_time() - t:.2f} s, {r.status}, "
              f"{r.certified_digits} digits, working {r.working_digits}")
        pstats.Stats(pr).sort_stats("cumulative").print_stats(30)
        pstats.Stats(pr).sort_stats("tottime").print_stats(20)
        return 0

    sizes = [int(s) for s in args.sizes.split(",")]
    print(f"certified {args.digits}-digit fit (reference.fit.fit) vs scipy.optimize.least_squares (float64, "
          "analytic Jacobian, method='lm'), same data, same run")
    print("CPU seconds (time.process_time)")
    print(f"{'feature':<9} {'n':>7} {'scipy s':>9} {'fitref s':>9} {'ratio':>8} {'µs/point':>9} {'status':<10} "
          f"{'digits':>6} {'|Δ| vs scipy':>12}")
    for feature in args.features.split(","):
        if feature not in FEATURES:
            print(f"{feature:<9} (not registered yet: skipped)")
            continue
        too_slow = False
        for n in sizes:
            if too_slow:
                print(f"{feature:<9} {n:>7} skipped: the previous size exceeded --max-seconds")
                continue
            rng = np.random.default_rng(args.seed + n)
            x = np.array([[float(v) for v in row] for row in decimal_rows(DATA[feature](n, rng))])
            rows = decimal_rows(x)
            t_sp, sp = time_best(SCIPY[feature], x)
            t = time.process_time()
            r = fit(feature, rows, digits=args.digits)
            t_ref = time.process_time() - t
            if r.status == "certified":
                ours = np.array([float(v) for v in r.parameters["center" if feature == "sphere" else "point"]])
                if feature == "sphere":
                    delta = max(np.max(np.abs(ours - sp[0])), abs(float(r.parameters["radius"]) - sp[1]))
                else:
                    delta = abs(float(r.parameters["radius"]) - sp[2])
            else:
                delta = math.nan
            print(f"{feature:<9} {n:>7} {t_sp:>9.4f} {t_ref:>9.2f} {t_ref / t_sp:>8.0f} {1e6 * t_ref / n:>9.0f} "
                  f"{r.status:<10} {r.certified_digits:>6} {delta:>12.1e}", flush=True)
            if t_ref > args.max_seconds:
                too_slow = True
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
