"""NIST conformance: fit every public NIST reference pair and compare, line by line.

Usage::

    .venv/bin/python benchmarks/nist_conformance.py [--root DIR] [--digits N] [--only FOLDER] [--diagnose]

For each pair (``FOLDER/STEM.ds`` + ``STEM.fit``) the table shows, per line
of the ``.fit`` file, fitref's value stated in NIST's representation
(:func:`reference.formats.nist.compare`), NIST's value, the digits of agreement
−log10(|ours − NIST| / scale) and the difference in units of the last digit
NIST printed.  With ``--diagnose`` (or automatically when a line differs by
more than the tolerance) the fit equations are evaluated at NIST's values in
60-digit arithmetic (:func:`reference.formats.nist.diagnose`) to tell which side is off.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from reference.geometry import CRITERIA  # noqa: E402
from reference.formats.io import read_fit, read_points  # noqa: E402
from reference.formats.nist import FOLDERS, NIST_CRITERION, check_pair, diagnose  # noqa: E402

TOLERANCE_ULPS = 5.0


def find_root(explicit=None) -> Path | None:
    """The pairs folder: --root, or the copy shipped in ``datasets/nist-pairs``."""
    cands = [Path(explicit)] if explicit else []
    cands += [HERE.parent / "datasets" / "nist-pairs"]
    for c in cands:
        if c.is_dir():
            return c
    return None


def pairs(root: Path):
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        for ds in sorted(folder.glob("*.ds"), key=lambda p: (len(p.stem), p.stem)):
            fit = ds.with_suffix(".fit")
            if fit.exists():
                yield folder.name, ds, fit


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root")
    ap.add_argument("--digits", type=int, default=25)
    ap.add_argument("--only", help="one folder, e.g. Cylinder")
    ap.add_argument("--diagnose", action="store_true")
    args = ap.parse_args(argv)
    root = find_root(args.root)
    if root is None:
        print("no NIST reference pairs found", file=sys.stderr)
        return 2
    summary = []
    for folder, ds, fitf in pairs(root):
        if args.only and folder != args.only:
            continue
        feature = FOLDERS.get(folder)
        if feature is None:
            print(f"\n{folder}/{ds.stem}: unknown folder, skipped")
            continue
        crit = NIST_CRITERION[feature]
        if crit not in CRITERIA.get(feature, ()):
            print(f"\n{folder}/{ds.stem}: {feature} ({crit}) is not implemented yet, skipped")
            summary.append((f"{folder}/{ds.stem}", "skipped", None, None, None))
            continue
        pts = read_points(ds)
        lines = read_fit(fitf, feature if feature != "line2d" else "line2d")
        t = time.perf_counter()
        result, ag, fixed = check_pair(feature, pts, lines, digits=args.digits)
        dt = time.perf_counter() - t
        print(f"\n{folder}/{ds.stem}  {feature} ({crit}), {len(pts)} points, {dt:.2f} s, "
              f"{result.status}, certified {result.certified_digits} digits, condition {result.condition:.1e}")
        if not ag:
            print(f"  {result.message}")
            summary.append((f"{folder}/{ds.stem}", result.status, None, None, dt))
            continue
        print(f"  {'line':>4} {'entry':<15} {'fitref':>30} {'NIST':>30} {'digits':>6} {'ulps':>6}")
        for a in ag:
            dg = "exact" if math.isinf(a.digits) else f"{a.digits:.1f}"
            print(f"  {a.line:>4} {a.name:<15} {a.ours:>30} {a.nist:>30} {dg:>6} {a.ulps:>6.2f}")
        worst = max(a.ulps for a in ag)
        least = min(a.digits for a in ag)
        summary.append((f"{folder}/{ds.stem}", result.status, least, worst, dt))
        if args.diagnose or worst > TOLERANCE_ULPS:
            d = diagnose(result, [r for r in _rows(pts, fixed)], lines)
            print(f"  diagnosis (60 digits): max|F| at NIST {d.gradient_nist:.2e}, at fitref {d.gradient_ours:.2e}; "
                  f"Σd²(NIST) − Σd²(fitref) = {d.objective_excess:.2e}; representation gap {d.representation_gap:.1e}")
            for name, off, b in zip(d.names, d.nist_offset, d.ours_bound):
                print(f"    {name:<15} NIST off by ≈ {off:.2e}   fitref bound {b:.1e}")
    print("\nsummary: pair, status, least digits of agreement, worst difference in NIST's last-digit units, seconds")
    for name, status, least, worst, dt in summary:
        if least is None:
            print(f"  {name:<22} {status}")
        else:
            flag = "" if worst <= TOLERANCE_ULPS else "   <-- beyond tolerance"
            print(f"  {name:<22} {status:<11} {least:6.1f} {worst:7.2f} {dt:7.2f}{flag}")
    return 0


def _rows(pts, fixed):
    col = fixed[0]
    for r in pts.rows:
        yield tuple(x for j, x in enumerate(r) if j != col) if col is not None else r


if __name__ == "__main__":
    raise SystemExit(main())
