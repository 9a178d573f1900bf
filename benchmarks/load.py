"""Load benchmark: evaluation throughput and latency against a trivial endpoint of the same server, same run.

Starts ``fitref serve`` (``--workers`` processes, SQLite in a temp directory
unless ``--database-url``) on a loopback port with a one-dataset suite (a
sphere of ``--points`` points, certified once and cached in the temp
directory, or with ``--dataset`` a committed dataset file of any feature).
Then, for each concurrency in ``--latency-clients`` and ``--clients``
(keep-alive HTTP/1.1 clients in one asyncio process), it runs
two or three phases back to back, each for at most ``--duration`` seconds and
``--max-requests`` requests:

* ``GET /v1/health`` (the framework's own cost: routing, a worker-thread hop,
  a small JSON answer);
* ``POST /v1/evaluations`` of float64 sphere fits as submitters make them;
* with ``--store-baseline``, ``POST /v1/bench/store`` of the same bodies: the
  evaluation route with the comparison taken from memory
  (``benchmarks/load_app.py``), i.e. the framework's and the durable store's
  own cost.

Every latency percentile is measured at the concurrency printed on its row:
with c clients on one worker, queueing alone makes a latency about c times
the service time, so the low-concurrency rows (1 and 2 clients by default)
show the service time and the high one (8) the throughput.  The ratio of the
two throughputs is taken at each concurrency, in the same run.

The submissions differ from request to request, so that no cache of answers
can be what is measured: real ``scipy.optimize.least_squares`` fits (method
``lm`` and ``trf``, several starting points), and each of them again with its
last digits varied (every coordinate and the radius moved by a few units in
the last place), posted as JSON numbers.  The reference's own decimal strings
would take the comparison's identical-parameters shortcut and under-measure
it.  With ``--dataset`` the submissions are the dataset's reference rounded to
float64 and each number moved by a few units in the last place (a float64
fitter that found the minimum, for any feature).  Every evaluation must answer
201.

The server's CPU time per request (its worker processes, from /proc) is
printed beside the wall-clock figures: the client shares the machine.  Only
127.0.0.1 is contacted; every loop is bounded in count and time; the server
is stopped at the end.

Three more cases (issue 16):

* ``--mixed``: one client streams last-digit submissions on the 10 000-point
  cylinder (the reference's decimals with one last digit moved, as
  ``benchmarks/scoring.py`` makes them) while one client's float64
  evaluations of the 10 000-point sphere are timed, idle and then loaded:
  the p99 ratio, for each ``--scoring-workers`` (``0,2``: the in-process
  lock, then the worker pool), ``--repeat`` times;
* ``--big-bodies N``: the resident memory of all the server's processes
  while N clients send 30 MB ``POST /v1/fits`` bodies at once (announced by
  Content-Length, then chunked), and the longest ``GET /v1/health`` meanwhile;
* ``--workers 1,2 --database-url ...``: the throughput case once per worker
  count, and the scaling of evaluations/s; ``--dataset`` takes several files,
  and with ``--store-baseline`` the evaluation / unscored-store ratio is
  summarised per dataset.

Usage::

    .venv/bin/python benchmarks/load.py [--points 10000] [--workers 2] [--clients 8] [--latency-clients 1,2]
    .venv/bin/python benchmarks/load.py --dataset datasets/scale/*-scale-001.json --store-baseline
    .venv/bin/python benchmarks/load.py --mixed --scoring-workers 0,2 --duration 10
    .venv/bin/python benchmarks/load.py --big-bodies 4
    .venv/bin/python benchmarks/load.py --workers 1,2 --database-url postgresql+psycopg://postgres@127.0.0.1/test
"""
from __future__ import annotations

import argparse
import asyncio
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def build_suite(n_points: int) -> Path:
    """A suite directory holding one certified sphere dataset of n points (cached)."""
    from reference.datasets.dataset_file import points_sha256, write_document
    from reference.fitting.fit import fit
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
    _write_manifest(root, doc)
    return root


