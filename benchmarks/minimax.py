"""Benchmark: the certified minimum-zone circle of 10 000 points against a float64 linear program.

Usage::

    .venv/bin/python benchmarks/minimax.py [--points 10000] [--repeats 3] [--seed 3]

One run, on the same points: a roundness profile (a 5-lobed form plus
uniform noise) of 50 mm radius, 10 000 points written with 6 decimals.

* ``linprog`` — the float64 baseline: the minimum zone by sequential linear
  programming on the linearised problem (``scipy.optimize.linprog``, HiGHS,
  over all points, from the algebraic circle, until the step is below 10⁻¹²
  of the radius): what a careful float64 Chebyshev fitter does;
* ``fitref`` — ``fit("circle2d", points, criterion="minimum_zone")``: the
  search from several starts, the exchange over contact patterns and the
  exact certificate, parsing of the decimal strings included.

It prints the median wall time of each, their ratio (fitref / linprog), the
zones and their difference: the float64 answer's error, which the certified
bound settles.

Then, at 10³ and 10⁴ points of the same profile (``--global-sizes``), the
global certificate of the minimum-zone circle (``_annulus2d``) on its own
beside the local certificate (search, exchange and exact proof, the same
call without the global proof): its time, boxes, far radius and ball radius.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _points(n, seed):
    import numpy as np

    rng = np.random.default_rng(seed)
    t = rng.uniform(0, 2 * np.pi, n)
    r = 50 + 0.01 * np.sin(5 * t) + rng.uniform(-0.005, 0.005, n)
    return [[f"{100 + ri * np.cos(ti):.6f}", f"{-30 + ri * np.sin(ti):.6f}"] for ri, ti in zip(r, t)]


def _linprog_zone(X):
    """Float64 minimum zone by SLP on the full linearised problem (every point in every LP)."""
    import numpy as np
    from scipy.optimize import linprog

    A = np.column_stack([2 * X, np.ones(len(X))])
    c = np.linalg.lstsq(A, (X ** 2).sum(1), rcond=None)[0][:2]
    d = np.hypot(*(X - c).T)
    z = d.max() - d.min()
    delta = 0.1 * d.mean()
    n = len(X)
    while delta > 1e-12 * d.mean():
        u = (c - X) / d[:, None]
        Aub = np.vstack([np.column_stack([u, -np.ones(n), np.zeros(n)]),
                         np.column_stack([-u, np.zeros(n), np.ones(n)])])
        res = linprog([0, 0, 1, -1], A_ub=Aub, b_ub=np.concatenate([-d, d]),
                      bounds=[(-delta, delta)] * 2 + [(None, None)] * 2, method="highs")
        cn = c + res.x[:2]
        dn = np.hypot(*(X - cn).T)
        zn = dn.max() - dn.min()
        if zn < z:
            c, d, z = cn, dn, zn
            if np.max(np.abs(res.x[:2])) < 0.5 * delta:
                delta *= 0.5
        else:
            delta *= 0.25
    return c, z


def main(argv=None):
    import numpy as np
    from mpmath import mp

    from reference.fitting.fit import fit

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=10_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--global-sizes", default="1000,10000")
    args = ap.parse_args(argv)
    pts = _points(args.points, args.seed)
    X = np.array(pts, dtype=float)
    t_lp, t_ref = [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        c_lp, z_lp = _linprog_zone(X)
        t_lp.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        res = fit("circle2d", pts, criterion="minimum_zone")
        t_ref.append(time.perf_counter() - t0)
    lp, ref = statistics.median(t_lp), statistics.median(t_ref)
    print(f"{args.points} points, median of {args.repeats}")
    print(f"linprog (float64 SLP, all points) {lp:8.3f} s   zone {float(z_lp)!r}")
    print(f"fitref (certified)                {ref:8.3f} s   zone {res.parameters['zone']} ± {res.bounds['zone']}"
          f"  ({res.status}, {res.optimality}, contacts {res.contact['points']})")
    print(f"ratio fitref / linprog            {ref / lp:8.2f}")
    with mp.workdps(50):
        print(f"float64 zone − certified zone     {mp.nstr(mp.mpf(repr(float(z_lp))) - mp.mpf(res.parameters['zone']), 3)}")
        cx, cy = (mp.mpf(v) for v in res.parameters["center"])
        print(f"float64 centre error              {mp.nstr(mp.sqrt((mp.mpf(repr(float(c_lp[0]))) - cx) ** 2 + (mp.mpf(repr(float(c_lp[1]))) - cy) ** 2), 3)}")

    _global_vs_local([int(v) for v in args.global_sizes.split(",") if v], args.repeats, args.seed)


def _global_vs_local(sizes, repeats, seed):
    from reference.fitting.minimax._annulus2d import global_certificate
    from reference.fitting.minimax.radial import concentric_zone

    for n in sizes:
        pts = _points(n, seed)
        t_loc, t_glob, fig = [], [], {}
        for _ in range(repeats):
            t0 = time.perf_counter()
            concentric_zone(pts, dim=2, feature="circle2d", degenerate="collinear")
            t_loc.append(time.perf_counter() - t0)

            def timed(*a):
                t1 = time.perf_counter()
                out = global_certificate(*a)
                t_glob.append(time.perf_counter() - t1)
                fig.update(out[2], failure=out[0])
                return out
            sol = concentric_zone(pts, dim=2, feature="circle2d", degenerate="collinear", global_proof=timed)
        print(f"{n} points: local certificate {statistics.median(t_loc):7.3f} s, global certificate alone "
              f"{statistics.median(t_glob):7.3f} s ({sol.optimality}; {fig.get('boxes')} boxes, far radius "
              f"{fig.get('rho_far', float('nan')):.4g}, ball radius {fig.get('rho0', float('nan')):.4g}"
              f"{'' if fig.get('failure') is None else '; ' + fig['failure']})")


if __name__ == "__main__":
    main()
