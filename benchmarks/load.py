"""Load benchmark: evaluation throughput and latency against a trivial endpoint of the same server.

Starts ``fitref serve`` on a loopback port with a one-dataset suite (a sphere of
``--points`` points, certified once and cached in the temp directory), then for
each phase runs ``--clients`` concurrent keep-alive HTTP/1.1 clients for at most
``--duration`` seconds and ``--max-requests`` requests:

* ``GET /v1/health`` (the framework's own cost), and
* ``POST /v1/evaluations`` of a real float64 submission on that dataset:
  ``scipy.optimize.least_squares`` fits the sphere and its doubles are posted as
  JSON numbers (the reference's own decimal strings would take the comparison's
  identical-parameters shortcut and under-measure it).

Prints throughput, latency percentiles and the ratio.  Only 127.0.0.1 is
contacted; every loop is bounded in count and time; the server is stopped at
the end.  Usage: ``.venv/bin/python benchmarks/load.py [--points 10000]``.
"""
from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def build_suite(n_points: int) -> Path:
    """A suite directory holding one certified sphere dataset of n points (cached)."""
    from reference.dataset_file import points_sha256, write_document
    from reference.fit import fit
    from tests.service.factories import sphere_points

    root = Path(tempfile.gettempdir()) / f"fitref-bench-suite-{n_points}"
    if (root / "manifest.json").exists():
        return root
    root.mkdir(parents=True, exist_ok=True)
    pts = sphere_points(n_points)
    ref = fit("sphere", pts).to_dict()
    doc = {"id": f"bench-sphere-{n_points}", "suite": "bench", "feature": "sphere", "criterion": "orthogonal",
           "units": "mm", "difficulty": "average", "n_points": n_points, "points_sha256": points_sha256(pts),
           "reference": ref, "design": {"made_by": "benchmarks/load.py"}, "points": pts}
    write_document(doc, root / "d.json")
    (root / "manifest.json").write_text(json.dumps({"datasets": [{"id": doc["id"], "file": "d.json",
                                                                   "points_sha256": doc["points_sha256"]}]}))
    return root


async def _client(port, method, path, body, stop_at, budget, lat):
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    head = (f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\n\r\n").encode() + body
    try:
        while time.monotonic() < stop_at and budget[0] > 0:
            budget[0] -= 1
            t0 = time.perf_counter()
            writer.write(head)
            await writer.drain()
            status = await reader.readline()
            length = 0
            while True:
                line = await reader.readline()
                if line in (b"\r\n", b""):
                    break
                k, _, v = line.partition(b":")
                if k.lower() == b"content-length":
                    length = int(v)
            await reader.readexactly(length)
            lat.append((time.perf_counter() - t0, status.split()[1]))
    finally:
        writer.close()


async def phase(port, method, path, body, clients, duration, max_requests):
    lat, budget = [], [max_requests]
    stop_at = time.monotonic() + duration
    t0 = time.perf_counter()
    await asyncio.gather(*(_client(port, method, path, body, stop_at, budget, lat) for _ in range(clients)))
    wall = time.perf_counter() - t0
    ok = sorted(t for t, s in lat if s in (b"200", b"201"))
    if not ok:
        raise SystemExit(f"{method} {path}: no successful responses ({[s for _, s in lat][:3]})")
    pct = lambda q: ok[min(len(ok) - 1, int(q * len(ok)))] * 1000  # noqa: E731
    return {"requests": len(ok), "errors": len(lat) - len(ok), "throughput": len(ok) / wall,
            "p50_ms": pct(0.50), "p90_ms": pct(0.90), "p99_ms": pct(0.99), "max_ms": ok[-1] * 1000}


def _float64_fit(points) -> dict:
    """A float64 sphere fit as a typical submitter makes it (centred data, analytic Jacobian)."""
    import numpy as np
    from scipy.optimize import least_squares

    X = np.array(points, dtype=float)
    c0 = X.mean(axis=0)
    Y = X - c0
    r0 = float(np.mean(np.linalg.norm(Y, axis=1)))

    def res(p):
        return np.linalg.norm(Y - p[:3], axis=1) - p[3]

    def jac(p):
        d = Y - p[:3]
        n = np.linalg.norm(d, axis=1)[:, None]
        return np.hstack([-d / n, -np.ones((len(Y), 1))])

    sol = least_squares(res, np.r_[0, 0, 0, r0], jac=jac, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    return {"center": [float(x) for x in sol.x[:3] + c0], "radius": float(sol.x[3])}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=10_000)
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--duration", type=float, default=20.0, help="seconds per phase (upper bound)")
    ap.add_argument("--max-requests", type=int, default=20_000, help="requests per phase (upper bound)")
    args = ap.parse_args()
    suite = build_suite(args.points)
    doc = json.loads((suite / "d.json").read_text())
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    data = tempfile.mkdtemp(prefix="fitref-bench-")
    env = {**os.environ, "FITREF_DATA_DIR": data, "FITREF_DATASETS_DIR": str(suite), "FITREF_SECRET_KEY": "bench"}
    env.pop("FITREF_DATABASE_URL", None)
    srv = subprocess.Popen([sys.executable, "-m", "service.cli", "serve", "--port", str(port)], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(300):
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/v1/health", timeout=1)
                break
            except OSError:
                time.sleep(0.1)
        params = _float64_fit(doc["points"])
        body = json.dumps({"dataset_id": doc["id"], "parameters": params}).encode()
        # warm the dataset cache once
        req = urllib.request.Request(f"http://127.0.0.1:{port}/v1/evaluations", data=body,
                                     headers={"content-type": "application/json"})
        urllib.request.urlopen(req, timeout=600).read()
        health = asyncio.run(phase(port, "GET", "/v1/health", b"", args.clients, args.duration, args.max_requests))
        ev = asyncio.run(phase(port, "POST", "/v1/evaluations", body, args.clients, args.duration, args.max_requests))
    finally:
        srv.terminate()
        srv.wait(20)
    print(f"dataset: sphere, {args.points} points; {args.clients} clients; one uvicorn worker, SQLite")
    for name, r in (("GET /v1/health", health), ("POST /v1/evaluations", ev)):
        print(f"{name:22s} {r['requests']:6d} ok {r['errors']:3d} err  {r['throughput']:8.1f} req/s  "
              f"p50 {r['p50_ms']:8.1f} ms  p90 {r['p90_ms']:8.1f} ms  p99 {r['p99_ms']:8.1f} ms")
    print(f"evaluation / health throughput ratio: {ev['throughput'] / health['throughput']:.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
