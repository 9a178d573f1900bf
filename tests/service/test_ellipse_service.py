"""The quadratic-form ellipse and ellipsoid through ``fitref fit``, ``POST /v1/fits``, the catalogue and test runs."""
from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from reference.datasets.dataset_file import DATASETS_DIR
from reference.fitting.fit import fit
from service.cli import app

from .test_test_runs import _order

runner = CliRunner()


def _rows(name):
    return json.loads((DATASETS_DIR / "open" / f"{name}.json").read_text())["points"]


def test_fitref_fit_ellipse_by_quadratic_form(tmp_path):
    rows = _rows("ellipse-quadratic-form-higher-001")
    f = tmp_path / "pts.txt"
    f.write_text("\n".join(" ".join(r) for r in rows) + "\n")
    r = runner.invoke(app, ["fit", "ellipse", str(f), "--criterion", "quadratic_form"])
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["status"] == "certified" and doc["certified_digits"] >= 28
    assert list(doc["parameters"]) == ["center", "semi_axes", "axis"]
    r = runner.invoke(app, ["fit", "ellipse", str(f)])
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["criterion"] == "orthogonal" and doc["status"] == "certified" and doc["certified_digits"] >= 28
    r = runner.invoke(app, ["fit", "ellipse", str(f), "--criterion", "height"])
    assert r.exit_code == 2 and "available: orthogonal, quadratic_form" in r.stderr


def test_post_fits_ellipsoid_and_the_catalogue(fit_client):
    rows = _rows("ellipsoid-quadratic-form-higher-004")
    r = fit_client.post("/v1/fits", json={"feature": "ellipsoid", "criterion": "quadratic_form", "points": rows})
    assert r.status_code == 200, r.text
    assert r.json() == fit("ellipsoid", rows, criterion="quadratic_form").to_dict()
    cat = {f["name"]: f for f in fit_client.get("/v1/features").json()["data"]}
    assert cat["ellipse"]["criteria"] == ["orthogonal", "quadratic_form"] and cat["ellipse"]["dim"] == 2
    assert [p["name"] for p in cat["ellipsoid"]["parameters"]] == ["center", "semi_axes", "axes"]
    assert cat["ellipsoid"]["measures"] == ["separation", "tilt_1", "tilt_2", "tilt_3", "semi_axis_1", "semi_axis_2",
                                            "semi_axis_3"]


@pytest.mark.parametrize("criterion", ["quadratic_form", "orthogonal"])
def test_a_test_run_of_ellipses_is_blind_and_scored_by_its_criterion(client, make_participant, criterion):
    _, key = make_participant("conic fitter")
    r = _order(client, key, features=["ellipse"], datasets_per_feature=2, difficulty="average",
               criteria={"ellipse": criterion}, mpe={"length": "0.000001", "angle": "0.000001"})
    assert r.status_code == 201, r.text
    view = r.json()
    assert {d["criterion"] for d in view["datasets"]} == {criterion}
    results = [{"dataset_id": d["id"],
                "parameters": fit(d["feature"], d["points"], criterion=d["criterion"], digits=20).parameters}
               for d in view["datasets"]]
    rep = client.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                      json={"software": {"name": "ConicFit", "version": "1"}, "results": results}).json()
    assert rep["verdict"] == "conformance", rep
    assert all(float(e["objective_excess"]) < 1e-20 for e in rep["evaluations"])
