"""Time per comparison on the committed 10 000-point datasets, by feature and kind of submission, against a baseline tree.

For each dataset of the ``scale`` suite (one per feature and criterion, 10 000
points; the 100 000-point sphere too) three kinds of submission are scored
with :func:`reference.compare.compare_dataset` on prepared points (what the
service does once a dataset is cached):

* ``float64``: the reference rounded to float64, each number moved by a few
  units in its last place (a float64 fitter that found the minimum: the
  commonest good result, and the hardest for the objective excess, since T
  equals R to about 16 digits);
* ``1e-10``: every number moved by about 1e-10 of itself (a result that is a
  little off);
* ``last digit``: the reference's own decimals with the last digit of one
  number changed (T equal to R to 36 digits).

Each kind is timed ``--repeat`` times after one warm-up comparison of that
kind (which makes the dataset's reference side, kept with the prepared points:
E_R, the moments or derivatives at R, the precise gradient that a last-digit
result needs); the median is printed, and the warm-ups' times in a second table
(the one-time work per dataset and reference that the first such result pays).  With ``--baseline PATH`` (another checkout of the project, e.g. a
``git worktree`` at an older commit) the same cases are timed there too, in
the same run, and the ratio printed.  Usage::

    .venv/bin/python benchmarks/scoring.py [--repeat 7] [--baseline /path/to/old/checkout]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from decimal import Decimal, localcontext
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
KINDS = ("float64", "1e-10", "last digit")


def _submission(ref: dict, kind: str, rng) -> dict:
    out = {}
    first = sorted(ref)[0]
    for k, v in ref.items():
        vals = v if isinstance(v, list) else [v]
        if kind == "last digit":
            new = list(vals)
            if k == first:
                d = Decimal(new[0])
                with localcontext() as ctx:
                    ctx.prec = 200      # exactly (the default context rounds to 28 digits)
                    new[0] = str(d + Decimal(1).scaleb(d.as_tuple().exponent))
        else:
            x = np.array([float(s) for s in vals])
            if kind == "float64":
                x = x + rng.integers(-8, 9, len(x)) * np.spacing(x)
            else:
                x = x * (1 + 1e-10 * rng.uniform(-1, 1, len(x)))
            new = [float(t) for t in x]
        out[k] = new if isinstance(v, list) else new[0]
    return out


def measure(repeat: int) -> dict:
    """{dataset id: {kind: median seconds}} for the scale suite, in this interpreter's ``reference``."""
    from reference.compare import compare_dataset, prepare
    from reference.datasets.dataset_file import read_document, read_manifest

    rng = np.random.default_rng(3)
    root = ROOT / "datasets"
    out = {}
    for e in read_manifest(root)["datasets"]:
        if e["suite"] != "scale":
            continue
        doc = read_document(root / e["file"])
        P = prepare(doc["feature"], doc["points"], coordinates=doc.get("coordinates", "cartesian"))
        ref = doc["reference"]["parameters"]
        out[e["id"]] = {}
        for kind in KINDS:
            t = time.process_time()
            compare_dataset(doc, {"feature": doc["feature"], "parameters": _submission(ref, kind, rng)}, points=P)
            out[e["id"]]["first " + kind] = time.process_time() - t
        for kind in KINDS:
            times = []
            for _ in range(repeat):
                sub = {"feature": doc["feature"], "parameters": _submission(ref, kind, rng)}
                t = time.process_time()
                compare_dataset(doc, sub, points=P)
                times.append(time.process_time() - t)
            out[e["id"]][kind] = statistics.median(times)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--baseline", type=Path, default=None, help="another checkout to time the same cases in")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)   # the baseline's own run
    args = ap.parse_args()
    if args.json:
        print(json.dumps(measure(args.repeat)))
        return 0
    base = None
    if args.baseline:
        env = {**os.environ, "PYTHONPATH": str(args.baseline.resolve())}
        # run in the baseline's directory: there its own ``reference`` comes first on the path
        code = ("import json, sys; sys.path.insert(1, sys.argv[2]); import scoring, reference; "
                "assert reference.__file__.startswith(sys.argv[1]), reference.__file__; "
                "scoring.ROOT = scoring.Path(sys.argv[1]); print(json.dumps(scoring.measure(int(sys.argv[3]))))")
        run = subprocess.run([sys.executable, "-c", code, str(args.baseline.resolve()), str(ROOT / "benchmarks"),
                              str(args.repeat)], env=env, cwd=args.baseline, capture_output=True, text=True,
                             check=True)
        base = json.loads(run.stdout.strip().splitlines()[-1])
    sys.path.insert(0, str(ROOT))
    now = measure(args.repeat)
    head = f"{'dataset':32s}" + "".join(f"{k:>14s}" for k in KINDS)
    print("CPU ms per comparison (median of", args.repeat, "), prepared points" +
          ("; in brackets the baseline's, then the ratio baseline/now" if base else ""))
    print(head)
    for ds, row in now.items():
        cells = []
        for k in KINDS:
            c = f"{row[k] * 1e3:.2f}"
            if base and ds in base:
                b = base[ds][k]
                c += f" [{b * 1e3:.0f}, {b / row[k]:.0f}x]"
            cells.append(f"{c:>14s}" if not base else f"  {c}")
        print(f"{ds:32s}" + "".join(cells))
    print("\nCPU ms of the first comparison of each kind (its one-time work per dataset and reference)" +
          ("; in brackets the baseline's" if base else ""))
    print(head)
    for ds, row in now.items():
        cells = []
        for k in KINDS:
            c = f"{row['first ' + k] * 1e3:.0f}"
            if base and ds in base and "first " + k in base[ds]:
                c += f" [{base[ds]['first ' + k] * 1e3:.0f}]"
            cells.append(f"{c:>14s}")
        print(f"{ds:32s}" + "".join(cells))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
