"""``fitref submit`` and ``fitref test-run`` against a real server started here."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from decimal import Decimal, localcontext

import pytest

from .test_persistence import Server, _free_port

CLI = [sys.executable, "-m", "service.cli"]


@pytest.fixture(scope="module")
def server(tmp_path_factory, suite_dir):
    tmp = tmp_path_factory.mktemp("client")
    env = {k: v for k, v in os.environ.items() if not k.startswith("FITREF_")}
    env.update(FITREF_DATA_DIR=str(tmp / "data"), FITREF_DATASETS_DIR=str(suite_dir), FITREF_SECRET_KEY="k")
    srv = Server(env).start()
    yield srv
    srv.stop()


def run(args, env=None, cwd=None):
    return subprocess.run(CLI + args, capture_output=True, text=True, env=env, cwd=cwd, timeout=600)


def _client_env(server, **extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith("FITREF_")}
    env["FITREF_SERVER"] = server.url
    env.update(extra)
    return env


def _results(tmp_path, suite_docs):
    """(name, dataset doc, result file, MPE flags): exact, off by a little, a diameter, a NIST .fit file."""
    sphere = next(d for d in suite_docs if d["feature"] == "sphere")
    circle = next(d for d in suite_docs if d["feature"] == "circle2d")
    p = sphere["reference"]["parameters"]
    out = []

    def write(name, text):
        f = tmp_path / name
        f.write_text(text)
        return str(f)

    # numbers as JSON numbers, written with the digits they have (not strings)
    exact = '{"feature": "sphere", "parameters": {"center": [%s], "radius": %s}}' % (", ".join(p["center"]), p["radius"])
    out.append(("exact", sphere, write("exact.json", exact), ["--mpe-length", "0.001"]))
    with localcontext() as ctx:
        ctx.prec = 100
        off = {"center": [str(Decimal(x) + Decimal("0.002")) for x in p["center"]], "radius": p["radius"]}
        dia = {"center": p["center"], "diameter": str(2 * Decimal(p["radius"]))}
        fit = "\n".join([*p["center"], str(2 * Decimal(p["radius"]))]) + "\n"
    out.append(("off", sphere, write("off.json", json.dumps({"parameters": off})), ["--mpe-length", "0.001"]))
    out.append(("diameter", sphere, write("dia.json", json.dumps({"parameters": dia})), []))
    out.append(("nist-fit", sphere, write("r.fit", fit), ["--mpe-length", "0.01", "--mpe-angle", "1e-6"]))
    q = circle["reference"]["parameters"]
    out.append(("circle", circle, write("c.json", json.dumps({"parameters": {"center": q["center"], "radius": "1"}})),
                ["--mpe-length", "0.5"]))
    return out


def test_submit_prints_what_compare_prints(server, suite_docs, suite_dir, tmp_path):
    env = _client_env(server)
    codes = set()
    for name, doc, result, mpe in _results(tmp_path, suite_docs):
        for fmt in ([], ["--json"]):
            offline = run(["compare", str(suite_dir / f"{doc['id']}.json"), result, *mpe, *fmt])
            online = run(["submit", doc["id"], result, *mpe, *fmt], env=env)
            assert offline.returncode in (0, 1), offline.stderr
            assert (online.stdout, online.returncode) == (offline.stdout, offline.returncode), name
            assert f"stored as {server.url}/evaluations/ev_" in online.stderr
            codes.add(offline.returncode)
    assert codes == {0, 1}  # conformance and non-conformance both seen


def test_submit_bad_input_is_one_sentence(server, suite_docs, suite_dir, tmp_path):
    env = _client_env(server)
    doc = next(d for d in suite_docs if d["feature"] == "sphere")
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps({"feature": "cylinder", "parameters": {"center": [0, 0, 0], "radius": 1}}))
    offline = run(["compare", str(suite_dir / f"{doc['id']}.json"), str(wrong)])
    online = run(["submit", doc["id"], str(wrong)], env=env)
    assert online.returncode == offline.returncode == 2
    assert online.stderr == offline.stderr and online.stdout == ""
    r = run(["submit", "nosuch-001", str(wrong)], env=env)
    assert r.returncode == 2 and r.stderr.startswith("fitref: ") and "nosuch-001" in r.stderr
    assert r.stderr.count("\n") == 1
    dead = f"http://127.0.0.1:{_free_port()}"
    r = run(["submit", doc["id"], str(wrong), "--server", dead], env=env)
    assert r.returncode == 2 and f"cannot reach the fitref server at {dead}" in r.stderr and "Traceback" not in r.stderr
    r = run(["test-run", "show", "run_x"], env=env)
    assert r.returncode == 2 and "--api-key" in r.stderr and "FITREF_API_KEY" in r.stderr


def test_a_blind_run_driven_end_to_end(server, tmp_path):
    from reference.fitting.fit import fit

    key = run(["participants", "add", "lab-e2e"], env=server.env).stdout.strip()
    env = _client_env(server, FITREF_API_KEY=key)
    points_dir = tmp_path / "points"
    r = run(["test-run", "order", "--feature", "sphere", "--feature", "circle2d", "--per-feature", "1",
             "--difficulty", "lower", "--mpe-length", "0.01", "--out", str(points_dir)], env=env)
    assert r.returncode == 0, r.stderr
    run_id = r.stdout.strip()
    assert run_id.startswith("run_") and "2 blind datasets" in r.stderr
    shown = run(["test-run", "show", run_id, "--api-key", key], env=_client_env(server))
    assert shown.returncode == 0, shown.stderr
    view = json.loads(shown.stdout)
    assert view["id"] == run_id and view == json.loads((points_dir / "run.json").read_text())
    results = []
    for d in view["datasets"]:
        csv = points_dir / f"{d['id']}.csv"
        import hashlib

        assert hashlib.sha256(csv.read_bytes()).hexdigest() == d["points_sha256"]
        rows = [line.split(",") for line in csv.read_text().splitlines()]
        results.append({"dataset_id": d["id"], "parameters": fit(d["feature"], rows).parameters})
    (tmp_path / "results.json").write_text(json.dumps(results))
    r = run(["test-run", "certificate", run_id, "--out", str(tmp_path / "c.pdf")], env=env)
    assert r.returncode == 2 and "no results yet" in r.stderr
    r = run(["test-run", "submit", run_id, str(tmp_path / "results.json"), "--software", "MyFit",
             "--software-version", "2.1"], env=env)
    assert r.returncode == 0, r.stderr
    assert "verdict: conformance" in r.stdout and f"/v1/test-runs/{run_id}/certificate" in r.stdout
    again = run(["test-run", "submit", run_id, str(tmp_path / "results.json"), "--software", "MyFit"], env=env)
    assert again.returncode == 2 and again.stderr.count("\n") == 1
    r = run(["test-run", "certificate", run_id, "--out", str(tmp_path / "c.pdf")], env=env)
    assert r.returncode == 0 and (tmp_path / "c.pdf").read_bytes().startswith(b"%PDF")
    r = run(["test-run", "certificate", run_id, "--format", "html", "--out", str(tmp_path / "c.html")], env=env)
    assert r.returncode == 0 and "MyFit 2.1" in (tmp_path / "c.html").read_text()
