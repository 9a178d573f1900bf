"""Audit: does the certified reference land on the constructed minimum for hard designs?

Usage::

    .venv/bin/python benchmarks/audit_minima.py [--seeds 16] [--jobs 2] [--level higher]

The certificate proves a *local* minimum.  A null-space design knows its true
minimiser, so building many designs with fresh seeds and letting
``reference.datasets.generate.generate_document`` check each certified reference
against the construction's truth (within what rounding the coordinates
explains, from the sensitivities) counts how often the fitter would certify a
wrong basin.  For every registered (feature, criterion) it draws ``--seeds``
designs of ``--level`` (``higher`` alternates short arcs, small caps, narrow
sectors and strips with large residuals on few points), plus short torus
sectors (20°, 35° and 60° around the core, 120°–360° around the tube), which
the open suite leaves out.  It prints the datasets that fail and a count per
pair.  An audit, not a test: it asserts nothing and writes nothing.
"""
from __future__ import annotations

import argparse
import collections
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _one(job):
    import numpy as np

    from reference.datasets.generate import GenerationError, generate_document
    from reference.datasets.suites import _design, example_design

    kind, feature, criterion, level, seed, extra = job
    if kind == "suite":
        rng = np.random.default_rng(seed)
        design = _design(feature, criterion, level, int(rng.integers(0, 2**31 - 1)), rng)
    else:
        ext, tube = extra
        design = example_design("torus", extent_deg=ext, tube_extent_deg=tube, n_points=60, residual=1e-4,
                                seed=seed, position=500.0, size=100.0, minor_ratio=0.3)
    t0 = time.process_time()
    try:
        generate_document(design, id=f"audit-{feature}-{seed}", suite="audit", difficulty=level)
        return job, "ok", "", time.process_time() - t0
    except GenerationError as exc:
        return job, "wrong or uncertified", str(exc), time.process_time() - t0


def main() -> None:
    from reference.datasets.generate import GENERATED_PAIRS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=16)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--level", default="higher", choices=["lower", "average", "higher"])
    args = ap.parse_args()
    jobs = [("suite", f, c, args.level, 1000 + s, None) for f, c in GENERATED_PAIRS for s in range(args.seeds)]
    jobs += [("torus-sector", "torus", "orthogonal", "higher", s, (ext, tube))
             for ext in (20.0, 35.0, 60.0) for tube in (120.0, 240.0, 360.0) for s in (1, 2, 3)]
    counts = collections.defaultdict(lambda: [0, 0, 0.0])
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for job, status, message, seconds in pool.map(_one, jobs):
            key = (job[0], job[1], job[2])
            counts[key][1] += 1
            counts[key][2] = max(counts[key][2], seconds)
            if status == "ok":
                counts[key][0] += 1
            else:
                print(f"{job}: {message}", flush=True)
    print(f"{'designs':14s} {'feature':10s} {'criterion':12s} {'right':>7s} {'max CPU s':>10s}")
    for (kind, f, c), (ok, total, worst) in sorted(counts.items()):
        print(f"{kind:14s} {f:10s} {c:12s} {ok:3d}/{total:<3d} {worst:10.1f}")


if __name__ == "__main__":
    main()
