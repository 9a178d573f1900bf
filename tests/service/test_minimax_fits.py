"""The contact-based criteria through the command line and POST /v1/fits (issue 14)."""
from __future__ import annotations

import json

import numpy as np
from mpmath import mp
from typer.testing import CliRunner

from reference.datasets.contacts.circle2d import CONSTRUCTIONS
from reference.fitting.fit import fit
from service.cli import app


def _constructed(criterion):
    con = CONSTRUCTIONS[criterion](np.random.default_rng(7), "average", 30, 6)
    return con, [list(p) for p in con.points]


def test_fitref_fit_takes_a_contact_based_criterion(tmp_path):
    con, pts = _constructed("minimum_zone")
    f = tmp_path / "pts.txt"
    f.write_text("\n".join(" ".join(p) for p in pts) + "\n")
    r = CliRunner().invoke(app, ["fit", "circle2d", str(f), "--criterion", "minimum_zone"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["status"] == "certified" and doc["optimality"] == "local"
    with mp.workdps(50):
        assert abs(mp.mpf(doc["parameters"]["zone"]) - mp.mpf(con.truth["zone"])) <= \
            mp.mpf(doc["bounds"]["zone"]) + mp.mpf(con.truth["zone"]) * mp.mpf(10) ** -39


def test_fitref_fit_names_the_available_criteria_for_a_feature_without_them(tmp_path):
    f = tmp_path / "pts.txt"
    f.write_text("0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 1 1\n2 1 0\n0 2 1\n1 0 2\n3 3 1\n")
    r = CliRunner().invoke(app, ["fit", "torus", str(f), "--criterion", "minimum_zone"])
    assert r.exit_code == 2
    assert "is not available for a torus; available: orthogonal" in r.stderr


def test_post_fits_answers_the_certified_contact_based_fit(fit_client):
    for criterion in CONSTRUCTIONS:
        con, pts = _constructed(criterion)
        r = fit_client.post("/v1/fits", json={"feature": "circle2d", "criterion": criterion, "points": pts})
        assert r.status_code == 200, r.text
        got = r.json()
        assert got == fit("circle2d", pts, criterion=criterion).to_dict()
        assert got["status"] == "certified" and sorted(got["contacts"]["points"]) == sorted(con.contacts)
        assert got["optimality"] == ("global" if criterion == "minimum_circumscribed" else "local")


def test_post_fits_refuses_bad_contact_based_requests_in_one_sentence(fit_client):
    r = fit_client.post("/v1/fits", json={"feature": "circle2d", "criterion": "minimum_zone",
                                          "points": [[0, 0], [1, 1], [2, 2], [3, 3]]})
    assert r.status_code == 422, r.text
    assert r.json()["detail"] == "the points are collinear, so no circle is defined"
