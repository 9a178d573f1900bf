"""The committed suites in datasets/: hashes, manifest, schema, reproducibility, references, rounding."""
from __future__ import annotations

import hashlib
import json
import re
from collections import defaultdict

import jsonschema
import numpy as np
import pytest
from mpmath import mp

from reference.fitting import sensitivity
from reference.datasets.dataset_file import DATASETS_DIR, points_sha256, read_manifest
from reference.fitting.fit import fit, prepare_points
from reference.datasets.generate import Design, canonical_at, cartesian_sensitivities, internal_from_canonical
from reference.geometry import CRITERIA, FEATURES, NDIM_FEATURES, get_feature
from reference.datasets.ndim import NdDesign
from reference.geometry.linear_models import EXACT
from reference.datasets.scanned import ScanDesign
from reference.datasets.contacts.suite import ContactDesign
from reference.fitting.minimax import CONTACT_CRITERIA
from reference.datasets.suites import SUITES, build_entry, suite_entries, write_suite

ROOT = DATASETS_DIR
MANIFEST = read_manifest(ROOT)
ROWS = MANIFEST["datasets"]
DECIMAL = re.compile(r"-?[0-9]+(\.[0-9]+)?([eE][-+]?[0-9]+)?")


def _doc(row):
    return json.loads((ROOT / row["file"]).read_text(encoding="ascii"))


def _flat(x):
    """A value as a flat list (a flat's directions are rows)."""
    if not isinstance(x, list):
        return [x]
    return [v for r in x for v in r] if x and isinstance(x[0], list) else list(x)


def _sample():
    """The smallest open dataset of every (feature, criterion) and of every difficulty, and one stress dataset."""
    best = {}
    for r in ROWS:
        if r["suite"] not in ("open", "stress"):
            continue
        key = (r["feature"], r["criterion"], r["difficulty"]) if r["suite"] == "open" else ("stress",)
        if key not in best or r["n_points"] < best[key]["n_points"]:
            best[key] = r
    picked = {}
    for key, r in best.items():
        # one per (feature, criterion), rotating the difficulty with the feature's position in the list
        fc = (r["feature"], r["criterion"]) if key != ("stress",) else key
        picked.setdefault(fc, []).append(r)
    out = []
    for i, (fc, rs) in enumerate(sorted(picked.items())):
        out.append(sorted(rs, key=lambda r: r["difficulty"])[i % len(rs)])
    return out


SAMPLE = _sample()
NIST_ROWS = [r for r in ROWS if r["suite"] == "nist"]
SAMPLE.append(min(NIST_ROWS, key=lambda r: r["n_points"]))
SCANNED_ROWS = [r for r in ROWS if r["suite"] == "scanned"]
if SCANNED_ROWS:
    # the smallest scan, by both criteria
    _small = min(SCANNED_ROWS, key=lambda r: r["n_points"])["n_points"]
    SAMPLE.extend(r for r in SCANNED_ROWS if r["n_points"] == _small)


def test_every_file_matches_its_hashes_and_its_manifest_row():
    listed = set()
    for row in ROWS:
        path = ROOT / row["file"]
        text = path.read_bytes()
        assert hashlib.sha256(text).hexdigest() == row["file_sha256"], row["id"]
        doc = json.loads(text)
        assert points_sha256(doc["points"]) == doc["points_sha256"] == row["points_sha256"], row["id"]
        for k in ("id", "suite", "feature", "criterion", "difficulty", "n_points"):
            assert doc[k] == row[k], (row["id"], k)
        assert len(doc["points"]) == doc["n_points"]
        listed.add(path.resolve())
    on_disk = {p.resolve() for p in ROOT.glob("*/*.json")}
    assert on_disk == listed, "files under datasets/ that the manifest does not list (or the reverse)"
    assert MANIFEST["count"] == len(ROWS) == len({r["id"] for r in ROWS})