def _write_manifest(root: Path, doc: dict) -> None:
    """The manifest of a suite directory whose one dataset, ``doc``, is in d.json."""
    (root / "manifest.json").write_text(json.dumps({"datasets": [{"id": doc["id"], "file": "d.json",
                                                                   "points_sha256": doc["points_sha256"]}]}))


async def _client(port, method, path, bodies, run, budget, lat, delay, connected):
    # several workers share one listening socket and the first to wake accepts a whole burst of connections:
    # staggered opening spreads them; the clock starts once every client is connected
    await asyncio.sleep(delay)
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    connected.release()
    await run["go"].wait()
    try:
        while time.monotonic() < run["stop_at"] and budget[0] > 0:
            budget[0] -= 1
            body = bodies[budget[0] % len(bodies)]
            head = (f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                    f"Content-Length: {len(body)}\r\n\r\n").encode() + body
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


def _cpu_seconds(pid: int) -> dict:
    """User + system CPU seconds of a process and of each of its descendants (the uvicorn workers), by pid."""
    tick = os.sysconf("SC_CLK_TCK")
    out, todo = {}, [pid]
    while todo:
        p = todo.pop()
        try:
            fields = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
            out[p] = (int(fields[11]) + int(fields[12])) / tick
            for task in Path(f"/proc/{p}/task").iterdir():
                todo.extend(int(c) for c in (task / "children").read_text().split())
        except (FileNotFoundError, ProcessLookupError):
            continue
    return out


async def phase(port, method, path, bodies, clients, duration, max_requests, server_pid=None, expect=(b"200",),
                stagger=0.0):
    lat, budget = [], [max_requests]
    run = {"go": asyncio.Event(), "stop_at": 0.0}
    connected = asyncio.Semaphore(0)
    tasks = [asyncio.create_task(_client(port, method, path, bodies, run, budget, lat, i * stagger, connected))
             for i in range(clients)]
    for _ in range(clients):
        await connected.acquire()
    cpu0 = _cpu_seconds(server_pid) if server_pid else {}
    t0 = time.perf_counter()
    run["stop_at"] = time.monotonic() + duration
    run["go"].set()
    await asyncio.gather(*tasks)
    wall = time.perf_counter() - t0
    cpu1 = _cpu_seconds(server_pid) if server_pid else {}
    per = {p: cpu1[p] - cpu0.get(p, 0.0) for p in cpu1}
    cpu = sum(per.values()) if server_pid else None
    ok = sorted(t for t, s in lat if s in expect)
    if not ok or len(ok) != len(lat):
        bad = [s for _, s in lat if s not in expect][:3]
        raise SystemExit(f"{method} {path}: {len(lat) - len(ok)} of {len(lat)} answers were not {expect} ({bad})")
    pct = lambda q: ok[min(len(ok) - 1, int(q * len(ok)))] * 1000  # noqa: E731
    return {"requests": len(ok), "throughput": len(ok) / wall, "p50_ms": pct(0.50), "p90_ms": pct(0.90),
            "p99_ms": pct(0.99), "max_ms": ok[-1] * 1000, "cpu_ms": None if cpu is None else cpu / len(ok) * 1000,
            "cpu_share": sorted((round(c / cpu, 2) for c in per.values() if c > 0.01 * cpu), reverse=True) if cpu else []}


def _float64_fits(points) -> list[dict]:
    """Sphere fits as float64 fitters make them: scipy least_squares, two methods, several starts (centred data)."""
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

    fits, seen = [], set()
    rng = np.random.default_rng(0)
    for method in ("lm", "trf"):
        for k in range(4):
            start = np.r_[rng.normal(0, 0.05 * r0 * (k > 0), 3), r0 * (1 + 0.02 * k)]
            sol = least_squares(res, start, jac=jac, method=method, xtol=1e-15, ftol=1e-15, gtol=1e-15)
            key = tuple(sol.x.tolist())
            if key not in seen:
                seen.add(key)
                fits.append({"center": [float(x) for x in sol.x[:3] + c0], "radius": float(sol.x[3])})
    return fits


