"""``fitref compare``: table, JSON document, exit statuses, one-sentence errors (issue 4, item 5)."""
from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from reference.datasets.dataset_file import points_sha256, write_document
from reference.fitting.fit import fit
from service.cli import app

from ..reference.compare_cases import sphere_points

runner = CliRunner()


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    pts = sphere_points([100, 200, 300], 10, n=20, seed=1)
    res = fit("sphere", pts, digits=30)
    doc = {"id": "test-sphere-1", "feature": "sphere", "criterion": "orthogonal", "units": "mm",
           "difficulty": "lower", "points": pts, "points_sha256": points_sha256(pts),
           "reference": res.to_dict(), "design": {"seed": 1}}
    path = tmp_path_factory.mktemp("ds") / "test-sphere-1.json"
    write_document(doc, path)
    return path, res


def _result(tmp_path, params, name="result.json", **extra):
    p = tmp_path / name
    p.write_text(json.dumps({"feature": "sphere", "parameters": params, **extra}))
    return str(p)


def _float_params(res):
    return {"center": [float(x) for x in res.parameters["center"]], "radius": float(res.parameters["radius"])}


def test_json_document_has_the_issue_shape_and_exit_0(dataset, tmp_path):
    path, res = dataset
    out = runner.invoke(app, ["compare", str(path), _result(tmp_path, _float_params(res)),
                              "--mpe-length", "1e-9", "--json"])
    assert out.exit_code == 0, out.output
    doc = json.loads(out.stdout)
    assert doc["dataset_id"] == "test-sphere-1" and doc["feature"] == "sphere"
    assert set(doc["measures"]) == {"separation", "radius_difference"}
    sep = doc["measures"]["separation"]
    for key in ("value", "uncertainty", "bound", "unit", "mpe", "verdict"):
        assert key in sep
    assert sep["unit"] == "mm" and sep["mpe"] == "1e-9"
    assert sep["verdict"] == "conformance" and doc["verdict"] == "conformance"
    assert len(doc["digits"]["center"]) == 3 and float(doc["digits"]["radius"]) > 14
    assert float(doc["objective_excess"]) < 1e-12
    assert doc["warnings"] == []


def test_table_and_no_mpe_exit_0(dataset, tmp_path):
    path, res = dataset
    out = runner.invoke(app, ["compare", str(path), _result(tmp_path, res.parameters)])
    assert out.exit_code == 0, out.output
    assert "separation" in out.stdout and "radius_difference" in out.stdout
    assert "verdict: not assessed (no MPE given)" in out.stdout
    assert "digits of agreement: center" in out.stdout


def test_non_conformance_exits_1(dataset, tmp_path):
    path, res = dataset
    p = dict(_float_params(res), radius=_float_params(res)["radius"] + 0.01)
    out = runner.invoke(app, ["compare", str(path), _result(tmp_path, p), "--mpe-length", "0.001", "--json"])
    assert out.exit_code == 1
    doc = json.loads(out.stdout)
    assert doc["measures"]["radius_difference"]["verdict"] == "non-conformance"
    assert doc["verdict"] == "non-conformance"


def test_undecided_exits_1(dataset, tmp_path):
    path, res = dataset
    # radius written as a string with 2 decimals: ±0.005 quantization against an MPE of 0.004
    p = dict(_float_params(res), radius=f"{_float_params(res)['radius']:.2f}")
    out = runner.invoke(app, ["compare", str(path), _result(tmp_path, p), "--mpe-length", "0.004"])
    assert out.exit_code == 1
    assert "undecided" in out.stdout
    assert "warning: the length MPE 0.004 is not larger than the expanded uncertainty" in out.stdout
    assert ("why: the radius difference is undecided because its expanded uncertainty U = 5.8e-3 is not below the "
            "MPE 0.004, so no value could show conformance; U comes mostly from the quantization of "
            "parameters.radius: parameters.radius counts at its written digits") in out.stdout


def test_json_numbers_are_doubles_and_strings_count_at_their_digits(dataset, tmp_path):
    """A JSON number is the double it denotes: 10.000000 is 10 ± 2⁻⁵⁰·… (half an ulp), the string "10.000000"
    is ±5e-7; ``--numbers binary64`` reads the string as the double too, ``--numbers decimal`` the number at its
    digits."""
    path, res = dataset
    c = res.parameters["center"]
    centre = ", ".join(x[:12] for x in c)
    p = tmp_path / "r.json"

    def bound(radius, *flags):
        p.write_text('{"feature": "sphere", "parameters": {"center": [%s], "radius": %s}}' % (centre, radius))
        out = runner.invoke(app, ["compare", str(path), str(p), "--json", *flags])
        assert out.exit_code == 0, out.output
        return float(json.loads(out.stdout)["measures"]["radius_difference"]["bound_quantization"])

    # ulp(10.0)/2 = 2⁻⁵⁰ ≈ 8.9e-16, rounded up at two digits
    assert 8.8e-16 <= bound("10.000000") <= 9.0e-16
    assert 5e-7 <= bound('"10.000000"') <= 5.1e-7                       # ½·10⁻⁶
    assert 8.8e-16 <= bound('"10.000000"', "--numbers", "binary64") <= 9.0e-16
    assert 5e-7 <= bound("10.000000", "--numbers", "decimal") <= 5.1e-7
    # more digits than a double holds: not a double's repr, counted at its written digits
    assert 5e-20 <= bound("10.0000000000000000000") <= 5.1e-20


