"""The scanned suite: certified fits against float64 fits, and float64's error against the range noise.

Usage::

    .venv/bin/python benchmarks/scanned.py [--ids ID,ID] [--digits 30]

For every dataset of the committed ``scanned`` suite (polar rows of a sphere
target), by its own criterion:

* the CPU time of the certified reference fit (``reference.fitting.fit.fit`` with the
  stated range noise, sensitivities included) and of a float64 fit by
  ``scipy.optimize.least_squares`` (MINPACK LM, analytic Jacobian, from the
  algebraic sphere: ``tests.service.factories.scipy_range_sphere_fit``), and
  their ratio;
* how far the float64 fit lands from the reference (the comparison's
  ``separation`` and radius difference) and that distance as a fraction of
  the standard uncertainty of the centre propagated from the range noise.

Times are CPU times of this process (``time.process_time``); this is a
benchmark, nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main() -> None:
    from reference.compare import compare_dataset
    from reference.datasets.dataset_file import DATASETS_DIR, read_manifest
    from reference.fitting.fit import fit
    from tests.service.factories import scipy_range_sphere_fit

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ids", default="", help="comma-separated dataset ids (default: the whole scanned suite)")
    ap.add_argument("--digits", type=int, default=30)
    args = ap.parse_args()
    rows = [r for r in read_manifest(DATASETS_DIR)["datasets"] if r["suite"] == "scanned"]
    if args.ids:
        wanted = set(args.ids.split(","))
        rows = [r for r in rows if r["id"] in wanted]
    print(f"{'dataset':38s} {'n':>5s} {'range':>6s} {'σ mm':>5s} {'certified s':>11s} {'scipy s':>8s} {'ratio':>6s} "
          f"{'scipy sep mm':>12s} {'Δr mm':>9s} {'sep/u':>8s}")
    ratios = []
    if rows:
        # warm up scipy and the imports once, outside the timings
        first = json.loads((DATASETS_DIR / rows[0]["file"]).read_text())
        scipy_range_sphere_fit(first["points"], first["criterion"])
    for r in rows:
        doc = json.loads((DATASETS_DIR / r["file"]).read_text())
        crit, sigma = doc["criterion"], doc["design"]["noise_mm"]
        t0 = time.process_time()
        res = fit("sphere", doc["points"], criterion=crit, coordinates="polar", digits=args.digits, sigma=sigma)
        t_ref = time.process_time() - t0
        assert res.parameters == doc["reference"]["parameters"] or args.digits != 30
        reps = 0
        t0 = time.process_time()
        while True:
            params = scipy_range_sphere_fit(doc["points"], crit)
            reps += 1
            t_sc = (time.process_time() - t0) / reps
            if time.process_time() - t0 > 0.2 or reps >= 50:
                break
        rep = compare_dataset(doc, {"feature": "sphere", "parameters": params}).to_dict(doc["id"])
        sep = rep["measures"]["separation"]
        dr = rep["measures"]["radius_difference"]["value"]
        ratios.append(t_ref / t_sc)
        print(f"{doc['id']:38s} {doc['n_points']:5d} {doc['design']['range_m']:5.1f}m {sigma:5.2f} {t_ref:11.2f} "
              f"{t_sc:8.4f} {t_ref / t_sc:6.0f} {float(sep['value']):12.2e} {float(dr):9.1e} "
              f"{float(sep['deviation_to_noise']):8.1e}")
    if ratios:
        ratios.sort()
        print(f"\n{len(ratios)} datasets; certified/scipy time ratio median {ratios[len(ratios) // 2]:.0f}, "
              f"max {ratios[-1]:.0f}")


if __name__ == "__main__":
    main()