def submissions(doc: dict, n: int) -> list[bytes]:
    """n distinct request bodies: the real fits, and each with its last digits varied (a few ulps)."""
    import numpy as np

    fits = _float64_fits(doc["points"])
    rng = np.random.default_rng(1)
    bodies, seen = [], set()
    for i in range(100 * n):
        if len(bodies) == n:
            break
        f = fits[i % len(fits)]
        if i < len(fits):
            p = f
        else:
            vals = np.array(f["center"] + [f["radius"]])
            steps = rng.integers(-8, 9, 4)
            moved = [float(x) for x in (vals + steps * np.spacing(vals))]
            p = {"center": moved[:3], "radius": moved[3]}
        body = json.dumps({"dataset_id": doc["id"], "parameters": p}).encode()
        if body not in seen:
            seen.add(body)
            bodies.append(body)
    return bodies


def committed_suite(path: Path) -> Path:
    """A one-dataset suite directory (a temporary one) holding a copy of a committed dataset file."""
    text = path.read_text()
    root = Path(tempfile.mkdtemp(prefix="fitref-bench-suite-"))
    (root / "d.json").write_text(text)
    _write_manifest(root, json.loads(text))
    return root


def reference_roundings(doc: dict, n: int) -> list[bytes]:
    """n distinct bodies: the reference rounded to float64, each number then moved by a few units in the last place.

    What a float64 fitter that found the right minimum submits, for any feature (the sphere's own scipy fits are
    in :func:`submissions`).
    """
    import numpy as np

    rng = np.random.default_rng(1)
    ref = doc["reference"]["parameters"]
    bodies, seen = [], set()
    for _ in range(100 * n):
        if len(bodies) == n:
            break
        p = {}
        for k, v in ref.items():
            vals = np.array([float(x) for x in (v if isinstance(v, list) else [v])])
            moved = [float(x) for x in vals + rng.integers(-8, 9, len(vals)) * np.spacing(vals)]
            p[k] = moved if isinstance(v, list) else moved[0]
        body = json.dumps({"dataset_id": doc["id"], "parameters": p}).encode()
        if body not in seen:
            seen.add(body)
            bodies.append(body)
    return bodies


def multi_suite(paths: list[Path]) -> Path:
    """A suite directory (a temporary one) holding copies of committed dataset files."""
    root = Path(tempfile.mkdtemp(prefix="fitref-bench-suite-"))
    entries = []
    for i, path in enumerate(paths):
        text = path.read_text()
        doc = json.loads(text)
        (root / f"d{i}.json").write_text(text)
        entries.append({"id": doc["id"], "file": f"d{i}.json", "points_sha256": doc["points_sha256"]})
    (root / "manifest.json").write_text(json.dumps({"datasets": entries}))
    return root


