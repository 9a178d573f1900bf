"""Simulated scans of sphere targets (reference.datasets.scanned) and the committed scanned suite."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from mpmath import mp

import reference.datasets.scanned as scanned
from reference.datasets.dataset_file import DATASETS_DIR, read_manifest
from reference.errors import InputError
from reference.fitting.fit import fit
from reference.datasets.generate import GenerationError
from reference.datasets.scanned import ScanDesign, scan_document, simulate

from .range_data import assert_sensitivities_predict_refits

NEAR = ScanDesign(radius=120.0, range_m=8.0, azimuth_deg=37.5, elevation_deg=12.0, points_per_revolution=10240,
                  noise_mm=0.5, seed=11)
FAR = ScanDesign(radius=60.0, range_m=45.0, azimuth_deg=250.0, elevation_deg=-8.0, points_per_revolution=20480,
                 noise_mm=1.5, max_incidence_deg=80.0, seed=12)


def _rays(rows):
    d, phi, theta = (np.array([float(r[k]) for r in rows]) for k in range(3))
    A = np.stack([np.cos(phi) * np.cos(theta), np.sin(phi) * np.cos(theta), np.sin(theta)], axis=1)
    return d, phi, theta, A


def _true(truth):
    return np.array([float(c) for c in truth["center"]]), float(truth["radius"])


def _first_hit(U, R, A):
    """Range of each ray's first intersection with the sphere and cos(incidence) (nan for a miss)."""
    p = A @ U
    q2 = U @ U - p * p
    w = np.sqrt(np.where(q2 < R * R, R * R - q2, np.nan))
    return p - w, w / R


@pytest.mark.parametrize("design", [NEAR, FAR], ids=["near", "far"])
def test_every_reading_lies_on_the_scanner_grid_and_on_the_visible_cap(design):
    rows, truth = simulate(design)
    d, phi, theta, A = _rays(rows)
    step = 2 * math.pi / design.points_per_revolution
    # bearings are grid angles j·Δ, k·Δ, rounded to the recorded decimals
    for a in (phi, theta):
        assert np.max(np.abs(a / step - np.round(a / step))) * step <= 0.6 * 10.0 ** -design.angle_decimals
    U, R = _true(truth)
    d_true, cos_inc = _first_hit(U, R, A)
    assert not np.isnan(d_true).any(), "a recorded ray misses the target"
    # one-sided: only the cap facing the scanner, and no return beyond the largest incidence
    assert np.all(cos_inc >= math.cos(math.radians(design.max_incidence_deg)) - 1e-12)
    assert np.all(d_true < np.linalg.norm(U))


@pytest.mark.parametrize("design", [NEAR, FAR], ids=["near", "far"])
def test_the_scan_keeps_every_grid_ray_that_returns_from_the_target(design):
    rows, truth = simulate(design)
    U, R = _true(truth)
    step = 2 * math.pi / design.points_per_revolution
    az, el = math.atan2(U[1], U[0]), math.asin(U[2] / np.linalg.norm(U))
    half = 3 * math.asin(R / np.linalg.norm(U)) / math.cos(abs(el) + 0.1)
    js = np.arange(math.floor((az - half) / step), math.ceil((az + half) / step) + 1)
    ks = np.arange(math.floor((el - half) / step), math.ceil((el + half) / step) + 1)
    J, K = np.meshgrid(js * step, ks * step)
    phi, theta = J.ravel(), K.ravel()
    A = np.stack([np.cos(phi) * np.cos(theta), np.sin(phi) * np.cos(theta), np.sin(theta)], axis=1)
    _, cos_inc = _first_hit(U, R, A)
    limit = math.cos(math.radians(design.max_incidence_deg))
    sure = np.sum(cos_inc > limit + 1e-9)
    maybe = np.sum(cos_inc > limit - 1e-9)
    assert sure <= len(rows) <= maybe
    assert abs(len(rows) - design.expected_points()) < 0.1 * len(rows) + 10