def test_documents_and_manifest_follow_their_json_schemas():
    schema = json.loads((ROOT / "schema.json").read_text())
    mschema = json.loads((ROOT / "manifest.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(MANIFEST, mschema)
    validator = jsonschema.Draft202012Validator(schema)
    for row in ROWS:
        doc = _doc(row)
        pts = doc["points"]
        # the schema checks a few points; every coordinate is checked with the same pattern below
        errors = list(validator.iter_errors({**doc, "points": pts[:20]}))
        assert not errors, (row["id"], errors[0].message)
        assert all(DECIMAL.fullmatch(x) for p in pts for x in p), row["id"]


def test_every_registered_feature_and_criterion_has_thirty_open_datasets_over_three_levels():
    """Thirty or more for each (feature, criterion); twelve or more for the exact criteria of seed 002 and the n-D
    features."""
    count = defaultdict(lambda: defaultdict(int))
    for r in ROWS:
        if r["suite"] == "open":
            count[(r["feature"], r["criterion"])][r["difficulty"]] += 1
    for f in FEATURES:
        for c in CRITERIA[f]:
            levels = count[(f, c)]
            assert sum(levels.values()) >= (12 if (f, c) in EXACT or f in NDIM_FEATURES else 30), (f, c)
            assert set(levels) == {"lower", "average", "higher"}, (f, c)


def test_the_manifest_holds_exactly_what_the_suite_definitions_say():
    by_suite = defaultdict(list)
    for r in ROWS:
        by_suite[r["suite"]].append(r)
    assert set(by_suite) == set(SUITES), "every suite is committed"
    names = list(SUITES)
    for name in names:
        entries = suite_entries(name)
        assert {e.id for e in entries} == {r["id"] for r in by_suite[name]}, name
    # the design written in each file is the entry's design (or NIST source)
    entries = {e.id: e for name in names for e in suite_entries(name)}
    for r in ROWS:
        if r["id"] in entries:
            design = _doc(r)["design"]
            mine = entries[r["id"]].design.to_dict()
            assert {k: design[k] for k in mine} == mine, r["id"]
            if r["suite"] == "scanned":
                assert ScanDesign.from_dict(design) == entries[r["id"]].design.scan
            elif r["criterion"] in CONTACT_CRITERIA:
                assert ContactDesign.from_dict(design) == entries[r["id"]].design
            elif r["feature"] in NDIM_FEATURES:
                assert NdDesign.from_dict(design) == entries[r["id"]].design
            elif r["suite"] != "nist":
                assert Design.from_dict(design) == entries[r["id"]].design


@pytest.mark.parametrize("row", SAMPLE, ids=lambda r: r["id"])
def test_a_sample_regenerates_byte_identical(row):
    entry = next(e for e in suite_entries(row["suite"]) if e.id == row["id"])
    assert build_entry(entry) == (ROOT / row["file"]).read_text(encoding="ascii")


def test_the_command_line_regenerates_a_dataset_and_its_manifest_row(tmp_path):
    from typer.testing import CliRunner

    from service.cli import app

    row = SAMPLE[0]
    out = CliRunner().invoke(app, ["generate", "--suite", row["suite"], "--id", row["id"], "--out", str(tmp_path)])
    assert out.exit_code == 0, out.output
    assert (tmp_path / row["file"]).read_bytes() == (ROOT / row["file"]).read_bytes()
    assert json.loads((tmp_path / "manifest.json").read_text())["datasets"] == [row]


def test_a_suite_named_twice_on_the_command_line_is_generated_once(tmp_path):
    from typer.testing import CliRunner

    from service.cli import app

    row = SAMPLE[0]
    args = ["generate", "--suite", row["suite"], "--suite", row["suite"], "--id", row["id"], "--out", str(tmp_path)]
    out = CliRunner().invoke(app, args)
    assert out.exit_code == 0, out.output
    assert "1 datasets written" in out.output
    assert json.loads((tmp_path / "manifest.json").read_text())["datasets"] == [row]


def test_the_command_line_rejects_an_unknown_suite(tmp_path):
    from typer.testing import CliRunner

    from service.cli import app

    out = CliRunner().invoke(app, ["generate", "--suite", "nope", "--out", str(tmp_path)])
    assert out.exit_code == 2
    assert "unknown suite 'nope'; known suites: open, stress, scale" in out.output


def test_the_command_line_rejects_an_unknown_id_and_writes_nothing(tmp_path):
    from typer.testing import CliRunner

    from service.cli import app

    out = CliRunner().invoke(app, ["generate", "--suite", "open", "--id", "nosuch", "--out", str(tmp_path / "out")])
    assert out.exit_code == 2
    assert "no dataset 'nosuch' in the suite open" in out.output
    assert not (tmp_path / "out").exists()


def test_writing_one_dataset_keeps_the_other_manifest_rows(tmp_path):
    rows = [dict(r) for r in ROWS[:3]]
    (tmp_path / "manifest.json").write_text(json.dumps({"generator_version": "1", "count": 3, "datasets": rows}))
    target = SAMPLE[0]
    write_suite(target["suite"], tmp_path, only=[target["id"]])
    got = json.loads((tmp_path / "manifest.json").read_text())["datasets"]
    assert {r["id"] for r in got} == {r["id"] for r in rows} | {target["id"]}


def test_a_construction_refused_with_an_input_error_is_named_and_the_rest_is_written(tmp_path, monkeypatch):
    """A construction raising InputError costs its own dataset only: one sentence, the others and the manifest written."""
    from typer.testing import CliRunner

    from reference.datasets import contacts
    from reference.errors import InputError
    from service.cli import app

    ids = [f"line2d-minimum-zone-lower-00{i}" for i in (1, 2, 3)]
    by_id = {r["id"]: r for r in ROWS}
    # the failing dataset was generated before: its file and row must survive the failed attempt
    (tmp_path / "open").mkdir()
    (tmp_path / by_id[ids[0]]["file"]).write_bytes((DATASETS_DIR / by_id[ids[0]]["file"]).read_bytes())
    (tmp_path / "manifest.json").write_text(json.dumps({"generator_version": "1", "count": 1,
                                                        "datasets": [by_id[ids[0]]]}))
    real = contacts.CONSTRUCTIONS[("line2d", "minimum_zone")]
    calls = []

    def refuse_first(*args, **kw):
        calls.append(1)
        if len(calls) == 1:
            raise InputError("the drawn contacts are collinear")
        return real(*args, **kw)

    monkeypatch.setitem(contacts.CONSTRUCTIONS, ("line2d", "minimum_zone"), refuse_first)
    args = ["generate", "--suite", "open", "--out", str(tmp_path)] + [a for i in ids for a in ("--id", i)]
    out = CliRunner().invoke(app, args)
    assert out.exit_code == 1, out.output
    assert out.exception is None or isinstance(out.exception, SystemExit)
    assert "Traceback" not in out.output
    assert f"dataset {ids[0]}: the drawn contacts are collinear" in out.output
    assert "1 of 3 datasets were not generated" in out.output
    assert "2 datasets written" in out.output
    got = {r["id"]: r for r in json.loads((tmp_path / "manifest.json").read_text())["datasets"]}
    assert set(got) == set(ids)
    for i in ids:
        assert got[i] == by_id[i]
        assert (tmp_path / by_id[i]["file"]).read_bytes() == (DATASETS_DIR / by_id[i]["file"]).read_bytes()


@pytest.mark.parametrize("row", SAMPLE, ids=lambda r: r["id"])
def test_a_sample_of_references_refits_to_its_published_digits(row):
    """A refit at 40 digits agrees with every published value within the published bound."""
    doc = _doc(row)
    ref = doc["reference"]
    again = fit(doc["feature"], doc["points"], criterion=doc["criterion"], digits=40,
                dimension=ref.get("flat_dimension"),
                coordinates=doc.get("coordinates", "cartesian"))
    assert again.status == "certified"
    assert again.certified_digits >= ref["certified_digits"]
    for k, v in ref["parameters"].items():
        for a, b, ba, bb in zip(_flat(v), _flat(again.parameters[k]), _flat(ref["bounds"][k]), _flat(again.bounds[k])):
            assert abs(mp.mpf(a) - mp.mpf(b)) <= mp.mpf(ba) + mp.mpf(bb), (row["id"], k)


def _budget(doc):
    """(worst, typical) first-order effect of rounding the coordinates by half a unit (seed 000 §2.2)."""
    feat = get_feature(doc["feature"], doc["criterion"])
    _, c0, centred, X = prepare_points(doc["points"], feat.dim, centre=getattr(feat, "centred", True))
    with mp.workdps(50):
        c0m = [mp.mpf(str(c)) for c in c0]
        pub = {k: ([mp.mpf(x) for x in v] if isinstance(v, list) else mp.mpf(v)) for k, v in doc["reference"]["parameters"].items()}
        pub = canonical_at(doc["feature"], pub, c0m)
        local = {k: ([a - b for a, b in zip(v, c0m)] if k in feat.position_entries else v) for k, v in pub.items()}
        q, chart = internal_from_canonical(feat, local)
    S = cartesian_sensitivities(feat, np.array([float(x) for x in q]), chart, X)
    G = sensitivity.canonical_jacobian(feat, q, chart)
    Sc = np.einsum("cp,npd->ncd", G, S)
    half = 0.5 * 10.0 ** -doc["design"]["decimals"]
    return half * np.abs(Sc).sum(axis=(0, 2)), half * np.sqrt((Sc**2).sum(axis=(0, 2)) / 3)


def test_rounding_explains_how_far_each_reference_is_from_its_construction():
    """For every generated dataset: |reference − truth| ≤ u·‖S‖₁ (+ bounds), and typically about u·‖S‖₂/√3."""
    ratios = defaultdict(list)
    for row in ROWS:
        if row["suite"] not in ("open", "stress") or row["n_points"] > 200:
            continue
        if row["criterion"] in CONTACT_CRITERIA:
            continue    # built around the exact optimum of the rounded points (tests/reference/test_minimax_suite.py)
        if (row["feature"], row["criterion"]) in EXACT:
            continue        # no null-space construction: test_exact_datasets_are_the_exact_minimisers_of_their_points
        if row["feature"] in NDIM_FEATURES:
            continue        # n-D: tests/reference/test_ndim_datasets.py
        doc = _doc(row)
        worst, typical = _budget(doc)
        ref = doc["reference"]
        true = doc["design"]["true_parameters"]
        i = 0
        for k, v in ref["parameters"].items():
            tk = [mp.mpf(x) for x in _flat(true[k])]
            if k in ("direction", "normal", "axis") and mp.fsum(mp.mpf(a) * t for a, t in zip(v, tk)) < 0:
                tk = [-t for t in tk]     # a free sign on a tie of the largest components
            if k == "axes":               # an ellipsoid's rows, each sign free
                tk = [x for r in range(3) for x in
                      ([-t for t in tk[3 * r : 3 * r + 3]]
                       if mp.fsum(mp.mpf(a) * t for a, t in zip(v[3 * r : 3 * r + 3], tk[3 * r : 3 * r + 3])) < 0
                       else tk[3 * r : 3 * r + 3])]
            for a, t, b in zip(_flat(v), tk, _flat(ref["bounds"][k])):
                err = abs(mp.mpf(a) - mp.mpf(t))
                assert err <= 1.05 * worst[i] + 2 * mp.mpf(b) + mp.mpf("1e-35"), (row["id"], k, err, worst[i])
                if typical[i] > 0:
                    ratios[(row["feature"], row["criterion"])].append(float(err) / typical[i])
                i += 1
    for key, rs in ratios.items():
        # not far less either: the difference is the rounding's doing, of about its typical size
        assert 0.2 < np.median(rs) < 3, (key, np.median(rs))


def test_nist_datasets_name_the_shipped_pair_files_by_their_hashes():
    from reference.datasets.suites import NIST_DIR

    assert len(NIST_ROWS) == 37
    for row in NIST_ROWS:
        design = _doc(row)["design"]
        for kind in ("ds", "fit"):
            data = (NIST_DIR / design[f"{kind}_file"]).read_bytes()
            assert hashlib.sha256(data).hexdigest() == design[f"{kind}_sha256"], (row["id"], kind)


def test_nist_datasets_keep_nist_values_and_agree_with_them():
    """The nist suite: NIST's .fit lines kept, our re-certified reference agreeing to ≥ 15 digits on each line."""
    from reference.formats.nist import compare, fit_to_canonical

    for row in NIST_ROWS:
        doc = _doc(row)
        nist = doc["nist"]
        assert doc["reference"]["status"] == "certified"
        fixed = doc["design"].get("dropped_column")
        col = "xyz".index(fixed["axis"]) if fixed else None
        agreement = compare(doc["feature"], doc["reference"]["parameters"], nist["fit_lines"],
                            fixed_column=col, fixed_value=fixed["value"] if fixed else None)
        assert len(agreement) == len(nist["agreement"]) == len(nist["fit_lines"])
        for a, kept in zip(agreement, nist["agreement"]):
            assert a.nist == kept["nist"]
            assert a.digits >= 15, (row["id"], a.name, a.digits)
        params, _ = fit_to_canonical(doc["feature"], nist["fit_lines"])
        with mp.workdps(40):
            for k, v in params.items():
                for x, y in zip(_flat(v), _flat(nist["parameters"][k])):
                    assert abs(x - mp.mpf(y)) <= mp.mpf("1e-20") * max(abs(x), 1), (row["id"], k)


#: the BLAS settings a regeneration must not notice: OpenBLAS's kernel for another CPU
#: generation (Prescott: SSE3 only) and two thread counts
BLAS_SETTINGS = [{}, {"OPENBLAS_CORETYPE": "Prescott"}, {"OPENBLAS_NUM_THREADS": "2"}]
#: plane-higher-003's covariance holds 4.328704009e-12, which float64 GEMM printed as 4.328705e-12
#: with the kernel chosen on some machines; a scan and a NIST pair cover the other two generators
BLAS_SAMPLE = ["plane-higher-003", "cylinder-higher-001",
               min(SCANNED_ROWS, key=lambda r: r["n_points"])["id"], min(NIST_ROWS, key=lambda r: r["n_points"])["id"]]


@pytest.mark.slow
@pytest.mark.parametrize("blas", BLAS_SETTINGS, ids=lambda b: ",".join(f"{k}={v}" for k, v in b.items()) or "default")
def test_regeneration_does_not_depend_on_the_blas(tmp_path, blas):
    import os
    import subprocess
    import sys

    rows = {r["id"]: r for r in ROWS}
    env = {k: v for k, v in os.environ.items() if not k.startswith("OPENBLAS_")}
    env.update({"OPENBLAS_NUM_THREADS": "1", **blas})
    args = [sys.executable, "-m", "service.cli", "generate", "--out", str(tmp_path)]
    for id_ in BLAS_SAMPLE:
        args += ["--suite", rows[id_]["suite"], "--id", id_]
    done = subprocess.run(args, env=env, cwd=ROOT.parent, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    for id_ in BLAS_SAMPLE:
        f = rows[id_]["file"]
        assert (tmp_path / f).read_bytes() == (ROOT / f).read_bytes(), (id_, blas)


EXACT_ROWS = [r for r in ROWS if (r["feature"], r["criterion"]) in EXACT]


def test_exact_datasets_are_the_exact_minimisers_of_their_points():
    """The exact criteria's datasets: the reference is the exact fit of the published points, digit for digit,
    and the truth that of the unrounded construction, which rounding moves by about the rounding's own size."""
    assert {(r["feature"], r["criterion"]) for r in EXACT_ROWS} == set(EXACT)
    for row in EXACT_ROWS:
        doc = _doc(row)
        again = fit(doc["feature"], doc["points"], criterion=doc["criterion"])
        assert again.parameters == doc["reference"]["parameters"], row["id"]
        assert again.bounds == doc["reference"]["bounds"], row["id"]
        assert doc["reference"]["status"] == "certified" and doc["reference"]["certified_digits"] >= 28
        half = mp.mpf(5) * mp.mpf(10) ** -(doc["design"]["decimals"] + 1)
        for k, v in doc["reference"]["parameters"].items():
            for a, t in zip(_flat(v), _flat(doc["design"]["true_parameters"][k])):
                # rounding by ±half moves the exact minimiser by the rounding times the problem's conditioning
                # (measured: up to 37 halves for circles and spheres, 5.2e3 for a nearly flat paraboloid's
                # coefficients 700 mm from the origin); far more would mean another minimiser
                assert abs(mp.mpf(a) - mp.mpf(t)) <= 1e6 * half * max(1, abs(mp.mpf(t))), (row["id"], k)


def test_height_datasets_are_graphs():
    for row in EXACT_ROWS:
        if row["criterion"] != "height" or row["feature"] == "paraboloid":
            continue
        p = _doc(row)["reference"]["parameters"]
        d = [mp.mpf(x) for x in p["direction" if row["feature"] == "line2d" else "normal"]]
        # a line's slope |d_y/d_x| ≤ 1 (x or 45°), a plane's normal within 55° of z
        assert (abs(d[0]) >= abs(d[1]) * (1 - 1e-3) if row["feature"] == "line2d"
                else abs(d[2]) >= 0.57 * mp.sqrt(sum(x * x for x in d))), row["id"]