def last_digit_bodies(doc: dict, n: int) -> list[bytes]:
    """Up to n distinct bodies: the reference's own decimals with the last digit of one number moved by 1 to 4.

    What a good extended-precision submitter sends (``benchmarks/scoring.py``'s "last digit"): the comparison's
    slowest path before issue 16's scoring work.
    """
    from decimal import Decimal

    ref = doc["reference"]["parameters"]
    slots = [(k, j) for k, v in ref.items() for j in range(len(v) if isinstance(v, list) else 1)]
    bodies = []
    for step in (1, -1, 2, -2, 3, -3, 4, -4):
        for k, j in slots:
            if len(bodies) == n:
                return bodies
            p = {key: (list(v) if isinstance(v, list) else v) for key, v in ref.items()}
            old = p[k][j] if isinstance(p[k], list) else p[k]
            d = Decimal(old)
            new = str(d + step * Decimal(1).scaleb(d.as_tuple().exponent))
            if isinstance(p[k], list):
                p[k][j] = new
            else:
                p[k] = new
            bodies.append(json.dumps({"dataset_id": doc["id"], "parameters": p}).encode())
    return bodies


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def server(suite: Path, *, workers: int = 1, database_url: str | None = None, store_baseline: bool = False,
           env_extra: dict | None = None):
    """``fitref serve`` (or the store-baseline app) on a loopback port; yields (port, pid); stopped at the end."""
    port = _free_port()
    data = tempfile.mkdtemp(prefix="fitref-bench-")
    env = {**os.environ, "FITREF_DATA_DIR": data, "FITREF_DATASETS_DIR": str(suite), "FITREF_SECRET_KEY": "bench",
           **(env_extra or {})}
    env.pop("FITREF_DATABASE_URL", None)
    schema = admin = None
    if database_url:
        # a schema of its own, dropped at the end: the database's other users are not touched
        from sqlalchemy import create_engine, text

        schema = f"fitref_bench_{os.getpid()}_{port}"
        admin = create_engine(database_url)
        with admin.begin() as c:
            c.execute(text(f'CREATE SCHEMA "{schema}"'))
        sep = "&" if "?" in database_url else "?"
        env["FITREF_DATABASE_URL"] = f"{database_url}{sep}options=-csearch_path%3D{schema}"
    if store_baseline:
        # the same server with one more route: migrate and load once, then uvicorn on the benchmark's factory
        subprocess.run([sys.executable, "-c", "from service.config import Settings; from service.db import "
                        "init_database; init_database(Settings()).dispose()"], env=env, check=True, cwd=ROOT)
        cmd = [sys.executable, "-m", "uvicorn", "load_app:create_app", "--factory", "--app-dir",
               str(ROOT / "benchmarks"), "--port", str(port), "--workers", str(workers), "--log-level", "info"]
        env["FITREF_AUTO_MIGRATE"] = "false"
    else:
        cmd = [sys.executable, "-m", "service.cli", "serve", "--port", str(port), "--workers", str(workers)]
    srv = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(1200):
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/v1/health", timeout=1)
                break
            except OSError:
                time.sleep(0.1)
        yield port, srv.pid
    finally:
        srv.terminate()
        srv.wait(30)
        shutil.rmtree(data, ignore_errors=True)
        if schema:
            from sqlalchemy import text

            with admin.begin() as c:
                c.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
            admin.dispose()


def warm(port: int, bodies: list[bytes], workers: int) -> None:
    """Every worker reads and prepares the dataset once before anything is timed."""
    stagger = 0.05 if workers > 1 else 0.0
    asyncio.run(phase(port, "POST", "/v1/evaluations", bodies[:4 * workers], 4 * workers, 600, 16 * workers,
                      expect=(b"201",), stagger=stagger))