def test_range_noise_has_the_stated_standard_deviation_and_no_bias():
    design = ScanDesign(radius=140.0, range_m=6.0, azimuth_deg=10.0, elevation_deg=0.0, points_per_revolution=8192,
                        noise_mm=0.8, seed=5)
    rows, truth = simulate(design)
    d, _, _, A = _rays(rows)
    U, R = _true(truth)
    e = d - _first_hit(U, R, A)[0]
    n = len(e)
    assert n > 2000
    assert abs(e.mean()) < 4 * design.noise_mm / math.sqrt(n)
    assert abs(e.std(ddof=1) / design.noise_mm - 1) < 4 / math.sqrt(2 * n)


def test_a_scan_is_a_pure_function_of_its_design():
    assert simulate(FAR) == simulate(FAR)
    other = ScanDesign(**{**FAR.__dict__, "seed": FAR.seed + 1})
    assert simulate(other)[0] != simulate(FAR)[0]


@pytest.mark.parametrize("kw, words", [
    ({"radius": -1.0}, "radius must be positive"),
    ({"range_m": 0.2}, "at least three radii"),
    ({"noise_mm": 0.0}, "range noise must be positive"),
    ({"elevation_deg": 75.0}, "elevation must be within"),
    ({"max_incidence_deg": 89.0}, "largest angle of incidence"),
    ({"points_per_revolution": 100}, "points per revolution"),
])
def test_impossible_scans_are_refused_in_one_sentence(kw, words):
    with pytest.raises(InputError, match=words):
        simulate(ScanDesign(**{**NEAR.__dict__, **kw}))


def test_a_grid_too_coarse_for_the_target_is_refused():
    coarse = ScanDesign(**{**FAR.__dict__, "points_per_revolution": 720})
    with pytest.raises(InputError, match="only [0-3] rays on the target"):
        simulate(coarse)


@pytest.fixture(scope="module")
def far_docs():
    return {c: scan_document(FAR, id=f"t-{c}", suite="scanned", difficulty="higher", criterion=c)
            for c in ("directional", "orthogonal")}


def test_both_references_are_certified_on_the_same_polar_rows(far_docs):
    a, b = far_docs["directional"], far_docs["orthogonal"]
    assert a["points"] == b["points"] and a["coordinates"] == b["coordinates"] == "polar"
    for doc in (a, b):
        ref = doc["reference"]
        assert ref["status"] == "certified" and ref["certified_digits"] >= 30
        assert ref["covariance"]["sigma_source"] == "stated"
        assert ref["covariance"]["noise_in"] == ["d"]
        assert float(doc["design"]["truth_deviation_in_sigmas"]) <= scanned.TRUTH_SIGMAS
    # the two criteria are different estimators: their centres differ by more than the certified bounds
    ca = [mp.mpf(x) for x in a["reference"]["parameters"]["center"]]
    cb = [mp.mpf(x) for x in b["reference"]["parameters"]["center"]]
    assert max(abs(x - y) for x, y in zip(ca, cb)) > mp.mpf("1e-6")


