"""``fitref compare`` with NIST ``.fit`` results: NIST's own reference fits scored against fitref's.

One small public pair per NIST feature that fitref fits (``datasets/nist-pairs``);
skipped by name where the feature is not registered yet.  The result must agree
with fitref's reference within the digits NIST printed.
"""
from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from reference.datasets.dataset_file import points_sha256, write_document
from reference.fitting.fit import fit
from reference.geometry import CRITERIA
from reference.formats.io import read_points, select_columns
from reference.formats.nist import NIST_CRITERION
from reference.datasets.suites import NIST_DIR
from service.cli import app

ROOT = NIST_DIR

# the smallest pair of each kind
PAIRS = [("Sphere", "sph20", "sphere"), ("Circle3d", "cir20", "circle3d"), ("Plane", "pla7", "plane"),
         ("Line3d", "lin17", "line3d"), ("Line2d", "lin2d16", "line2d"), ("Cylinder", "cyl23", "cylinder"),
         ("Cone", "con24", "cone")]


@pytest.mark.parametrize("folder, stem, feature", PAIRS)
def test_nist_fit_scores_as_conformant_against_fitref(tmp_path, folder, stem, feature):
    criterion = NIST_CRITERION[feature]
    if criterion not in CRITERIA.get(feature, ()):
        pytest.skip(f"{feature} ({criterion}) is not registered")
    dim = 2 if feature == "line2d" else 3
    rows, _, _ = select_columns(read_points(ROOT / folder / f"{stem}.ds"), dim)
    rows = [list(r) for r in rows]
    res = fit(feature, rows, criterion=criterion, digits=30)
    doc = {"id": f"nist-{stem}", "feature": feature, "criterion": criterion, "units": "mm", "points": rows,
           "points_sha256": points_sha256(rows), "reference": res.to_dict()}
    ds = tmp_path / f"{stem}.json"
    write_document(doc, ds)
    out = CliRunner().invoke(app, ["compare", str(ds), str(ROOT / folder / f"{stem}.fit"),
                                   "--mpe-length", "1e-4", "--mpe-angle", "1e-12", "--json"])
    assert out.exit_code == 0, out.output
    report = json.loads(out.stdout)
    assert report["verdict"] == "conformance"
    for name, m in report["measures"].items():
        # NIST's value agrees with fitref's within the digits NIST printed (≈20 for directions and
        # radii; its line and plane points are the centroid, printed with as few as 6 decimals)
        assert abs(float(m["value"])) <= float(m["bound"]), name
        assert float(m["bound"]) < (1e-5 if name == "separation" else 1e-14), name
