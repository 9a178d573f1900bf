"""``fitref fit sphere FILE --polar``: range data ``d φ θ`` from a scanner at the origin (seed 000)."""
from __future__ import annotations

import json

import numpy as np
import pytest
from mpmath import mp
from typer.testing import CliRunner

from reference.fitting.fit import fit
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


# the constructed scan: sphere centre and radius (exact decimals), range residual level, written digits
KNOWN_U = ("4000.5", "-1200.25", "650.125")
KNOWN_R = "80"
KNOWN_LEVEL = "0.0004"
WRITTEN = 60


def _known_scan(criterion):
    """Polar rows (60 digits) of a scan whose exact minimiser is the sphere (KNOWN_U, KNOWN_R).

    Written in the test from the two criteria's definitions (seed 000 §3.1), independently of
    the fitter.  Rays (φ, θ) of a raster across the sphere's disc; p = U·A, q² = |U|² − p²,
    s = √(R² − q²).

    * directional: the range error along the ray is f = p − s − d, with ∂f/∂U = A + V/s
      (V = U − pA) and ∂f/∂R = −R/s.  Ranges d = p − s + e with e orthogonal to those four
      columns make ∇Σf² = 2Σ f ∇f vanish at (U, R).
    * orthogonal: the distance is |x − U| − R, with ∂/∂U = −n, ∂/∂R = −1 (n the unit normal).
      Points x = U + (R + e) n, n the normal at the ray's entry point, e orthogonal to (n, 1).

    The residuals are far below the radius, so the stationary point is the minimum.  Returns
    the rows, and Σ of the squared residuals.
    """
    with mp.workdps(WRITTEN + 20):
        U = [mp.mpf(x) for x in KNOWN_U]
        R = mp.mpf(KNOWN_R)
        D = mp.sqrt(sum(x * x for x in U))
        phi0, th0 = mp.atan2(U[1], U[0]), mp.asin(U[2] / D)
        half = mp.asin(R / D)
        rays, cols = [], []
        rng = np.random.default_rng(11)
        for i in range(-3, 4):
            for j in range(-3, 4):
                ph = phi0 + mp.mpf(i) / 4 * half
                th = th0 + mp.mpf(j) / 4 * half
                A = [mp.cos(ph) * mp.cos(th), mp.sin(ph) * mp.cos(th), mp.sin(th)]
                p = sum(a * u for a, u in zip(A, U))
                q2 = D * D - p * p
                if q2 >= (mp.mpf("0.9") * R) ** 2:
                    continue
                sq = mp.sqrt(R * R - q2)
                V = [u - p * a for u, a in zip(U, A)]
                entry = [(p - sq) * a for a in A]
                n = [(x - u) / R for x, u in zip(entry, U)]
                if criterion == "directional":
                    cols.append([a + v / sq for a, v in zip(A, V)] + [-R / sq])
                else:
                    cols.append(n + [mp.mpf(1)])
                rays.append((ph, th, A, p, sq, n))
        J = mp.matrix(cols)
        r = mp.matrix([mp.mpf(float(x)) for x in rng.standard_normal(len(rays))])
        # e = r minus its projection on the columns of J (normal equations, at 80 digits)
        e = r - J * mp.lu_solve(J.T * J, J.T * r)
        scale = mp.mpf(KNOWN_LEVEL) * mp.sqrt(len(rays)) / mp.norm(e)
        e = [x * scale for x in e]
        assert max(abs(x) for x in (J.T * mp.matrix(e))) < mp.mpf(10) ** -70
        out = []
        for (ph, th, A, p, sq, n), ei in zip(rays, e):
            if criterion == "directional":
                d, phw, thw = p - sq + ei, ph, th
            else:
                x = [u + (R + ei) * ni for u, ni in zip(U, n)]
                d = mp.sqrt(sum(c * c for c in x))
                phw, thw = mp.atan2(x[1], x[0]), mp.asin(x[2] / d)
            out.append([mp.nstr(v, WRITTEN, strip_zeros=False, min_fixed=-mp.inf, max_fixed=mp.inf)
                        for v in (d, phw, thw)])
        return out, mp.fsum(x * x for x in e)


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
    # the rows were read as ranges and bearings: the fit finds the scanned sphere, 5 m away, to what
    # 30 rays with 0.4 mm range noise allow (measured: centre off by 6.4e-4 mm directional, 6.1e-4
    # orthogonal; radius by 4.4e-4 and 4.1e-4; the covariance's σ of the radius is 2.1e-4)
    centre = np.array([float(x) for x in doc["parameters"]["center"]])
    assert np.linalg.norm(centre - CENTRE) < 0.002
    assert abs(float(doc["parameters"]["radius"]) - RADIUS) < 0.0015

    # and a scan whose exact answer is constructed in the test (see _known_scan): the printed
    # parameters are within their certified bounds of it, and those bounds below 1e-20 of the scale
    known, E = _known_scan(criterion)
    f = _write(tmp_path, known, "known.txt")
    r = runner.invoke(app, ["fit", "sphere", f, "--criterion", criterion, "--polar", "--digits", "20"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["status"] == "certified"
    with mp.workdps(WRITTEN):
        got = [mp.mpf(x) for x in doc["parameters"]["center"]] + [mp.mpf(doc["parameters"]["radius"])]
        bounds = [mp.mpf(x) for x in doc["bounds"]["center"]] + [mp.mpf(doc["bounds"]["radius"])]
        for g, b, t in zip(got, bounds, list(KNOWN_U) + [KNOWN_R]):
            assert abs(g - mp.mpf(t)) <= b, (g, t, b)
            assert b <= mp.mpf(10) ** -20 * 4000, b
        # the minimum of Σ (residual)² is that of the constructed residuals
        assert abs(mp.mpf(doc["objective"]) - E) <= mp.mpf(10) ** -18 * E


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