@pytest.mark.parametrize("criterion", ["directional", "orthogonal"])
def test_published_sensitivities_predict_a_refit_after_changing_one_reading(far_docs, criterion):
    doc = far_docs[criterion]
    sens = doc["reference"]["sensitivities"]
    assert sens["parameters"] == ["center[0]", "center[1]", "center[2]", "radius"]
    assert sens["with_respect_to"] == ["d", "phi", "theta"] and len(sens["rows"]) == doc["n_points"]

    def params(rows):
        r = fit("sphere", rows, criterion=criterion, coordinates="polar", digits=30)
        return np.array([mp.mpf(x) for x in r.parameters["center"]] + [mp.mpf(r.parameters["radius"])])

    # central differences of certified refits (30 digits), the reading moved by ±h
    assert_sensitivities_predict_refits(doc["points"], sens["rows"], params,
                                        [(3, 0, "1e-6"), (len(doc["points"]) // 2, 1, "1e-9"), (7, 2, "1e-9")])


def test_the_covariance_is_the_range_noise_propagated_through_the_sensitivities(far_docs):
    for doc in far_docs.values():
        S = np.array([[[float(x) for x in p] for p in row] for row in doc["reference"]["sensitivities"]["rows"]])
        sigma = doc["design"]["noise_mm"]
        cov = sigma**2 * np.einsum("nc,nk->ck", S[:, :, 0], S[:, :, 0])
        pub = np.array([[float(x) for x in row] for row in doc["reference"]["covariance"]["matrix"]])
        assert np.allclose(cov, pub, rtol=1e-4, atol=1e-12)


def test_a_reference_far_from_the_simulated_truth_fails_the_build(monkeypatch):
    monkeypatch.setattr(scanned, "TRUTH_SIGMAS", 1e-3)
    with pytest.raises(GenerationError, match="standard deviations from the simulated truth"):
        scan_document(FAR, id="t", suite="scanned", difficulty="higher", criterion="orthogonal")


ROWS = [r for r in read_manifest(DATASETS_DIR)["datasets"] if r["suite"] == "scanned"] \
    if (DATASETS_DIR / "manifest.json").exists() else []


def test_the_committed_scanned_suite_spans_the_stated_targets_ranges_and_noise():
    docs = [json.loads((DATASETS_DIR / r["file"]).read_text()) for r in ROWS]
    scans = {}
    for doc in docs:
        scans.setdefault(json.dumps(doc["points"][:3]), []).append(doc)
    # every scan twice: one reference per criterion, companions naming each other
    assert all(sorted(d["criterion"] for d in pair) == ["directional", "orthogonal"] for pair in scans.values())
    for a, b in scans.values():
        assert a["design"]["companion"] == b["id"] and b["design"]["companion"] == a["id"]
    designs = [d["design"] for d in docs]
    radii = [d["radius"] for d in designs]
    ranges = [d["range_m"] for d in designs]
    noise = [d["noise_mm"] for d in designs]
    assert 50 <= min(radii) < 60 and 140 <= max(radii) <= 150
    assert 5 <= min(ranges) < 6 and 45 < max(ranges) <= 50
    assert 0.1 <= min(noise) < 0.15 and 1.7 < max(noise) <= 2
    for doc in docs:
        assert doc["reference"]["status"] == "certified"
        assert float(doc["design"]["truth_deviation_in_sigmas"]) <= scanned.TRUTH_SIGMAS
    # the truth deviations look like the maximum of four standard normals: the covariance is honest
    devs = [float(d["truth_deviation_in_sigmas"]) for d in designs]
    assert 0.7 < np.median(devs) < 2.0


@pytest.mark.parametrize("criterion", ["directional", "orthogonal"])
def test_monte_carlo_refits_of_a_committed_scan_agree_with_its_published_covariance(criterion):
    """Fresh range noise on the smallest committed scan, 400 float64 refits: their covariance is the published one."""
    from reference.fitting.fit import prepare_points

    small = min(r["n_points"] for r in ROWS)
    row = next(r for r in ROWS if r["n_points"] == small and r["criterion"] == criterion)
    doc = json.loads((DATASETS_DIR / row["file"]).read_text())
    sigma, trials = doc["design"]["noise_mm"], 400
    ref = fit("sphere", doc["points"], criterion=criterion, coordinates="polar", digits=15, sigma=sigma)
    feat, chart = ref.internal["feature"], ref.internal["chart"]
    q_ref = np.array([float(x) for x in ref.internal["q"]])
    _, _, _, P = prepare_points(doc["points"], 3, centre=False)
    published = np.array([[float(x) for x in r] for r in doc["reference"]["covariance"]["matrix"]])
    rng = np.random.default_rng(2026)
    samples = []
    for _ in range(trials):
        Pn = P.copy()
        Pn[:, 0] += rng.normal(0, sigma, len(P))
        sol = feat.solve_float(Pn, q_ref, chart, feat.scales(q_ref, float(np.max(np.abs(P)))))
        assert sol.converged
        samples.append(feat.canonical_f64(sol.q, chart))
    flat = np.array([list(s["center"]) + [s["radius"]] for s in samples])
    emp = np.cov(flat.T)
    # each variance to within 5 of its relative standard errors √(2/trials); correlations to 5/√trials
    for j in range(4):
        assert abs(emp[j, j] / published[j, j] - 1) < 5 * math.sqrt(2 / trials), (j, emp[j, j], published[j, j])
    sd_e, sd_p = np.sqrt(np.diag(emp)), np.sqrt(np.diag(published))
    np.testing.assert_allclose(emp / np.outer(sd_e, sd_e), published / np.outer(sd_p, sd_p), atol=5 / math.sqrt(trials))
