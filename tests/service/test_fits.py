import pytest

from .conftest import error_of
from .factories import sphere_points


# Antipodal pairs of rational unit directions (a, b, c)/m, m = 1, 5, 25, so that every constructed
# coordinate is an exact decimal.
_DIRECTIONS = [(1, 0, 0, 1), (0, 1, 0, 1), (0, 0, 1, 1), (0, 3, 4, 5), (3, 0, 4, 5), (4, 3, 0, 5),
                     (12, 15, 16, 25), (-12, 15, 16, 25), (9, -12, 20, 25), (20, 0, 15, 25)]


def _known_sphere():
    """Points whose exact least-squares sphere is known: centre C, radius R, residuals e_k ≠ 0.

    Point ±u_k at distance R + e_k from C along ±u_k: the orthogonal residual of each point is
    exactly e_k, and the gradient of Σd² at (C, R), −2 Σ e_i u_i and −2 Σ e_i, vanishes because
    each pair's two terms in u cancel and the e_k sum to zero.  (C, R) is the exact minimiser.
    """
    from decimal import Decimal

    C = [Decimal("10.5"), Decimal("-4.25"), Decimal("2.125")]
    R = Decimal(5)
    e = [Decimal(x) for x in ("0.003", "-0.002", "0.0015", "-0.004", "0.0025", "-0.001", "0.0005",
                              "0.002", "-0.0035", "0.001")]
    assert sum(e) == 0
    pts = []
    for (a, b, c, m), ek in zip(_DIRECTIONS, e):
        for sign in (1, -1):
            u = [Decimal(sign * a) / m, Decimal(sign * b) / m, Decimal(sign * c) / m]
            pts.append([str(ci + (R + ek) * ui) for ci, ui in zip(C, u)])
    return C, R, e, pts


def _known_plane():
    """A 5 × 4 grid on the plane through X0 with unit normal N, each point off by e = δ(s² − 2).

    With in-plane coordinates s (in −2..2) and t (in −1.5..1.5) along A and B, the gradient of
    Σ((p − X0)·N)² in the offset and in the two tilts is 2Σe, 2Σe·s, 2Σe·t: all zero by symmetry
    (Σ(s² − 2) = 0 over s = −2..2; e·s and e·t odd).  The centroid is X0, so X0 is also the foot of
    the fit's origin on the plane.
    """
    from decimal import Decimal

    X0 = [Decimal("100.25"), Decimal("-20.5"), Decimal("7.75")]
    N = [Decimal(0), Decimal("0.6"), Decimal("0.8")]
    A = [Decimal(1), Decimal(0), Decimal(0)]
    B = [Decimal(0), Decimal("0.8"), Decimal("-0.6")]
    delta = Decimal("0.0007")
    pts, e = [], []
    for s in range(-2, 3):
        for t in (Decimal("-1.5"), Decimal("-0.5"), Decimal("0.5"), Decimal("1.5")):
            ei = delta * (s * s - 2)
            pts.append([str(x + 3 * s * a + 4 * t * b + ei * n) for x, a, b, n in zip(X0, A, B, N)])
            e.append(ei)
    return X0, N, e, pts


def _within_bounds(got, bounds, exact, digits):
    """Every published value is within its certified bound of the exact one, and the bound is tiny."""
    from mpmath import mp

    with mp.workdps(60):
        for g, b, x in zip(got, bounds, exact):
            err = abs(mp.mpf(g) - mp.mpf(str(x)))
            assert err <= mp.mpf(b), (g, x, b)
            assert mp.mpf(b) <= mp.mpf(10) ** -digits * max(1, abs(mp.mpf(str(x)))), (g, b)


def test_fit_returns_the_certified_reference(fit_client):
    from mpmath import mp

    from reference.fitting.fit import fit

    pts = sphere_points(20)
    r = fit_client.post("/v1/fits", json={"feature": "sphere", "points": pts, "digits": 25})
    assert r.status_code == 200, r.text
    assert r.json() == fit("sphere", pts, digits=25).to_dict()

    # the exact answer, independent of the fitter: a sphere constructed with residuals orthogonal
    # to the Jacobian (see _known_sphere)
    C, R, e, pts = _known_sphere()
    r = fit_client.post("/v1/fits", json={"feature": "sphere", "points": pts, "digits": 25})
    assert r.status_code == 200, r.text
    got = r.json()
    assert got["status"] == "certified" and got["certified_digits"] >= 25
    _within_bounds(got["parameters"]["center"], got["bounds"]["center"], C, 25)
    _within_bounds([got["parameters"]["radius"]], [got["bounds"]["radius"]], [R], 25)
    with mp.workdps(60):
        # Σd² at the minimiser is Σe² over both points of every pair, to its printed digits
        E = 2 * sum(mp.mpf(str(x)) ** 2 for x in e)
        assert abs(mp.mpf(got["objective"]) - E) <= mp.mpf(10) ** -25 * E

    X0, N, e, pts = _known_plane()
    r = fit_client.post("/v1/fits", json={"feature": "plane", "points": pts, "digits": 25})
    assert r.status_code == 200, r.text
    got = r.json()
    assert got["status"] == "certified" and got["certified_digits"] >= 25
    _within_bounds(got["parameters"]["normal"], got["bounds"]["normal"], N, 25)
    _within_bounds(got["parameters"]["point"], got["bounds"]["point"], X0, 25)
    with mp.workdps(60):
        E = sum(mp.mpf(str(x)) ** 2 for x in e)
        assert abs(mp.mpf(got["objective"]) - E) <= mp.mpf(10) ** -25 * E