def test_an_unknown_numbers_rule_is_refused(dataset, tmp_path):
    path, res = dataset
    out = runner.invoke(app, ["compare", str(path), _result(tmp_path, _float_params(res)), "--numbers", "float"])
    assert out.exit_code == 2
    assert out.stderr.strip() == ('fitref: unknown numbers rule \'float\'; give "binary64" (every number, strings '
                                  'too, is the double it denotes) or "decimal" (every number counts at its written '
                                  'digits)')


@pytest.mark.parametrize("args, message", [
    (["{tmp}/no-such-dataset.json", "x.json"], "fitref: no dataset file at '{tmp}/no-such-dataset.json'"),
    (["{ds}", "{tmp}/missing.json"], "fitref: no result file at '{tmp}/missing.json'"),
    (["{ds}", "{bad}"], "fitref: the result file '{bad}' is not valid JSON (line 1)"),
    (["{ds}", "{zero}"], "fitref: 'center' of a sphere in the result needs 3 coordinates, got 2"),
    (["{ds}", "{ok}", "--mpe-length", "-1"], "fitref: the length MPE must be positive, got -1"),
])
def test_bad_input_is_one_sentence_on_stderr_and_exit_2(dataset, tmp_path, args, message):
    path, res = dataset
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    names = {"ds": str(path), "tmp": str(tmp_path), "bad": str(bad),
             "zero": _result(tmp_path, {"center": [1, 2], "radius": 3}, "zero.json"),
             "ok": _result(tmp_path, res.parameters, "ok.json")}
    out = runner.invoke(app, ["compare"] + [a.format(**names) for a in args])
    assert out.exit_code == 2
    assert out.stdout == ""
    assert out.stderr.strip() == message.format(**names)
    assert "Traceback" not in out.stderr


def _exact_dataset(tmp_path, feature, criterion, pts):
    res = fit(feature, pts, criterion=criterion)
    doc = {"id": f"test-{feature}-{criterion}", "feature": feature, "criterion": criterion, "units": "mm",
           "difficulty": "lower", "points": pts, "points_sha256": points_sha256(pts),
           "reference": res.to_dict(), "design": {"seed": 1}}
    path = tmp_path / f"{doc['id']}.json"
    write_document(doc, path)
    return path, res


def test_an_exact_criterion_and_the_paraboloid_are_scored_with_their_own_objective(tmp_path):
    pts = sphere_points([100, 200, 300], 10, n=20, seed=1)
    path, res = _exact_dataset(tmp_path, "sphere", "squared_lengths", pts)
    out = runner.invoke(app, ["compare", str(path), _result(tmp_path, _float_params(res))])
    assert out.exit_code == 0, out.output
    assert "squared_lengths criterion" in out.output and "E = Σ (|X − C|² − r²)²" in out.output
    grid = [[f"{x}", f"{y}", f"{0.01 * x * x - 0.02 * x * y + 0.5 * y + 3 + 0.001 * ((x * 7 + y * 3) % 5):.4f}"]
            for x in range(-3, 4) for y in range(-2, 3)]
    path, res = _exact_dataset(tmp_path, "paraboloid", "height", grid)
    p = tmp_path / "parab.json"
    p.write_text(json.dumps({"feature": "paraboloid",
                             "parameters": {"coefficients": [float(c) for c in res.parameters["coefficients"]]}}))
    out = runner.invoke(app, ["compare", str(path), str(p), "--json", "--mpe-length", "1e-9"])
    assert out.exit_code == 0, out.output
    doc = json.loads(out.output)
    assert doc["criterion"] == "height" and list(doc["measures"]) == ["separation"]
    assert doc["measures"]["separation"]["verdict"] == "conformance"
    assert len(doc["digits"]["coefficients"]) == 6


def test_the_table_names_the_quadratic_form_objective(tmp_path):
    """An ellipse fitted by its quadratic form: the objective excess says which E it is, not Σd²."""
    from reference.datasets.dataset_file import DATASETS_DIR, read_document

    path = DATASETS_DIR / "open" / "ellipse-quadratic-form-average-001.json"
    ref = read_document(path)["reference"]["parameters"]
    res = tmp_path / "ellipse.json"
    res.write_text(json.dumps({"feature": "ellipse", "parameters": ref}))
    out = runner.invoke(app, ["compare", str(path), str(res)])
    assert out.exit_code == 0, out.output
    line = next(x for x in out.stdout.splitlines() if x.startswith("objective excess"))
    assert "E = Σ [(x − c)ᵀ A (x − c) − 1]²" in line and "Σd²" not in line
