"""The distribution carries its suite: a wheel installed non-editable serves every committed dataset.

The wheel is built from a copy of the working tree, installed with ``pip install --no-deps`` into a
fresh venv whose only other path entry is this interpreter's site-packages directory (its
dependencies, not its editable ``fitref``: a plain path line in a ``.pth`` file does not run the
``.pth`` files of that directory, so the checkout's finder is never installed). Everything runs
with the working directory outside the repository, so the checkout cannot be imported by accident.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import time
import tomllib
import urllib.request
from pathlib import Path

import pytest
from setuptools import find_packages

from .service.test_persistence import _free_port

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_is_listed_in_pyproject():
    """pyproject.toml lists its packages by hand (a mapped data directory rules out packages.find)."""
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = set(find_packages(str(ROOT), include=["reference*", "service*"]))
    assert found - listed == set(), "packages missing from pyproject.toml's [tool.setuptools] packages"
    assert listed - found == {"reference._datasets", "service._docs"}


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv python, venv bin dir, work dir outside the repository) with the freshly built wheel installed."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".git", ".venv", "build", "*.egg-info", "__pycache__",
                                                             ".pytest_cache", "NOTES-*.md"))
    dist = tmp / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(src)],
                   check=True, cwd=tmp, capture_output=True)
    (wheel,) = dist.glob("fitref-*.whl")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             check=True, capture_output=True, text=True).stdout.strip()
    # the dependencies from this interpreter, as a bare path entry (its .pth files, the editable finder among
    # them, are not processed)
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    Path(purelib, "zz_test_dependencies.pth").write_text("".join(f"{d}\n" for d in sorted(deps)))
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q", str(wheel)],
                   check=True, capture_output=True, cwd=tmp)
    work = tmp / "work"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith("FITREF_") and k != "PYTHONPATH"}
    env.update(FITREF_DATA_DIR=str(tmp / "data"), FITREF_SECRET_KEY="k", PATH=f"{venv / 'bin'}:{env.get('PATH', '')}")
    return py, venv / "bin", work, env, Path(purelib)


@pytest.mark.slow
def test_installed_package_is_the_wheel_and_carries_the_suite(installed):
    py, _, work, env, purelib = installed
    out = subprocess.run(
        [str(py), "-c", "import json, reference, service; from reference.datasets.dataset_file import DATASETS_DIR, read_manifest;"
                        "print(json.dumps([reference.__file__, service.__file__, str(DATASETS_DIR),"
                        " read_manifest()['count']]))"],
        check=True, capture_output=True, text=True, cwd=work, env=env).stdout
    ref_file, svc_file, datasets_dir, count = json.loads(out)
    for f in (ref_file, svc_file, datasets_dir):
        assert Path(f).is_relative_to(purelib), f"{f} is not from the installed wheel"
    assert count == json.loads((ROOT / "datasets" / "manifest.json").read_text())["count"]
    committed = sorted(p.relative_to(ROOT / "datasets") for p in (ROOT / "datasets").rglob("*") if p.is_file())
    shipped = sorted(p.relative_to(datasets_dir) for p in Path(datasets_dir).rglob("*") if p.is_file())
    assert shipped == committed


@pytest.mark.slow
def test_installed_generate_reproduces_a_committed_file(installed):
    py, bindir, work, env, purelib = installed
    manifest = json.loads((ROOT / "datasets" / "manifest.json").read_text())
    entry = next(e for e in manifest["datasets"] if e["suite"] == "open" and e["n_points"] <= 60)
    out = work / "gen"
    # no --suite: every suite is read, the nist one from the pairs the package ships when the checkout has them
    suite = [] if (ROOT / "datasets" / "nist-pairs").is_dir() else ["--suite", "open"]
    r = subprocess.run([str(bindir / "fitref"), "generate", *suite, "--id", entry["id"], "--out", str(out)],
                       capture_output=True, text=True, cwd=work, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    made = out / entry["file"]
    assert made.read_bytes() == (ROOT / "datasets" / entry["file"]).read_bytes()
    assert not (purelib / "shared").exists() and not (work.parent / "shared").exists()
    # without --out it would write into the installed package: refused, with the way out
    r = subprocess.run([str(bindir / "fitref"), "generate", "--suite", "open", "--id", entry["id"]],
                       capture_output=True, text=True, cwd=work, env=env, timeout=300)
    assert r.returncode == 2 and "give --out DIR" in r.stderr and r.stderr.count("\n") == 1


@pytest.mark.slow
def test_installed_serve_lists_every_dataset(installed):
    py, bindir, work, env, purelib = installed
    port = _free_port()
    proc = subprocess.Popen([str(bindir / "fitref"), "serve", "--port", str(port)], cwd=work, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        url = f"http://127.0.0.1:{port}"
        for _ in range(1200):
            try:
                urllib.request.urlopen(f"{url}/v1/health", timeout=1)
                break
            except OSError:
                if proc.poll() is not None:
                    pytest.fail(f"fitref serve from the wheel exited: {proc.stderr.read()}")
                time.sleep(0.1)
        else:
            pytest.fail("fitref serve from the wheel did not answer")
        listed = []
        while True:
            page = json.load(urllib.request.urlopen(f"{url}/v1/datasets?limit=1000&offset={len(listed)}", timeout=30))
            listed += [d["id"] for d in page["data"]]
            if len(listed) >= page["count"] or not page["data"]:
                break
        manifest = json.loads((ROOT / "datasets" / "manifest.json").read_text())
        assert sorted(listed) == sorted(e["id"] for e in manifest["datasets"])
        docs = urllib.request.urlopen(f"{url}/docs", timeout=10).read().decode()
        assert "/static/api-docs/swagger-ui-bundle.js" in docs
        assert urllib.request.urlopen(f"{url}/static/api-docs/swagger-ui-bundle.js", timeout=10).status == 200
        conventions = urllib.request.urlopen(f"{url}/conventions", timeout=10).read().decode()
        assert 'id="accepted-alternative-forms"' in conventions
    finally:
        proc.terminate()
        proc.wait(20)
