"""Factories for the service tests: certified datasets built by the reference fitter from constructed points."""
from __future__ import annotations

import json
import math
from functools import lru_cache
from pathlib import Path

from reference.dataset_file import points_sha256, write_document
from reference.fit import fit


def sphere_points(n=24, center=(10.0, -4.0, 2.5), radius=5.0, wobble=1e-3):
    pts = []
    golden = math.pi * (3 - math.sqrt(5))
    for i in range(n):
        z = 1 - 2 * (i + 0.5) / n
        r = math.sqrt(1 - z * z)
        t = golden * i
        d = radius + wobble * math.sin(7 * i)
        p = (center[0] + d * r * math.cos(t), center[1] + d * r * math.sin(t), center[2] + d * z)
        pts.append([f"{x:.5f}" for x in p])
    return pts


def circle_points(n=16, center=(3.0, 4.0), radius=2.0, wobble=1e-3):
    pts = []
    for i in range(n):
        t = 2 * math.pi * i / n
        d = radius + wobble * math.cos(5 * i + 1)
        pts.append([f"{center[0] + d * math.cos(t):.5f}", f"{center[1] + d * math.sin(t):.5f}"])
    return pts


@lru_cache
def _document(feature: str, dataset_id: str, n: int, difficulty: str) -> str:
    pts = sphere_points(n) if feature == "sphere" else circle_points(n)
    res = fit(feature, pts)
    ref = res.to_dict()
    return json.dumps({
        "id": dataset_id, "suite": "open", "feature": feature, "criterion": "orthogonal", "units": "mm",
        "difficulty": difficulty, "n_points": len(pts), "points_sha256": points_sha256(pts),
        "reference": ref, "design": {"made_by": "tests.service.factories"}, "points": pts,
    })


def dataset_document(feature="sphere", dataset_id="sphere-test-001", n=24, difficulty="lower") -> dict:
    """A certified dataset document (cached: the fit runs once per argument set)."""
    return json.loads(_document(feature, dataset_id, n, difficulty))


def write_suite(root: Path, docs: list[dict]) -> Path:
    """Write documents and their manifest as the open suite lays them out."""
    root.mkdir(parents=True, exist_ok=True)
    entries = []
    for d in docs:
        write_document(d, root / f"{d['id']}.json")
        entries.append({"id": d["id"], "feature": d["feature"], "criterion": d["criterion"],
                        "difficulty": d.get("difficulty"), "n_points": len(d["points"]), "file": f"{d['id']}.json",
                        "points_sha256": d["points_sha256"]})
    (root / "manifest.json").write_text(json.dumps({"datasets": entries}))
    return root


def exact_parameters(doc: dict) -> dict:
    """The reference's own parameters, as a submission."""
    return dict(doc["reference"]["parameters"])


@lru_cache
def _directional_document(dataset_id: str, sigma: float, seed: int) -> str:
    # a sphere target scanned from the origin, as the scanned-sphere suite lays it out: Cartesian points
    # in the scanner's frame, the directional reference, its covariance from range noise
    from tests.reference.test_sphere_directional import cartesian_rows, scan

    pts = cartesian_rows(scan(sigma=sigma, step=0.006, seed=seed))
    ref = fit("sphere", pts, criterion="directional").to_dict()
    return json.dumps({
        "id": dataset_id, "suite": "open", "feature": "sphere", "criterion": "directional", "units": "mm",
        "difficulty": "average", "n_points": len(pts), "points_sha256": points_sha256(pts),
        "reference": ref, "design": {"made_by": "tests.service.factories"}, "points": pts,
    })


def directional_document(dataset_id="sphere-directional-test-001", sigma=5e-4, seed=3) -> dict:
    """A certified directional sphere dataset: a 100 mm target 5 m from the scanner, range noise ``sigma``."""
    return json.loads(_directional_document(dataset_id, sigma, seed))
