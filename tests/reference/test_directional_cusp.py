"""Directional sphere fits whose minimum lies where a scan ray touches the sphere (a cusp of E)."""
from __future__ import annotations

import numpy as np
import pytest
from mpmath import mp

from reference.numerics.arith import F64
from reference.fitting.fit import _Data, _polish_and_certify, fit, prepare_points
from reference.geometry.sphere_directional import SphereDirectionalCusp
from reference.datasets.scanned import ScanDesign, scan_document, simulate

from .range_data import assert_sensitivities_predict_refits

# a 40 mm target 20 m away with 3 mm of range noise and returns up to 85° of incidence:
# its directional minimum lies where the ray of one point touches the sphere
CUSP = ScanDesign(radius=40.0, range_m=20.0, azimuth_deg=20.0, elevation_deg=5.0, points_per_revolution=20480,
                  noise_mm=3.0, max_incidence_deg=85.0, seed=0)
SMOOTH = ScanDesign(**{**CUSP.__dict__, "azimuth_deg": 21.0, "seed": 1})


def _E(rows, centre, radius):
    """Σ e_i² of the directional errors (seed 000 eq. 3.1.3–3.1.5), written out here in mpmath."""
    U = [mp.mpf(c) for c in centre]
    R = mp.mpf(radius)
    total = mp.mpf(0)
    for d, phi, theta in rows:
        d, phi, theta = mp.mpf(d), mp.mpf(phi), mp.mpf(theta)
        A = [mp.cos(phi) * mp.cos(theta), mp.sin(phi) * mp.cos(theta), mp.sin(theta)]
        p = mp.fsum(u * a for u, a in zip(U, A))
        q2 = mp.fsum((u - p * a) ** 2 for u, a in zip(U, A))
        if q2 < R * R:
            e = p - mp.sqrt(R * R - q2) - d
        else:
            e = mp.sqrt((p - d) ** 2 + (mp.sqrt(q2) - R) ** 2)
        total += e * e
    return total


@pytest.fixture(scope="module")
def cusp_fit():
    rows, _ = simulate(CUSP)
    return rows, fit("sphere", rows, criterion="directional", coordinates="polar", digits=30, sigma=CUSP.noise_mm)


def test_a_minimum_where_a_ray_touches_the_sphere_is_certified(cusp_fit):
    rows, res = cusp_fit
    assert res.status == "certified" and res.certified_digits >= 30
    assert any("touches the sphere (a cusp of the directional error)" in w for w in res.warnings)
    feat = res.internal["feature"]
    assert isinstance(feat, SphereDirectionalCusp) and len(feat.limb) == 1
    k = feat.limb[0]
    with mp.workdps(50):
        U = [mp.mpf(c) for c in res.parameters["center"]]
        R = mp.mpf(res.parameters["radius"])
        d, phi, theta = (mp.mpf(x) for x in rows[k])
        A = [mp.cos(phi) * mp.cos(theta), mp.sin(phi) * mp.cos(theta), mp.sin(theta)]
        p = mp.fsum(u * a for u, a in zip(U, A))
        q = mp.sqrt(mp.fsum((u - p * a) ** 2 for u, a in zip(U, A)))
        # the ray touches the published sphere to the published digits, and its point lies beyond the mid-chord
        assert abs(q - R) < mp.mpf("1e-25") * R
        assert d > p


def test_the_certified_cusp_is_lower_than_every_point_around_it(cusp_fit):
    rows, res = cusp_fit
    rng = np.random.default_rng(7)
    with mp.workdps(40):
        centre, radius = res.parameters["center"], res.parameters["radius"]
        E0 = _E(rows, centre, radius)
        assert abs(E0 - mp.mpf(res.to_dict()["objective"])) < mp.mpf("1e-20") * E0
        for size in ("1e-5", "1e-8"):
            for _ in range(12):
                v = rng.standard_normal(4)
                v /= np.linalg.norm(v)
                h = mp.mpf(size) * mp.mpf(radius)
                c = [mp.mpf(x) + h * float(vi) for x, vi in zip(centre, v[:3])]
                assert _E(rows, c, mp.mpf(radius) + h * float(v[3])) > E0


def test_a_smooth_minimum_does_not_take_the_cusp_route():
    rows, _ = simulate(SMOOTH)
    res = fit("sphere", rows, criterion="directional", coordinates="polar", digits=30)
    assert res.status == "certified" and not any("cusp" in w for w in res.warnings)
    assert not isinstance(res.internal["feature"], SphereDirectionalCusp)


def test_a_limb_that_is_no_minimum_is_refused():
    """Holding the ray nearest the limb of a smooth minimum on the sphere: its multiplier has the wrong sign."""
    rows, _ = simulate(SMOOTH)
    res = fit("sphere", rows, criterion="directional", coordinates="polar", digits=20)
    feat, chart = res.internal["feature"], res.internal["chart"]
    _, _, centred, X = prepare_points(rows, 3, centre=False)
    q = np.array([float(x) for x in res.internal["q"]])
    d, A, U, p, V, Q, R = feat._geometry(q, X, F64)
    k = int(np.argmax(np.sqrt(Q) / R))
    cusp = SphereDirectionalCusp(feat, [k])
    qa = np.concatenate([q, [0.0]])
    # float64 Newton on the Lagrange conditions from the smooth minimum
    for _ in range(30):
        _, F, J = cusp.system(list(qa), chart, X, F64, 2)
        qa = qa + np.linalg.solve(np.asarray(J, float), -np.asarray(F, float))
    got = _polish_and_certify(cusp, qa, chart, cusp.scales(qa, 1e4), X, _Data(centred), 20, np.inf, [0, 0, 0], [])
    assert got[0] == "fail" and got[1] == "not-a-minimum", got
    assert "does not rise into the side where the ray misses" in got[2] or "not beyond the mid-chord" in got[2]


def test_cusp_sensitivities_predict_refits_with_the_same_limb():
    doc = scan_document(CUSP, id="t-cusp", suite="scanned", difficulty="higher", criterion="directional")
    assert doc["reference"]["status"] == "certified"
    assert any("cusp" in w for w in doc["reference"].get("warnings", []))
    sens = doc["reference"]["sensitivities"]["rows"]

    def params(rows):
        r = fit("sphere", rows, criterion="directional", coordinates="polar", digits=30)
        assert any("cusp" in w for w in r.warnings)
        return np.array([mp.mpf(x) for x in r.parameters["center"]] + [mp.mpf(r.parameters["radius"])])

    assert_sensitivities_predict_refits(doc["points"], sens, params, [(5, 0, "1e-6"), (60, 1, "1e-9"), (100, 2, "1e-9")])


def test_the_cusp_is_certified_by_the_fast_route_with_the_same_result(cusp_fit, monkeypatch):
    from reference.geometry.sphere_directional import SphereDirectional

    rows, res = cusp_fit
    assert res.internal["certificate"] == "fast"
    # the fit as before the fast route: mpmath polish and mpmath.iv certificate
    monkeypatch.setattr(SphereDirectional, "fast_intervals", False)
    slow = fit("sphere", rows, criterion="directional", coordinates="polar", digits=30, sigma=CUSP.noise_mm)
    assert slow.internal["certificate"] == "iv" and isinstance(slow.internal["feature"], SphereDirectionalCusp)
    assert res.to_dict() == slow.to_dict()