# -- the mixed load: a last-digit stream beside timed float64 evaluations ------------------------------------------
async def _stream(port, bodies, stop: asyncio.Event, done: list):
    """One keep-alive client posting ``bodies`` round and round until ``stop``; each answer's latency into done."""
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    i = 0
    try:
        while not stop.is_set():
            body = bodies[i % len(bodies)]
            i += 1
            t0 = time.perf_counter()
            writer.write((f"POST /v1/evaluations HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                          f"Content-Length: {len(body)}\r\n\r\n").encode() + body)
            await writer.drain()
            status = (await reader.readline()).split()[1]
            length = 0
            while True:
                line = await reader.readline()
                if line in (b"\r\n", b""):
                    break
                k, _, v = line.partition(b":")
                if k.lower() == b"content-length":
                    length = int(v)
            await reader.readexactly(length)
            if status != b"201":
                raise SystemExit(f"the background stream was answered {status!r}")
            done.append(time.perf_counter() - t0)
    finally:
        writer.close()


async def mixed(port, pid, fg_bodies, bg_bodies, duration, max_requests):
    idle = await phase(port, "POST", "/v1/evaluations", fg_bodies, 1, duration, max_requests, pid, expect=(b"201",))
    stop, bg = asyncio.Event(), []
    task = asyncio.create_task(_stream(port, bg_bodies, stop, bg))
    while not bg:                   # the stream is going (its first answer is in) before the clock starts
        await asyncio.sleep(0.05)
    loaded = await phase(port, "POST", "/v1/evaluations", fg_bodies, 1, duration, max_requests, pid, expect=(b"201",))
    stop.set()
    await task
    return idle, loaded, bg


def run_mixed(args) -> None:
    sphere = ROOT / "datasets/scale/sphere-scale-001.json"
    cylinder = ROOT / "datasets/scale/cylinder-scale-001.json"
    suite = multi_suite([sphere, cylinder])
    sdoc, cdoc = json.loads(sphere.read_text()), json.loads(cylinder.read_text())
    fg = reference_roundings(sdoc, 2000)
    bg = last_digit_bodies(cdoc, 56)
    print(f"mixed load: one client streams {len(bg)} distinct last-digit submissions on {cdoc['id']} while one "
          f"client's float64 evaluations of {sdoc['id']} are timed ({args.duration:g} s a phase)")
    print(f"{'scoring workers':>15s} {'repeat':>6s} {'idle p50':>9s} {'idle p99':>9s} {'loaded p50':>11s} "
          f"{'loaded p99':>11s} {'p99 ratio':>9s} {'stream ms (median)':>19s}")
    for sw in [int(x) for x in args.scoring_workers.split(",")]:
        with server(suite, env_extra={"FITREF_SCORING_WORKERS": str(sw)}) as (port, pid):
            warm(port, fg, 1)
            warm(port, bg, 1)
            for rep in range(args.repeat):
                idle, loaded, streamed = asyncio.run(mixed(port, pid, fg, bg, args.duration, args.max_requests))
                med = sorted(streamed)[len(streamed) // 2] * 1000
                print(f"{sw:15d} {rep + 1:6d} {idle['p50_ms']:9.2f} {idle['p99_ms']:9.2f} {loaded['p50_ms']:11.2f} "
                      f"{loaded['p99_ms']:11.2f} {loaded['p99_ms'] / idle['p99_ms']:9.2f} {med:19.1f}", flush=True)
    shutil.rmtree(suite, ignore_errors=True)


# -- large bodies: memory of the server's processes under 4 concurrent 30 MB bodies --------------------------------
def _rss_bytes(pid: int) -> int:
    """Resident memory of a process and all its descendants (uvicorn workers, scoring and fit workers)."""
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        try:
            for line in Path(f"/proc/{p}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1]) * 1024
            for task in Path(f"/proc/{p}/task").iterdir():
                todo.extend(int(c) for c in (task / "children").read_text().split())
        except (FileNotFoundError, ProcessLookupError):
            continue
    return total


async def _big_post(port, path, size, chunked) -> bytes:
    """POST ``size`` bytes of a fits body, honestly announced or chunked; the status the server answered.

    The answer is read while the body is being sent: a server that refuses stops reading, and one that closed
    the connection would make the client's further writes reset it (and lose the answer unread).
    """
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    head = f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
    head += "Transfer-Encoding: chunked\r\n\r\n" if chunked else f"Content-Length: {size}\r\n\r\n"
    piece = b'[1.25, 2.5, 3.75],' * (262144 // 18)
    answer = asyncio.create_task(reader.readline())
    try:
        start = b'{"feature": "sphere", "points": ['
        writer.write(head.encode() + (b"%x\r\n%s\r\n" % (len(start), start) if chunked else start))
        await writer.drain()
        await asyncio.wait([answer], timeout=0.5)
        sent = 0
        while sent < size and not answer.done():
            data = piece[: size - sent]
            writer.write(b"%x\r\n%s\r\n" % (len(data), data) if chunked else data)
            await writer.drain()
            sent += len(data)
        if chunked and not answer.done():
            writer.write(b"0\r\n\r\n")
            await writer.drain()
    except (ConnectionResetError, BrokenPipeError):
        pass
    try:
        line = await asyncio.wait_for(answer, 30)
    except (asyncio.TimeoutError, ConnectionResetError):
        line = b""
    writer.close()
    return line.split()[1] if line.split() else b"(none)"


async def big_bodies(port, pid, n, size, chunked):
    stop, peak, health = asyncio.Event(), [0], []

    async def sample():
        while not stop.is_set():
            peak[0] = max(peak[0], _rss_bytes(pid))
            await asyncio.sleep(0.02)

    async def probe():
        reader, writer = await asyncio.open_connection("127.0.0.1", port)
        while not stop.is_set():
            t0 = time.perf_counter()
            writer.write(b"GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            await writer.drain()
            await reader.readline()
            length = 0
            while True:
                line = await reader.readline()
                if line in (b"\r\n", b""):
                    break
                k, _, v = line.partition(b":")
                if k.lower() == b"content-length":
                    length = int(v)
            await reader.readexactly(length)
            health.append(time.perf_counter() - t0)
            await asyncio.sleep(0.01)
        writer.close()

    before = _rss_bytes(pid)
    tasks = [asyncio.create_task(sample()), asyncio.create_task(probe())]
    t0 = time.perf_counter()
    statuses = await asyncio.gather(*[_big_post(port, "/v1/fits", size, chunked) for _ in range(n)])
    wall = time.perf_counter() - t0
    await asyncio.sleep(0.5)
    stop.set()
    await asyncio.gather(*tasks)
    return {"before": before, "peak": peak[0], "after": _rss_bytes(pid), "statuses": statuses, "wall": wall,
            "health_max_ms": max(health) * 1000 if health else None}


def run_big_bodies(args) -> None:
    suite = multi_suite([ROOT / "datasets/scale/sphere-scale-001.json"])
    size = 30 * 1024 * 1024
    print(f"{args.big_bodies} concurrent {size >> 20} MB POST /v1/fits bodies; resident memory of all the server's "
          f"processes (MB), before / peak / after; the longest GET /v1/health meanwhile")
    with server(suite) as (port, pid):
        for rep in range(args.repeat):
            for chunked in (False, True):
                r = asyncio.run(big_bodies(port, pid, args.big_bodies, size, chunked))
                print(f"  {'chunked' if chunked else 'Content-Length'}: {r['before'] / 2**20:.0f} / "
                      f"{r['peak'] / 2**20:.0f} / {r['after'] / 2**20:.0f} MB; answers "
                      f"{b' '.join(r['statuses']).decode()}; all answered in {r['wall']:.2f} s; health max "
                      f"{r['health_max_ms']:.1f} ms", flush=True)
    shutil.rmtree(suite, ignore_errors=True)


def run_throughput(args) -> None:
    """The evaluation route against GET /v1/health (and the unscored store), per dataset and worker count."""
    levels = sorted({int(x) for x in args.latency_clients.split(",") if x} | {args.clients})
    worker_counts = [int(x) for x in str(args.workers).split(",")]
    cases = []
    if args.dataset:
        for path in args.dataset:
            suite = committed_suite(path)
            doc = json.loads((suite / "d.json").read_text())
            cases.append((suite, doc, reference_roundings(doc, min(args.max_requests, 5000)),
                          "the reference in float64, last digits varied", True))
    else:
        suite = build_suite(args.points)
        doc = json.loads((suite / "d.json").read_text())
        cases.append((suite, doc, submissions(doc, min(args.max_requests, 5000)), "float64 fits, last digits varied",
                      False))
    db = "PostgreSQL" if args.database_url else "SQLite (WAL, synchronous=FULL)"
    env_extra = {"FITREF_SCORING_WORKERS": args.scoring_workers.split(",")[0]}
    summary = []
    for suite, doc, bodies, made, temporary in cases:
        for workers in worker_counts:
            rows = []
            with server(suite, workers=workers, database_url=args.database_url, store_baseline=args.store_baseline,
                        env_extra=env_extra) as (port, pid):
                warm(port, bodies, workers)
                stagger = 0.05 if workers > 1 else 0.0
                for c in levels:
                    h = asyncio.run(phase(port, "GET", "/v1/health", [b""], c, args.duration, args.max_requests, pid,
                                          stagger=stagger))
                    e = asyncio.run(phase(port, "POST", "/v1/evaluations", bodies, c, args.duration,
                                          args.max_requests, pid, expect=(b"201",), stagger=stagger))
                    st = asyncio.run(phase(port, "POST", "/v1/bench/store", bodies, c, args.duration,
                                           args.max_requests, pid, expect=(b"201",), stagger=stagger)) \
                        if args.store_baseline else None
                    rows.append((c, h, e, st))
            print(f"dataset: {doc['id']} ({doc['feature']}, {doc.get('criterion', 'orthogonal')}, "
                  f"{len(doc['points'])} points); {workers} uvicorn worker(s), {db}, FITREF_SCORING_WORKERS="
                  f"{env_extra['FITREF_SCORING_WORKERS']}; {len(bodies)} distinct submissions ({made}), each "
                  f"answered 201")
            print(f"{'clients':>7s}  {'endpoint':22s} {'ok':>6s} {'req/s':>8s} {'p50 ms':>7s} {'p90 ms':>7s} "
                  f"{'p99 ms':>7s} {'cpu ms/req':>10s}  shares")
            for c, h, e, st in rows:
                for name, r in (("GET /v1/health", h), ("POST /v1/evaluations", e), ("POST /v1/bench/store", st)):
                    if r is None:
                        continue
                    print(f"{c:7d}  {name:22s} {r['requests']:6d} {r['throughput']:8.1f} {r['p50_ms']:7.2f} "
                          f"{r['p90_ms']:7.2f} {r['p99_ms']:7.2f} {r['cpu_ms']:10.3f}  "
                          f"{'/'.join(f'{x:.2f}' for x in r['cpu_share'])}")
                print(f"{c:7d}  evaluation / health throughput ratio: {e['throughput'] / h['throughput']:.3f}")
                if st is not None:
                    print(f"{c:7d}  unscored store / health: {st['throughput'] / h['throughput']:.3f}; "
                          f"evaluation / unscored store: {e['throughput'] / st['throughput']:.3f}")
            top = rows[-1]
            summary.append((doc["id"], workers, top[2]["throughput"],
                            top[2]["throughput"] / top[3]["throughput"] if top[3] else None))
            sys.stdout.flush()
        if temporary:
            shutil.rmtree(suite, ignore_errors=True)
    print(f"summary at {levels[-1]} clients: dataset, workers, evaluations/s, evaluation / unscored store")
    for ds, w, tput, ratio in summary:
        print(f"  {ds:36s} {w:2d} {tput:8.1f}  {'' if ratio is None else f'{ratio:.3f}'}")
    by = {}
    for ds, w, tput, _ in summary:
        by.setdefault(ds, {})[w] = tput
    for ds, t in by.items():
        if 1 in t and 2 in t:
            print(f"  {ds}: 1 -> 2 workers scaling of evaluations/s: {t[2] / t[1]:.2f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=10_000)
    ap.add_argument("--clients", type=int, default=8, help="the throughput concurrency")
    ap.add_argument("--latency-clients", default="1,2", help="the low concurrencies (comma-separated)")
    ap.add_argument("--workers", default="1", help="uvicorn worker processes; several (e.g. 1,2) for the scaling")
    ap.add_argument("--scoring-workers", default="2",
                    help="FITREF_SCORING_WORKERS of each server process (with --mixed a list, e.g. 0,2: 0 is the "
                         "in-process lock)")
    ap.add_argument("--database-url", default=None, help="e.g. postgresql+psycopg://postgres@127.0.0.1/test")
    ap.add_argument("--duration", type=float, default=15.0, help="seconds per phase (upper bound)")
    ap.add_argument("--max-requests", type=int, default=20_000, help="requests per phase (upper bound)")
    ap.add_argument("--store-baseline", action="store_true",
                    help="also time POST /v1/bench/store (benchmarks/load_app.py): the evaluation route without "
                         "the comparison, so the scoring's own share shows")
    ap.add_argument("--dataset", type=Path, nargs="+", default=None,
                    help="committed dataset files to score instead of the generated sphere (e.g. "
                         "datasets/scale/*-scale-001.json); submissions are each reference in float64, varied")
    ap.add_argument("--mixed", action="store_true",
                    help="the mixed load: last-digit cylinder stream beside timed float64 sphere evaluations")
    ap.add_argument("--big-bodies", type=int, default=0, metavar="N",
                    help="memory under N concurrent 30 MB POST /v1/fits bodies (announced, then chunked)")
    ap.add_argument("--repeat", type=int, default=3, help="repeats of --mixed / --big-bodies (the noise)")
    args = ap.parse_args()
    if args.mixed:
        run_mixed(args)
    elif args.big_bodies:
        run_big_bodies(args)
    else:
        run_throughput(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
