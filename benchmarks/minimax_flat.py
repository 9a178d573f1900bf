"""Benchmark: the certified minimum-zone plane (and line2d) of 10 000 points against float64 linprog.

Usage::

    .venv/bin/python benchmarks/minimax_flat.py [--points 10000] [--repeat 3] [--seed 7]

For each feature a constructed dataset (``reference.datasets.contacts``, level
``average``, 5 decimals) is solved by the exact solver
(``reference.fitting.minimax.<feature>``: hull, antipodal pairs, exact
containment, arb enclosures) and by the float64 baseline,
``reference.fitting.minimax._flat.float_minimum_zone`` — sequential linear
programming with ``scipy.optimize.linprog`` (HiGHS) on the linearised problem
from the least-squares normal — in the same run.  A third row solves 10 000
points on a shallow paraboloid cap (every point a hull vertex: the exact
solver's hardest flat case, where the candidate pruning does the work); its
reference is the float64 solver's zone, so only the agreement is shown.  It prints the best wall time
of ``--repeat`` runs of each, their ratio, and how far each zone is from the
construction's 60-digit truth.  Figures are ratios within one run: the machine
is shared.  A benchmark, not a test: it asserts nothing.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _best(fn, repeat):
    out, best = None, float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def main() -> None:
    import mpmath as mp
    import numpy as np

    from reference.datasets.contacts import line2d as c_line2d, plane as c_plane
    from reference.fitting.minimax import line2d as s_line2d, plane as s_plane
    from reference.fitting.minimax._flat import float_minimum_zone

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=10000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    print(f"{'feature':8} {'points':>7} {'exact s':>9} {'linprog s':>10} {'ratio':>6} "
          f"{'exact |Δzone|':>14} {'bound':>8} {'linprog |Δzone|':>16} {'LP steps':>8}")
    for name, con_mod, solver, normal_of in (
        ("plane", c_plane, s_plane, lambda t: [float(x) for x in t["normal"]]),
        ("line2d", c_line2d, s_line2d, lambda t: [-float(t["direction"][1]), float(t["direction"][0])]),
    ):
        rng = np.random.default_rng(args.seed)
        con = con_mod.CONSTRUCTIONS["minimum_zone"](rng, "average", args.points, 5)
        pts = [list(p) for p in con.points]
        X = np.array([[float(x) for x in p] for p in pts])
        sol, t_exact = _best(lambda: solver.SOLVERS["minimum_zone"](pts), args.repeat)

        def baseline():
            start = np.linalg.svd(X - X.mean(axis=0), full_matrices=False)[2][-1]
            return float_minimum_zone(X, start)

        (n, w, steps), t_lp = _best(baseline, args.repeat)
        with mp.workdps(60):
            truth = mp.mpf(con.truth["zone"])
            d_exact = abs(mp.mpf(sol.parameters["zone"]) - truth)
            d_lp = abs(mp.mpf(w) - truth)
        print(f"{name:8} {len(pts):7d} {t_exact:9.3f} {t_lp:10.3f} {t_exact / t_lp:6.2f} "
              f"{mp.nstr(d_exact, 2):>14} {sol.bounds['zone']:>8} {mp.nstr(d_lp, 2):>16} {steps:8d}")
    rng = np.random.default_rng(args.seed)
    xy = rng.uniform(-50, 50, size=(args.points, 2))
    X = np.c_[xy, 1e-4 * (xy**2).sum(axis=1)] + [100, 200, 300]
    pts = [[f"{v:.5f}" for v in p] for p in X]
    X = np.array([[float(v) for v in p] for p in pts])
    sol, t_exact = _best(lambda: s_plane.SOLVERS["minimum_zone"](pts), 1)
    (n, w, steps), t_lp = _best(lambda: float_minimum_zone(
        X, np.linalg.svd(X - X.mean(axis=0), full_matrices=False)[2][-1]), 1)
    with mp.workdps(60):
        d = abs(mp.mpf(sol.parameters["zone"]) - mp.mpf(w))
    print(f"{'cap':8} {len(pts):7d} {t_exact:9.3f} {t_lp:10.3f} {t_exact / t_lp:6.2f} {'(vs LP)':>14} "
          f"{sol.bounds['zone']:>8} {mp.nstr(d, 2):>16} {steps:8d}")


if __name__ == "__main__":
    main()
