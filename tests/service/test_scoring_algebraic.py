"""The service's scoring (evaluations) of the exact criteria and the paraboloid, through its prepared-points cache."""
from __future__ import annotations

from reference.datasets.dataset_file import points_sha256
from reference.fitting.fit import fit
from service.services.scoring import measures_for, score

from ..reference.compare_cases import sphere_points


def _dataset(feature, criterion, pts):
    return {"id": f"t-{feature}-{criterion}", "feature": feature, "criterion": criterion, "units": "mm",
            "points": pts, "points_sha256": points_sha256(pts),
            "reference": fit(feature, pts, criterion=criterion).to_dict()}


def test_evaluations_of_exact_criteria_report_the_criterion_and_its_excess():
    pts = sphere_points([10, 20, 30], 5, n=25, seed=3)
    for criterion in ("squared_lengths", "quadratic_coefficients"):
        ds = _dataset("sphere", criterion, pts)
        orth = fit("sphere", pts)
        for _ in range(2):          # the second time from the prepared-points cache
            rep = score(dataset=ds, parameters=orth.parameters, mpe={"length": "1"})
            assert rep["criterion"] == criterion
            assert float(rep["objective_excess"]) > 0
            assert list(rep["measures"]) == measures_for("sphere")


def test_evaluations_of_a_paraboloid():
    pts = [[f"{x}", f"{y}", f"{0.3 * x * x + 0.1 * x * y - 0.2 * y * y + x + 2 + 0.01 * ((3 * x + 5 * y) % 4):.3f}"]
           for x in range(-4, 5) for y in range(-3, 4)]
    ds = _dataset("paraboloid", "height", pts)
    rep = score(dataset=ds, parameters=ds["reference"]["parameters"], mpe={"length": "1e-6"})
    assert rep["verdict"] == "conformance" and rep["objective_excess"] == "0.0"
    assert measures_for("paraboloid") == ["separation"]
