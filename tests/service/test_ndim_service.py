"""The n-D features (issue 15) through the service: ``fitref fit`` and ``fitref compare``, ``POST /v1/fits``,
the catalogue and test runs; and the default criterion of a feature whose first is not orthogonal (paraboloid)."""
from __future__ import annotations

import json

import numpy as np
from typer.testing import CliRunner

from reference.datasets.dataset_file import DATASETS_DIR
from reference.fitting.fit import fit
from service.cli import app

from .conftest import error_of

runner = CliRunner()


def _sphere_rows(n=5, N=30, seed=3):
    rng = np.random.default_rng(seed)
    D = rng.normal(size=(N, n))
    D /= np.linalg.norm(D, axis=1)[:, None]
    return [[f"{v:.5f}" for v in p] for p in np.arange(1, n + 1) + D * (7 + rng.normal(0, 0.01, (N, 1)))]


def _write(tmp_path, rows, name="pts.txt"):
    f = tmp_path / name
    f.write_text("\n".join(" ".join(r) for r in rows) + "\n")
    return str(f)


def test_fitref_fit_hypersphere_and_hyperplane_report_the_dimension(tmp_path):
    rows = _sphere_rows()
    f = _write(tmp_path, rows)
    r = runner.invoke(app, ["fit", "hypersphere", f, "--criterion", "squared_lengths"])
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["input"]["dimension"] == 5 and doc["input"]["columns"] == ["x1", "x2", "x3", "x4", "x5"]
    expected = fit("hypersphere", rows, criterion="squared_lengths").to_dict()
    assert {k: doc[k] for k in expected} == expected and doc["certified_digits"] >= 28
    r = runner.invoke(app, ["fit", "hyperplane", f, "--criterion", "height"])
    assert r.exit_code == 0, r.stderr
    assert len(json.loads(r.stdout)["parameters"]["coefficients"]) == 5


def test_fitref_fit_refuses_the_wrong_width_in_one_sentence(tmp_path):
    f3 = _write(tmp_path, [r[:3] for r in _sphere_rows()], "three.txt")
    r = runner.invoke(app, ["fit", "hypersphere", f3])
    assert r.exit_code == 2
    assert r.stderr == ("fitref: a hypersphere in 3 coordinates is a sphere: fit it as a sphere; a hypersphere takes "
                        "4 to 32 coordinates per point\n")
    r = runner.invoke(app, ["fit", "sphere", _write(tmp_path, _sphere_rows())])
    assert r.exit_code == 2 and "the points have 5; choose 3 with --columns" in r.stderr


def test_fitref_fit_a_paraboloid_without_a_criterion_fits_its_height(tmp_path):
    rng = np.random.default_rng(1)
    X = rng.uniform(-2, 2, (20, 2))
    z = 0.3 * X[:, 0] ** 2 - 0.1 * X[:, 0] * X[:, 1] + 0.2 * X[:, 1] + 1 + rng.normal(0, 0.01, 20)
    r = runner.invoke(app, ["fit", "paraboloid", _write(tmp_path, [[f"{v:.4f}" for v in p] for p in np.c_[X, z]])])
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["criterion"] == "height"


def test_post_fits_takes_n_coordinates_and_a_paraboloid_defaults_to_height(fit_client):
    rows = _sphere_rows(n=4)
    r = fit_client.post("/v1/fits", json={"feature": "hypersphere", "points": rows})
    assert r.status_code == 200, r.text
    assert r.json() == fit("hypersphere", rows).to_dict()
    r = fit_client.post("/v1/fits", json={"feature": "hyperplane", "points": [r[:3] for r in rows]})
    assert error_of(r, 422)["detail"].startswith("a hyperplane in 3 coordinates is a plane")
    rng = np.random.default_rng(2)
    X = rng.uniform(-2, 2, (15, 2))
    pts = [[f"{v:.4f}" for v in p] for p in np.c_[X, X[:, 0] ** 2 + X[:, 1] + rng.normal(0, 0.01, 15)]]
    r = fit_client.post("/v1/fits", json={"feature": "paraboloid", "points": pts})
    assert r.status_code == 200, r.text
    assert r.json()["criterion"] == "height"


def test_the_catalogue_lists_the_n_d_features(client):
    feats = {f["name"]: f for f in client.get("/v1/features").json()["data"]}
    hp, hs = feats["hyperplane"], feats["hypersphere"]
    assert hp["criteria"] == ["orthogonal", "height"] and hp["dim"] == 4 and hp["max_dim"] == 32
    assert hs["criteria"] == ["orthogonal", "squared_lengths", "quadratic_coefficients"]
    assert hp["measures"] == ["separation", "tilt"] and hs["measures"] == ["separation", "radius_difference"]
    assert [p["name"] for p in hp["criterion_parameters"]["height"]] == ["coefficients"]
    assert feats["sphere"].get("max_dim") is None


def test_fitref_compare_scores_an_n_d_result(tmp_path):
    path = DATASETS_DIR / "open" / "hypersphere-squared-lengths-average-002.json"
    ds = json.loads(path.read_text())
    p = ds["reference"]["parameters"]
    res = tmp_path / "r.json"
    res.write_text(json.dumps({"feature": "hypersphere", "parameters": {
        "center": [float(x) for x in p["center"]], "radius": float(p["radius"])}}))
    out = runner.invoke(app, ["compare", str(path), str(res), "--json", "--mpe-length", "1e-9"])
    assert out.exit_code == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["criterion"] == "squared_lengths" and doc["verdict"] == "conformance"
    assert set(doc["measures"]) == {"separation", "radius_difference"}
    assert doc["deviation_kind"] == "numerical error"


