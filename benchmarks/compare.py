"""Time per comparison (``reference.compare.compare``) against the number of data points.

For each feature (sphere, cylinder, plane) and each n, a dataset is built in
float64: points on the feature with orthogonal noise (σ = 0.002 mm, 5
decimals, as the suites publish), the reference block the construction's
parameters written to 36 digits with a stated bound of 1e-30 (the comparison
does not need a certified fit to be timed).  Two submissions are scored:

* ``f64``: every parameter moved by about 1e-12 of its scale and written with
  17 significant digits (what a float64 fitter returns), and
* ``same``: the reference's own parameters (what ``benchmarks/load.py`` posts).

Each case is timed ``--repeat`` times (the median is printed), first with the
raw decimal strings and, when :func:`reference.compare.prepare` exists, with
the points prepared once (what the service's cache hands over; timed after one
warm-up comparison, which keeps the reference's distances with them).  Cases slower
than ``--budget`` seconds stop the larger sizes of that feature.  Usage:
``.venv/bin/python benchmarks/compare.py [--sizes 100,1000,10000,100000]``.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from reference import compare as C  # noqa: E402


def _s(x) -> str:
    return f"{x:.36g}"


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def dataset(feature: str, n: int, seed: int = 0):
    """(points, reference block, exact parameters as floats) for one feature."""
    rng = np.random.default_rng(seed)
    noise = 0.002 * rng.standard_normal(n)
    if feature == "sphere":
        c, r = np.array([120.5, -40.25, 310.0]), 25.0
        u = rng.standard_normal((n, 3))
        u /= np.linalg.norm(u, axis=1)[:, None]
        X = c + (r + noise)[:, None] * u
        params = {"center": list(c), "radius": r}
    elif feature == "cylinder":
        a, d, r = np.array([10.0, 20.0, -5.0]), _unit([0.3, -0.2, 1.0]), 12.0
        e1 = _unit(np.cross(d, [1.0, 0, 0]))
        e2 = np.cross(d, e1)
        t = rng.uniform(0, 2 * np.pi, n)
        z = rng.uniform(-40, 40, n)
        radial = np.cos(t)[:, None] * e1 + np.sin(t)[:, None] * e2
        X = a + z[:, None] * d + (r + noise)[:, None] * radial
        params = {"point": list(a), "direction": list(d), "radius": r}
    elif feature == "plane":
        a, nrm = np.array([5.0, -3.0, 40.0]), _unit([0.1, 0.2, 1.0])
        e1 = _unit(np.cross(nrm, [1.0, 0, 0]))
        e2 = np.cross(nrm, e1)
        uv = rng.uniform(-50, 50, (n, 2))
        X = a + uv[:, :1] * e1 + uv[:, 1:] * e2 + noise[:, None] * nrm
        params = {"point": list(a), "normal": list(nrm)}
    else:
        raise SystemExit(f"unknown feature {feature}")
    pts = [[f"{x:.5f}" for x in row] for row in X]
    ref = {"parameters": {k: ([_s(x) for x in v] if isinstance(v, list) else _s(v)) for k, v in params.items()}}
    ref["bounds"] = {k: (["1e-30"] * len(v) if isinstance(v, list) else "1e-30") for k, v in params.items()}
    return pts, ref, params


def submission_f64(feature, params, seed=1):
    rng = np.random.default_rng(seed)
    out = {}
    for k, v in params.items():
        if isinstance(v, list):
            scale = max(abs(x) for x in v) or 1.0
            out[k] = [f"{x + 1e-12 * scale * rng.standard_normal():.17g}" for x in v]
        else:
            out[k] = f"{v + 1e-12 * abs(v) * rng.standard_normal():.17g}"
    return {"feature": feature, "parameters": out}


def timed(fn, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="100,1000,10000,100000")
    ap.add_argument("--features", default="sphere,cylinder,plane")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--budget", type=float, default=30.0, help="seconds; a slower case skips larger sizes")
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    prepare = getattr(C, "prepare", None)
    print(f"{'feature':9s} {'n':>7s} {'submission':10s} {'raw points':>12s} {'prepared':>12s} {'prepare once':>13s}")
    for feature in args.features.split(","):
        for n in sizes:
            pts, ref, params = dataset(feature, n)
            slow = False
            for label, subm in (("f64", submission_f64(feature, params)),
                                ("same", {"feature": feature, "parameters": ref["parameters"]})):
                rep = args.repeat if n <= 10_000 else 1
                raw = timed(lambda: C.compare(feature, ref, subm, pts), rep)
                prep_s = once = "-"
                if prepare is not None:
                    t0 = time.perf_counter()
                    P = prepare(feature, pts)
                    once = f"{(time.perf_counter() - t0) * 1e3:10.2f} ms"
                    C.compare(feature, ref, subm, P)   # the reference's own distances are kept with P
                    prep_s = f"{timed(lambda: C.compare(feature, ref, subm, P), rep) * 1e3:9.2f} ms"
                print(f"{feature:9s} {n:7d} {label:10s} {raw * 1e3:9.2f} ms {prep_s:>12s} {once:>13s}", flush=True)
                slow = slow or raw > args.budget
            if slow:
                break
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
