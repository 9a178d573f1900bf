"""``fitref fit``: one JSON document on stdout; bad input is one sentence on stderr and exit 2."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from decimal import Decimal

import numpy as np
import pytest
from typer.testing import CliRunner

from reference.geometry import FEATURES, FIT_FEATURES
from service.cli import app

runner = CliRunner()


def _sphere_points(n=10, r=2.0, c=(10.0, -5.0, 3.0), seed=1):
    rng = np.random.default_rng(seed)
    d = rng.standard_normal((n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    x = np.array(c) + (r + 0.01 * rng.standard_normal((n, 1))) * d
    return [[f"{v:.5f}" for v in row] for row in x]


def _write(tmp_path, rows, name="pts.txt", header=None):
    f = tmp_path / name
    lines = ([header] if header is not None else []) + [" ".join(r) for r in rows]
    f.write_text("\n".join(lines) + "\n")
    return str(f)


def _bad(args, sentence):
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert r.stdout == ""
    assert r.stderr == f"fitref: {sentence}\n"
    return r


def test_fit_prints_one_json_document(tmp_path):
    f = _write(tmp_path, _sphere_points())
    r = runner.invoke(app, ["fit", "sphere", f, "--digits", "20"])
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["feature"] == "sphere" and doc["criterion"] == "orthogonal" and doc["n_points"] == 10
    assert doc["status"] == "certified" and doc["certified_digits"] >= 20
    assert set(doc["parameters"]) == {"center", "radius"}
    assert len(doc["bounds"]["center"]) == 3
    for v, b in zip(doc["parameters"]["center"], doc["bounds"]["center"]):
        Decimal(v), Decimal(b)  # decimal strings
        assert Decimal(b) < Decimal("1e-15")
    # ten points 0.01 mm off a radius-2 sphere (measured: the radius 0.0072 off 2; its σ from the covariance 0.0048)
    assert abs(float(doc["parameters"]["radius"]) - 2.0) < 0.01
    # the printed sphere satisfies the least-squares conditions, written here: with d_i = ‖p_i − c‖ − r and
    # u_i = (p_i − c)/‖p_i − c‖, Σ d_i = 0 and Σ d_i u_i = 0, to the 25 printed digits (measured, 50 digits: 1.1e-24)
    from mpmath import mp

    with mp.workdps(50):
        c = [mp.mpf(x) for x in doc["parameters"]["center"]]
        rad = mp.mpf(doc["parameters"]["radius"])
        P = [[mp.mpf(x) for x in row] for row in _sphere_points()]
        dist = [mp.sqrt(mp.fsum((a - b) ** 2 for a, b in zip(p, c))) for p in P]
        d = [x - rad for x in dist]
        assert abs(mp.fsum(d)) < mp.mpf(10) ** -22
        for j in range(3):
            assert abs(mp.fsum(di * (p[j] - c[j]) / x for di, p, x in zip(d, P, dist))) < mp.mpf(10) ** -22
    assert doc["input"] == {"file": f, "format": "table", "columns": ["x", "y", "z"], "dimension": 3, "fixed": {}}
    assert r.stderr == ""


def test_sigma_is_used_for_the_covariance(tmp_path):
    f = _write(tmp_path, _sphere_points())
    r = runner.invoke(app, ["fit", "sphere", f, "--digits", "16", "--sigma", "0.001"])
    doc = json.loads(r.stdout)
    assert doc["covariance"]["sigma_source"] == "stated"
    assert float(doc["covariance"]["sigma"]) == 0.001


def test_nist_ds_file(tmp_path):
    rows = _sphere_points(6)
    f = _write(tmp_path, rows, name="s.ds", header="6")
    r = runner.invoke(app, ["fit", "sphere", f, "--digits", "16"])
    assert r.exit_code == 0
    assert json.loads(r.stdout)["input"]["format"] == "nist-ds"


def test_2d_feature_on_points_with_a_constant_column(tmp_path):
    rng = np.random.default_rng(3)
    t = rng.uniform(0, 2 * np.pi, 12)
    rows = [["7.25", f"{1 + 3 * math.cos(a):.5f}", f"{-2 + 3 * math.sin(a):.5f}"] for a in t]
    f = _write(tmp_path, rows)
    r = runner.invoke(app, ["fit", "circle2d", f, "--digits", "16"])
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["input"]["columns"] == ["y", "z"] and doc["input"]["fixed"] == {"x": "7.25"}
    assert doc["warnings"][0] == (
        "the points have 3 columns and x is 7.25 on every line, so the circle2d is fitted in the y and z coordinates"
    )
    assert abs(float(doc["parameters"]["radius"]) - 3) < 1e-4


def test_2d_feature_with_explicit_columns(tmp_path):
    rng = np.random.default_rng(4)
    t = rng.uniform(0, 2 * np.pi, 12)
    rows = [[f"{1 + 3 * math.cos(a):.5f}", f"{9 * a:.3f}", f"{-2 + 3 * math.sin(a):.5f}"] for a in t]
    f = _write(tmp_path, rows)
    _bad(["fit", "circle2d", f], "this feature needs 2 coordinates per point, but the points have 3 and no column "
         "is constant; choose two with --columns")
    r = runner.invoke(app, ["fit", "circle2d", f, "--columns", "x,z", "--digits", "16"])
    assert r.exit_code == 0
    doc = json.loads(r.stdout)
    assert doc["input"]["columns"] == ["x", "z"]
    assert [float(c) for c in doc["parameters"]["center"]] == pytest.approx([1, -2], abs=1e-4)


def test_missing_file(tmp_path):
    f = str(tmp_path / "absent.txt")
    _bad(["fit", "sphere", f], f"the points file {f!r} does not exist")


def test_wrong_column_count(tmp_path):
    rows = _sphere_points()
    rows[4] = rows[4][:2]
    f = _write(tmp_path, rows)
    _bad(["fit", "sphere", f], f"{f}: line 5 has 2 values, but the first point has 3")


def test_too_few_coordinates_for_the_feature(tmp_path):
    f = _write(tmp_path, [["1", "2"], ["3", "4"], ["5", "7"], ["1", "9"]])
    _bad(["fit", "sphere", f], "this feature needs 3 coordinates per point, but the points have 2")


@pytest.mark.parametrize("tok", ["nan", "inf", "-Infinity"])
def test_nan_or_inf(tmp_path, tok):
    rows = _sphere_points()
    rows[2][1] = tok
    f = _write(tmp_path, rows)
    _bad(["fit", "sphere", f], f"{f}: line 3, column 2: {tok!r} is not a finite number")


def test_not_a_number(tmp_path):
    rows = _sphere_points()
    rows[0][2] = "1.2.3"
    f = _write(tmp_path, rows)
    _bad(["fit", "sphere", f], f"{f}: line 1, column 3: '1.2.3' is not a number (mark header lines with '#')")


def test_count_mismatch(tmp_path):
    f = _write(tmp_path, _sphere_points(5), name="s.ds", header="6")
    _bad(["fit", "sphere", f], f"{f}: line 1 gives the number of points as 6, but the file holds 5")


def test_empty_file(tmp_path):
    f = tmp_path / "e.txt"
    f.write_text("# nothing\n")
    _bad(["fit", "sphere", str(f)], f"{f}: the file has no points")


def test_too_few_points(tmp_path):
    f = _write(tmp_path, _sphere_points(3))
    _bad(["fit", "sphere", f], "a sphere needs at least 4 points, got 3")


def test_degenerate_points_sphere(tmp_path):
    f = _write(tmp_path, [["0", "0", "1"], ["1", "0", "1"], ["0", "1", "1"], ["1", "1", "1"], ["2", "3", "1"]])
    _bad(["fit", "sphere", f], "the points are coplanar, so no sphere is defined")


def test_degenerate_points_circle2d(tmp_path):
    f = _write(tmp_path, [["0", "0"], ["1", "1"], ["2", "2"], ["3", "3"]])
    _bad(["fit", "circle2d", f], "the points are collinear, so no circle is defined")


@pytest.mark.skipif("plane" not in FEATURES, reason="plane not registered")
def test_degenerate_points_plane(tmp_path):
    f = _write(tmp_path, [["0", "0", "0"], ["1", "2", "3"], ["2", "4", "6"], ["-1", "-2", "-3"]])
    r = runner.invoke(app, ["fit", "plane", f])
    assert r.exit_code == 2 and r.stdout == ""
    assert r.stderr.startswith("fitref: ") and "collinear" in r.stderr and r.stderr.count("\n") == 1


def test_unknown_feature(tmp_path):
    f = _write(tmp_path, _sphere_points())
    _bad(["fit", "cube", f], f"unknown feature 'cube'; known features: {', '.join(FIT_FEATURES)}")


def test_unknown_criterion(tmp_path):
    f = _write(tmp_path, _sphere_points())
    _bad(["fit", "sphere", f, "--criterion", "minimax"],
         "the criterion 'minimax' is not available for a sphere; available: orthogonal, directional, squared_lengths, "
         "quadratic_coefficients, minimum_zone, minimum_circumscribed, maximum_inscribed")


def test_bad_digits_and_sigma(tmp_path):
    f = _write(tmp_path, _sphere_points())
    _bad(["fit", "sphere", f, "--digits", "0"], "digits must be an integer from 1 to 200, got 0")
    _bad(["fit", "sphere", f, "--sigma", "-1"], "sigma must be a positive number, got -1.0")
    _bad(["fit", "sphere", f, "--sigma", "nan"], "sigma must be a positive number, got nan")


def test_console_script_prints_no_traceback(tmp_path):
    rows = _sphere_points()
    rows[1][0] = "NaN"
    f = _write(tmp_path, rows)
    p = subprocess.run([sys.executable, "-m", "service.cli", "fit", "sphere", f], capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stdout == ""
    assert p.stderr == f"fitref: {f}: line 2, column 1: 'NaN' is not a finite number\n"
