"""``fitref fit sphere FILE --polar``: range data ``d φ θ`` from a scanner at the origin (seed 000)."""
from __future__ import annotations

import json

import numpy as np
import pytest
from mpmath import mp
from typer.testing import CliRunner

from reference.fit import fit
from service.cli import app
from tests.reference.test_sphere_directional import CENTRE, RADIUS, cartesian_rows, decimal_rows, scan

runner = CliRunner()


@pytest.fixture(scope="module")
def rows():
    # a 100 mm target 5 m away, 0.4 mm range noise: a few dozen rays
    return decimal_rows(scan(sigma=4e-4, step=0.006, seed=3))


def _write(tmp_path, rows, name="scan.txt"):
    f = tmp_path / name
    f.write_text("# d phi theta\n" + "\n".join(" ".join(r) for r in rows) + "\n")
    return str(f)


def _bad(args, sentence):
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert r.stdout == ""
    assert r.stderr == f"fitref: {sentence}\n"


@pytest.mark.parametrize("criterion", ["directional", "orthogonal"])
def test_polar_fit_is_the_library_fit_of_the_same_rows(tmp_path, rows, criterion):
    f = _write(tmp_path, rows)
    r = runner.invoke(app, ["fit", "sphere", f, "--criterion", criterion, "--polar", "--digits", "20"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    lib = fit("sphere", rows, criterion=criterion, coordinates="polar", digits=20)
    assert doc["status"] == "certified"
    assert doc["criterion"] == criterion and doc["coordinates"] == "polar"
    assert doc["parameters"] == lib.parameters
    assert doc["covariance"]["noise_in"] == ["d"]
    assert doc["input"]["columns"] == ["d", "phi", "theta"]
    # the rows were read as ranges and bearings: the fit finds the scanned sphere, 5 m away
    centre = np.array([float(x) for x in doc["parameters"]["center"]])
    assert np.linalg.norm(centre - CENTRE) < 0.01
    assert abs(float(doc["parameters"]["radius"]) - RADIUS) < 0.01


def test_polar_rows_and_their_cartesian_points_give_the_same_directional_sphere(tmp_path, rows):
    P = scan(sigma=4e-4, step=0.006, seed=3)
    fp = _write(tmp_path, rows)
    fc = _write(tmp_path, cartesian_rows(P), "cart.txt")
    a = json.loads(runner.invoke(app, ["fit", "sphere", fp, "--criterion", "directional", "--polar",
                                       "--digits", "15"]).stdout)
    b = json.loads(runner.invoke(app, ["fit", "sphere", fc, "--criterion", "directional", "--digits", "15"]).stdout)
    # the Cartesian file is rounded to 1 µm, so the two data sets differ at that level only
    for x, y in zip(a["parameters"]["center"], b["parameters"]["center"]):
        assert abs(float(x) - float(y)) < 1e-3
    assert "coordinates" not in b


def test_known_radius_is_held_fixed(tmp_path, rows):
    f = _write(tmp_path, rows)
    r = runner.invoke(app, ["fit", "sphere", f, "--criterion", "directional", "--polar", "--radius", "100",
                            "--digits", "20"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["known"] == {"radius": "100"}
    assert mp.mpf(doc["parameters"]["radius"]) == 100
    lib = fit("sphere", rows, criterion="directional", coordinates="polar", radius="100", digits=20)
    assert doc["parameters"]["center"] == lib.parameters["center"]
    free = fit("sphere", rows, criterion="directional", coordinates="polar", digits=20)
    assert doc["parameters"]["center"] != free.parameters["center"]


def test_polar_needs_three_columns(tmp_path):
    f = _write(tmp_path, [["5000", "0.1"], ["5001", "0.2"], ["5002", "0.3"], ["5003", "0.4"]])
    _bad(["fit", "sphere", f, "--polar"], f"polar range data need 3 values per line (d φ θ), but {f} has 2")


def test_polar_is_for_spheres_only(tmp_path, rows):
    f = _write(tmp_path, rows)
    _bad(["fit", "cylinder", f, "--polar"],
         "polar range data are not available for a cylinder fitted by the orthogonal criterion")


def test_polar_takes_no_columns(tmp_path, rows):
    f = _write(tmp_path, rows)
    _bad(["fit", "sphere", f, "--polar", "--columns", "1,2"],
         "--columns does not apply to polar range data, whose rows are always d φ θ")


def test_negative_range(tmp_path, rows):
    bad = [list(r) for r in rows]
    bad[2][0] = "-" + bad[2][0]
    f = _write(tmp_path, bad)
    _bad(["fit", "sphere", f, "--criterion", "directional", "--polar"], f"the range of point 3 must be positive, got {float(bad[2][0]):g}")


def test_bad_known_radius(tmp_path, rows):
    f = _write(tmp_path, rows)
    _bad(["fit", "sphere", f, "--polar", "--radius", "-2"], "the known radius must be positive, got '-2'")
    _bad(["fit", "sphere", f, "--polar", "--radius", "abc"], "the known radius must be a number, got 'abc'")


def test_known_radius_needs_range_data(tmp_path, rows):
    f = _write(tmp_path, cartesian_rows(scan(step=0.02)), "cart.txt")
    _bad(["fit", "sphere", f, "--radius", "100"], "a known radius is not supported for this sphere fit")
