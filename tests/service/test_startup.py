"""Several processes starting at once on a fresh data directory agree on one secret and one signing key.

Issue 12 saw 3 of 30 trials of 4 processes seed blind data from different secrets (the key file was written to a
temporary name and renamed over, so a late process replaced what an early one had already read).
"""
from __future__ import annotations

import json
import os
import socket
import stat
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

RACE = """
import sys, time
from pathlib import Path
from service.config import Settings
from service.db import secret_key, secret_fingerprint
from service.signing import signing_key
start = float(sys.argv[2])
while time.time() < start:
    pass
s = Settings(data_dir=Path(sys.argv[1]))
print(secret_fingerprint(secret_key(s)), signing_key(s.data_dir).key_id)
"""


def _env(**kw):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.update({k: str(v) for k, v in kw.items()})
    return env


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


@pytest.mark.slow
def test_processes_creating_the_secrets_at_the_same_instant_agree(tmp_path):
    for trial in range(4):
        data = tmp_path / f"data{trial}"
        start = time.time() + 2.0
        procs = [subprocess.Popen([sys.executable, "-c", RACE, str(data), repr(start)], env=_env(), cwd=ROOT,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(6)]
        outs = [p.communicate(timeout=60) for p in procs]
        assert all(p.returncode == 0 for p in procs), [e for _, e in outs]
        answers = {o.strip() for o, _ in outs}
        assert len(answers) == 1, answers
        assert _mode(data / "secret_key") == 0o600 and _mode(data / "signing_key.pem") == 0o600
        assert not [p.name for p in data.rglob("*.tmp")]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _get(url, timeout=5):
    with urllib.request.urlopen(url, timeout=timeout) as r:
        return json.loads(r.read())


def _post(url, body, key):
    req = urllib.request.Request(url, data=json.dumps(body).encode(), method="POST",
                                 headers={"content-type": "application/json", "x-api-key": key})
    with urllib.request.urlopen(req, timeout=120) as r:
        return json.loads(r.read())


@pytest.mark.slow
def test_four_serve_processes_started_at_once_agree_on_one_secret_and_one_key(tmp_path, suite_dir):
    from reference.fitting.fit import fit

    data = tmp_path / "data"
    env = _env(FITREF_DATA_DIR=data, FITREF_DATASETS_DIR=suite_dir, FITREF_RUN_MAX_POINTS=60, FITREF_FIT_TIMEOUT_S=60)
    ports = [_free_port() for _ in range(4)]
    logs = [open(tmp_path / f"serve{i}.log", "w+") for i in range(4)]
    procs = [subprocess.Popen([sys.executable, "-m", "service.cli", "serve", "--port", str(p)], env=env, cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=log) for p, log in zip(ports, logs)]
    try:
        deadline = time.time() + 120
        for p, proc in zip(ports, procs):
            while True:
                assert proc.poll() is None, Path(logs[ports.index(p)].name).read_text()
                try:
                    _get(f"http://127.0.0.1:{p}/v1/health", timeout=2)
                    break
                except OSError:
                    assert time.time() < deadline, "a server did not start"
                    time.sleep(0.3)
        lines = [next(l for l in Path(log.name).read_text().splitlines() if "seeded from secret" in l) for log in logs]
        assert len(set(lines)) == 1, lines
        listings = [_get(f"http://127.0.0.1:{p}/v1/keys") for p in ports]
        assert all(k == listings[0] for k in listings) and listings[0]["count"] == 1
        key_id = listings[0]["data"][0]["key_id"]
        assert key_id in lines[0] and listings[0]["data"][0]["current"]
        for name in ("secret_key", "signing_key.pem", "fitref.db"):
            assert _mode(data / name) == 0o600, name
        assert not [p.name for p in data.rglob("*.tmp")]
        # a run ordered on one server, its certificate read from another and verified against a third
        add = subprocess.run([sys.executable, "-m", "service.cli", "participants", "add", "lab"], env=env, cwd=ROOT,
                             capture_output=True, text=True, timeout=60)
        assert add.returncode == 0, add.stderr
        api_key = add.stdout.strip().splitlines()[-1]
        run = _post(f"http://127.0.0.1:{ports[0]}/v1/test-runs",
                    {"features": ["sphere"], "datasets_per_feature": 1, "difficulty": "lower"}, api_key)
        d = run["datasets"][0]
        _post(f"http://127.0.0.1:{ports[1]}/v1/test-runs/{run['id']}/results",
              {"software": {"name": "lab-fit", "version": "1"},
               "results": [{"dataset_id": d["id"], "parameters": fit("sphere", d["points"]).parameters}]}, api_key)
        cert = tmp_path / "cert.json"
        with urllib.request.urlopen(f"http://127.0.0.1:{ports[2]}/v1/test-runs/{run['id']}/certificate?format=json",
                                    timeout=10) as r:
            cert.write_bytes(r.read())
        assert json.loads(cert.read_text())["signature"]["key_id"] == key_id
        ok = subprocess.run([sys.executable, "-m", "service.cli", "verify", str(cert), "--server",
                             f"http://127.0.0.1:{ports[3]}"], env=env, cwd=ROOT, capture_output=True, text=True,
                            timeout=60)
        assert ok.returncode == 0, ok.stderr
        audit = subprocess.run([sys.executable, "-m", "service.cli", "audit"], env=env, cwd=ROOT, capture_output=True,
                               text=True, timeout=60)
        assert audit.returncode == 0, audit.stderr
        bad = subprocess.run([sys.executable, "-m", "service.cli", "verify", str(cert), "--server",
                              "http://127.0.0.1:9"], env=env, cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert bad.returncode == 2 and "cannot read the public keys" in bad.stderr
    finally:
        for proc in procs:
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                proc.kill()
        for log in logs:
            log.close()
