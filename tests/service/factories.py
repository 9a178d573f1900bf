"""Factories for the service tests: certified datasets built by the reference fitter from constructed points."""
from __future__ import annotations

import asyncio
import json
import math
from functools import lru_cache
from pathlib import Path

import numpy as np

from reference.datasets.dataset_file import points_sha256, write_document
from reference.fitting.fit import fit


def sphere_points(n=24, center=(10.0, -4.0, 2.5), radius=5.0, wobble=1e-3):
    pts = []
    golden = math.pi * (3 - math.sqrt(5))
    for i in range(n):
        z = 1 - 2 * (i + 0.5) / n
        r = math.sqrt(1 - z * z)
        t = golden * i
        d = radius + wobble * math.sin(7 * i)
        p = (center[0] + d * r * math.cos(t), center[1] + d * r * math.sin(t), center[2] + d * z)
        pts.append([f"{x:.5f}" for x in p])
    return pts


def circle_points(n=16, center=(3.0, 4.0), radius=2.0, wobble=1e-3):
    pts = []
    for i in range(n):
        t = 2 * math.pi * i / n
        d = radius + wobble * math.cos(5 * i + 1)
        pts.append([f"{center[0] + d * math.cos(t):.5f}", f"{center[1] + d * math.sin(t):.5f}"])
    return pts


@lru_cache
def _document(feature: str, dataset_id: str, n: int, difficulty: str) -> str:
    pts = sphere_points(n) if feature == "sphere" else circle_points(n)
    res = fit(feature, pts)
    ref = res.to_dict()
    return json.dumps({
        "id": dataset_id, "suite": "open", "feature": feature, "criterion": "orthogonal", "units": "mm",
        "difficulty": difficulty, "n_points": len(pts), "points_sha256": points_sha256(pts),
        "reference": ref, "design": {"made_by": "tests.service.factories"}, "points": pts,
    })


def dataset_document(feature="sphere", dataset_id="sphere-test-001", n=24, difficulty="lower") -> dict:
    """A certified dataset document (cached: the fit runs once per argument set)."""
    return json.loads(_document(feature, dataset_id, n, difficulty))


def write_suite(root: Path, docs: list[dict]) -> Path:
    """Write documents and their manifest as the open suite lays them out."""
    root.mkdir(parents=True, exist_ok=True)
    entries = []
    for d in docs:
        write_document(d, root / f"{d['id']}.json")
        entries.append({"id": d["id"], "feature": d["feature"], "criterion": d["criterion"],
                        "difficulty": d.get("difficulty"), "n_points": len(d["points"]), "file": f"{d['id']}.json",
                        "points_sha256": d["points_sha256"]})
    (root / "manifest.json").write_text(json.dumps({"datasets": entries}))
    return root


def exact_parameters(doc: dict) -> dict:
    """The reference's own parameters, as a submission."""
    return dict(doc["reference"]["parameters"])


@lru_cache
def _directional_document(dataset_id: str, sigma: float, seed: int) -> str:
    # a sphere target scanned from the origin, as the scanned-sphere suite lays it out: Cartesian points
    # in the scanner's frame, the directional reference, its covariance from range noise
    from tests.reference.test_sphere_directional import cartesian_rows, scan

    pts = cartesian_rows(scan(sigma=sigma, step=0.006, seed=seed))
    ref = fit("sphere", pts, criterion="directional").to_dict()
    return json.dumps({
        "id": dataset_id, "suite": "open", "feature": "sphere", "criterion": "directional", "units": "mm",
        "difficulty": "average", "n_points": len(pts), "points_sha256": points_sha256(pts),
        "reference": ref, "design": {"made_by": "tests.service.factories"}, "points": pts,
    })


def directional_document(dataset_id="sphere-directional-test-001", sigma=5e-4, seed=3) -> dict:
    """A certified directional sphere dataset: a 100 mm target 5 m from the scanner, range noise ``sigma``."""
    return json.loads(_directional_document(dataset_id, sigma, seed))


def scipy_range_sphere_fit(points, criterion, start="algebraic"):
    """A float64 fit of the polar rows by scipy least_squares with analytic derivatives.

    Rays that miss the trial sphere get the exterior error of seed 000 §3.1.  The start is the
    algebraic sphere of the points, or (``start="centroid"``) a cruder guess: the centroid pushed
    away from the scanner by half a radius.
    """
    from scipy.optimize import least_squares

    P = np.array([[float(x) for x in r] for r in points])
    d, phi, theta = P.T
    A = np.stack([np.cos(phi) * np.cos(theta), np.sin(phi) * np.cos(theta), np.sin(theta)], axis=1)
    X = d[:, None] * A

    def residuals(v, jac=False):
        U, R = v[:3], v[3]
        if criterion == "orthogonal":
            D = X - U
            r = np.linalg.norm(D, axis=1)
            return np.c_[-D / r[:, None], -np.ones(len(r))] if jac else r - R
        p = A @ U
        # V = U − p A and q² = ‖V‖², not ‖U‖² − p²: the difference of two squares of 50 m loses 8 digits
        V = U - p[:, None] * A
        q2 = np.sum(V * V, axis=1)
        hit = q2 < R * R
        s = np.sqrt(np.where(hit, R * R - q2, 1.0))
        if not jac:
            interior = d - p + s
            q = np.sqrt(q2)
            return np.where(hit, interior, np.hypot(p - d, q - R))
        # analytic derivatives: a finite-difference Jacobian biases a fit with residuals this large
        J_hit = np.c_[-A - V / s[:, None], R / s]
        q = np.sqrt(q2)
        g = np.maximum(np.hypot(p - d, q - R), 1e-300)
        J_miss = np.c_[((p - d)[:, None] * A + ((q - R) / q)[:, None] * V) / g[:, None], -(q - R) / g]
        return np.where(hit[:, None], J_hit, J_miss)

    # start: the algebraic sphere of the points in a frame at their centroid (Kåsa)
    c0 = X.mean(axis=0)
    Y = X - c0
    M = np.c_[2 * Y, np.ones(len(Y))]
    w = np.linalg.lstsq(M, np.sum(Y * Y, axis=1), rcond=None)[0]
    v0 = np.r_[c0 + w[:3], np.sqrt(w[3] + w[:3] @ w[:3])]
    if start == "centroid":
        r0 = np.ptp(X, axis=0).max() / 2
        v0 = np.r_[c0 + 0.5 * r0 * c0 / np.linalg.norm(c0), r0]
    sol = least_squares(residuals, v0, jac=lambda v: residuals(v, jac=True), xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        method="lm")
    return {"center": [float(x) for x in sol.x[:3]], "radius": float(sol.x[3])}


def post_then_hang_up(app, path: str, body: bytes, hang_up: asyncio.Event, headers=()):
    """POST through the app's ASGI interface (``headers``: extra (name, value) byte pairs); the client disconnects
    once ``hang_up`` is set."""
    sent = []
    delivered = False

    async def receive():
        nonlocal delivered
        if not delivered:
            delivered = True
            return {"type": "http.request", "body": body, "more_body": False}
        await hang_up.wait()
        return {"type": "http.disconnect"}

    async def send(message):
        sent.append(message)

    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": "POST", "scheme": "http",
             "path": path, "raw_path": path.encode(), "query_string": b"", "root_path": "",
             "headers": [(b"host", b"testserver"), (b"content-type", b"application/json"),
                         (b"content-length", str(len(body)).encode()), *headers],
             "client": ("127.0.0.1", 1), "server": ("testserver", 80)}
    return app(scope, receive, send), sent