@pytest.mark.parametrize("body, status, sentence", [
    ({"feature": "sphere", "points": [[1, 2, 3]] * 3}, 422, "a sphere needs at least 4 points, got 3"),
    ({"feature": "sphere", "points": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]}, 422,
     "the points are coplanar, so no sphere is defined"),
    ({"feature": "sphere", "points": [[1, 2]] * 4}, 422, "point 1 has 2 coordinates, expected 3"),
    ({"feature": "sphere", "points": [[1, 2, 3]] * 301}, 422, "a reference fit takes at most 300 points, got 301"),
    ({"feature": "sphere", "points": [[1, 2, 3]] * 4, "digits": 80}, 422, "a reference fit certifies at most 50 digits, got 80"),
])
def test_bad_fits_get_one_sentence(fit_client, body, status, sentence):
    assert error_of(fit_client.post("/v1/fits", json=body), status)["detail"] == sentence


def _scan_rows():
    """Polar rows of the smallest committed scanned dataset, and its document."""
    import json

    from reference.datasets.dataset_file import DATASETS_DIR, read_manifest

    rows = [r for r in read_manifest(DATASETS_DIR)["datasets"] if r["suite"] == "scanned" and r["criterion"] == "directional"]
    if not rows:
        pytest.skip("no scanned suite committed")
    doc = json.loads((DATASETS_DIR / min(rows, key=lambda r: r["n_points"])["file"]).read_text())
    return doc


def test_a_fit_of_polar_range_readings_by_the_directional_criterion(fit_client):
    doc = _scan_rows()
    r = fit_client.post("/v1/fits", json={"feature": "sphere", "criterion": "directional", "coordinates": "polar",
                                          "points": doc["points"], "sigma": doc["design"]["noise_mm"]})
    assert r.status_code == 200, r.text
    got = r.json()
    assert got["coordinates"] == "polar" and got["status"] == "certified"
    assert got["parameters"] == doc["reference"]["parameters"]
    assert got["covariance"] == doc["reference"]["covariance"]


def test_a_fit_with_a_known_radius_holds_it(fit_client):
    from mpmath import mp

    doc = _scan_rows()
    known = "63.5"
    r = fit_client.post("/v1/fits", json={"feature": "sphere", "criterion": "directional", "coordinates": "polar",
                                          "points": doc["points"], "radius": known, "digits": 20})
    assert r.status_code == 200, r.text
    got = r.json()
    assert mp.mpf(got["parameters"]["radius"]) == mp.mpf(known) and got["known"] == {"radius": known}
    assert got["parameters"]["center"] != doc["reference"]["parameters"]["center"]
    cov = got["covariance"]
    assert cov["parameters"] == ["center[0]", "center[1]", "center[2]", "radius"]
    assert all(float(x) == 0 for x in cov["matrix"][3]) and float(cov["matrix"][0][0]) > 0   # the radius is not random


@pytest.mark.parametrize("body, sentence", [
    ({"feature": "plane", "coordinates": "polar", "points": [[1, 0, 0]] * 4},
     "polar range data are not available for a plane fitted by the orthogonal criterion"),
    ({"feature": "sphere", "criterion": "directional", "coordinates": "polar", "points": [[1, 0, 0]] * 4,
      "radius": -2}, "the known radius must be positive, got '-2'"),
    ({"feature": "cylinder", "points": [[1, 0, 0]] * 6, "radius": 2},
     "a known radius is not supported for this cylinder fit"),
])
def test_bad_polar_or_known_radius_fits_get_one_sentence(fit_client, body, sentence):
    assert error_of(fit_client.post("/v1/fits", json=body), 422)["detail"] == sentence


def test_unknown_feature(fit_client):
    e = error_of(fit_client.post("/v1/fits", json={"feature": "spear", "points": [[1, 2, 3]] * 4}), 422)
    assert e["error"] == "UnknownFeatureError"


def test_a_fit_beyond_the_time_limit_is_stopped(tmp_path, suite_dir):
    from fastapi.testclient import TestClient

    from service.config import Settings
    from service.main import create_app

    s = Settings(data_dir=tmp_path, datasets_dir=suite_dir, load_open_suite=False, fit_timeout_s=0.001)
    with TestClient(create_app(s)) as c:
        e = error_of(c.post("/v1/fits", json={"feature": "sphere", "points": sphere_points(200)}), 422)
        assert e["detail"] == ("the reference fit did not finish within the 0.001 s limit; "
                               "send fewer points or ask for fewer digits")
        workers = list(c.app.state.fit_pool._all)
    assert workers == []   # the worker that ran over was killed