def test_a_run_of_the_n_d_features_hands_out_blind_datasets_and_scores_them(client, make_participant):
    _, key = make_participant("n-d fitter")
    body = {"features": ["hyperplane", "hypersphere"], "datasets_per_feature": 1, "difficulty": "lower",
            "criteria": {"hyperplane": "height", "hypersphere": "quadratic_coefficients"},
            "mpe": {"length": "0.000001", "angle": "0.000001"}}
    r = client.post("/v1/test-runs", json=body, headers={"X-API-Key": key})
    assert r.status_code == 201, r.text
    view = r.json()
    assert sorted(d["criterion"] for d in view["datasets"]) == ["height", "quadratic_coefficients"]
    assert all(len(d["points"][0]) >= 4 for d in view["datasets"])
    results = [{"dataset_id": d["id"],
                "parameters": fit(d["feature"], d["points"], criterion=d["criterion"], digits=20).parameters}
               for d in view["datasets"]]
    rep = client.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                      json={"software": {"name": "NdFit", "version": "1"}, "results": results}).json()
    assert rep["verdict"] == "conformance", rep
    assert all(float(e["objective_excess"]) < 1e-20 for e in rep["evaluations"])


def test_the_web_picture_draws_a_paraboloid_and_shows_n_d_points():
    from service.web.pictures import dataset_svg

    ds = json.loads((DATASETS_DIR / "open" / "paraboloid-height-lower-001.json").read_text())
    bare = dataset_svg(points=ds["points"], feature="paraboloid", reference=None, title="t")
    drawn = dataset_svg(points=ds["points"], feature="paraboloid", reference=ds["reference"]["parameters"], title="t")
    # the wireframe: ten lines each way over the data's (x, y) box
    assert drawn.count(b"<path") >= bare.count(b"<path") + 20
    nd = json.loads((DATASETS_DIR / "open" / "hypersphere-lower-002.json").read_text())
    svg = dataset_svg(points=nd["points"], feature="hypersphere", reference=nd["reference"]["parameters"], title="t")
    assert b"the first 3 of the points" in svg and b"5 coordinates" in svg


def _flat_rows(n=6, k=2, N=30, seed=5):
    rng = np.random.default_rng(seed)
    Q = np.linalg.qr(rng.normal(size=(n, n)))[0]
    P = 100 + rng.uniform(-10, 10, (N, k)) @ Q[:, :k].T + rng.normal(size=(N, n - k)) * 0.01 @ Q[:, k:].T
    return [[f"{v:.5f}" for v in p] for p in P]


def test_a_flat_through_the_cli_post_fits_and_the_catalogue(tmp_path, fit_client):
    rows = _flat_rows()
    f = _write(tmp_path, rows)
    r = runner.invoke(app, ["fit", "flat", f, "--dimension", "2"])
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["input"]["dimension"] == 6 and len(doc["parameters"]["directions"]) == 2
    assert {k: doc[k] for k in ("parameters", "bounds")} == {
        k: v for k, v in fit("flat", rows, dimension=2).to_dict().items() if k in ("parameters", "bounds")}
    r = runner.invoke(app, ["fit", "flat", f])
    assert r.exit_code == 2 and r.stderr.startswith("fitref: a flat needs its dimension k, 1 to 4 in 6 coordinates")
    r = fit_client.post("/v1/fits", json={"feature": "flat", "points": rows, "dimension": 2})
    assert r.status_code == 200, r.text
    assert r.json()["parameters"] == doc["parameters"]
    assert error_of(fit_client.post("/v1/fits", json={"feature": "sphere", "points": [r[:3] for r in rows],
                                                       "dimension": 2}), 422)["detail"] == (
        "a dimension is given for a sphere, but only a flat takes one")
    flat = {f["name"]: f for f in fit_client.get("/v1/features").json()["data"]}["flat"]
    assert flat["criteria"] == ["orthogonal"] and flat["measures"] == ["separation", "tilt"]
    assert [p["name"] for p in flat["parameters"]] == ["point", "directions"]


def test_a_run_of_flats_tells_their_dimension_and_scores_them(client, make_participant):
    _, key = make_participant("flat fitter")
    body = {"features": ["flat"], "datasets_per_feature": 2, "difficulty": "average",
            "mpe": {"length": "0.000001", "angle": "0.000001"}}
    r = client.post("/v1/test-runs", json=body, headers={"X-API-Key": key})
    assert r.status_code == 201, r.text
    view = r.json()
    results = []
    for d in view["datasets"]:
        assert 1 <= d["flat_dimension"] <= len(d["points"][0]) - 2
        results.append({"dataset_id": d["id"], "parameters": fit("flat", d["points"], digits=20,
                                                                 dimension=d["flat_dimension"]).parameters})
    rep = client.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                      json={"software": {"name": "FlatFit", "version": "1"}, "results": results})
    assert rep.status_code in (200, 201), rep.text
    rep = rep.json()
    assert rep["verdict"] == "conformance", rep
