"""The exact linear criteria (height, squared_lengths) through ``fitref fit`` and ``POST /v1/fits``."""
from __future__ import annotations

import json

import numpy as np
from typer.testing import CliRunner

from reference.fitting.fit import fit
from service.cli import app

from .conftest import error_of

runner = CliRunner()


def _plane_rows(n=12, seed=5):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-3, 3, (n, 2))
    z = 0.5 * X[:, 0] - 0.25 * X[:, 1] + 4 + rng.normal(0, 0.01, n)
    return [[f"{v:.4f}" for v in row] for row in np.c_[X, z]]


def _cap_rows(n=12, seed=6):
    rng = np.random.default_rng(seed)
    t, p = rng.uniform(0, 0.8, n), rng.uniform(0, 2 * np.pi, n)
    u = np.c_[np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)]
    return [[f"{v:.4f}" for v in row] for row in np.array([5, -2, 1]) + (10 + rng.normal(0, 0.02, (n, 1))) * u]


def test_fitref_fit_plane_by_height_prints_the_exact_reference(tmp_path):
    rows = _plane_rows()
    f = tmp_path / "pts.txt"
    f.write_text("\n".join(" ".join(r) for r in rows) + "\n")
    r = runner.invoke(app, ["fit", "plane", str(f), "--criterion", "height"])
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["criterion"] == "height" and doc["status"] == "certified" and doc["certified_digits"] >= 28
    assert doc["covariance"]["noise_in"] == ["z"]
    expected = fit("plane", rows, criterion="height").to_dict()
    assert {k: doc[k] for k in expected} == expected


def test_fitref_fit_names_the_new_criteria_when_one_is_wrong(tmp_path):
    f = tmp_path / "pts.txt"
    f.write_text("\n".join(" ".join(r) for r in _cap_rows()) + "\n")
    r = runner.invoke(app, ["fit", "sphere", str(f), "--criterion", "height"])
    assert r.exit_code == 2
    assert r.stderr == ("fitref: the criterion 'height' is not available for a sphere; available: orthogonal, "
                        "directional, squared_lengths, quadratic_coefficients, minimum_zone, minimum_circumscribed, "
                        "maximum_inscribed\n")


def test_post_fits_by_squared_lengths_and_paraboloid_height(fit_client):
    rows = _cap_rows()
    r = fit_client.post("/v1/fits", json={"feature": "sphere", "criterion": "squared_lengths", "points": rows})
    assert r.status_code == 200, r.text
    assert r.json() == fit("sphere", rows, criterion="squared_lengths").to_dict()
    assert r.json()["certified_digits"] >= 28
    rng = np.random.default_rng(7)
    pts = [[f"{x:.3f}", f"{y:.3f}", f"{x * x - 2 * x * y + 0.5 * y + rng.normal(0, 0.01):.4f}"]
           for x, y in rng.uniform(-2, 2, (10, 2))]
    r = fit_client.post("/v1/fits", json={"feature": "paraboloid", "criterion": "height", "points": pts})
    assert r.status_code == 200, r.text
    assert r.json()["status"] == "certified" and len(r.json()["parameters"]["coefficients"]) == 6


def test_post_fits_with_singular_normal_equations_is_one_sentence(fit_client):
    body = {"feature": "line2d", "criterion": "height", "points": [[1, 2], [1, 3], [1, 4]]}
    assert error_of(fit_client.post("/v1/fits", json=body), 422)["detail"] == \
        "all points have the same x, so y as a function of x is not determined"
    body = {"feature": "paraboloid", "criterion": "height", "points": [[1, 2, 3]] * 5}
    assert error_of(fit_client.post("/v1/fits", json=body), 422)["detail"] == \
        "a paraboloid needs at least 6 points, got 5"
