"""Blind means blind: until a run's results are in, nothing anyone can read about its datasets tells the answer.

The adversarial check of issue 12: order a run, read everything there is to read about its datasets (anonymously,
and as the participant), then submit, read the revealed description, design and reference, and search the earlier
answers for their numbers.
"""
from __future__ import annotations

import json
import re

import pytest


from .conftest import error_of

NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
NOISE = (re.compile(r"<style[^>]*>.*?</style>", re.S),     # the pages' stylesheet: rgba(250, 251, 252, 0) is no leak
         re.compile(r"[0-9a-f]{16,}"), re.compile(r"run_[0-9a-f]+[-\w]*"),
         re.compile(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?(\+00:00|Z)?"))


def _significant(token: str) -> str:
    """The significant digits of a decimal token ('0.0000056' -> '56', '535.2' -> '5352')."""
    mant = re.split(r"[eE]", token.lstrip("-"))[0].replace(".", "").lstrip("0")
    return mant.rstrip("0") or "0"


def _leaves(x):
    if isinstance(x, dict):
        for v in x.values():
            yield from _leaves(v)
    elif isinstance(x, list):
        for v in x:
            yield from _leaves(v)
    elif isinstance(x, (str, int, float)) and not isinstance(x, bool):
        yield str(x)


def secret_numbers(doc: dict) -> set[str]:
    """Significant-digit strings (3 or more digits) of the numbers a revealed document adds to the blind view."""
    out = set()
    design = {k: v for k, v in doc["design"].items() if k not in ("n_points", "decimals", "generator_version")}
    public = {str(doc["n_points"])}   # the description opens with the point count, which the blind view shows too
    for text in [doc.get("description", ""), *_leaves(design), *_leaves(doc["reference"].get("parameters", {}))]:
        for tok in NUMBER.findall(text):
            sig = _significant(tok)
            if len(sig) >= 3 and tok not in public:
                out.add(sig[:6])
    return out


def readable_numbers(text: str, points: list[list[str]]) -> set[str]:
    """The significant digits (at most 6) of every number in a response, the points' own coordinates left out."""
    for pattern in NOISE:
        text = pattern.sub(" ", text)
    coords = {c for row in points for c in row}
    out = set()
    for tok in NUMBER.findall(text):
        if tok in coords:
            continue
        out.add(_significant(tok)[:6])
    return out


def _without_points(body):
    if isinstance(body, dict):
        return {k: _without_points(v) for k, v in body.items() if k != "points"}
    if isinstance(body, list):
        return [_without_points(v) for v in body]
    return body


@pytest.mark.slow
def test_nothing_readable_about_an_open_runs_datasets_carries_a_number_of_the_answer(client, make_participant):
    from reference.fitting.fit import fit

    _, key = make_participant("adversary")
    # what the run-independent pages show before the run exists carries nothing of its datasets (the catalogue's
    # counts and sizes can coincide with a 3-digit design value: not a leak)
    shared = {"catalogue": "/v1/datasets?limit=1000", "catalogue-blind": "/v1/datasets?suite=blind",
              "web-catalogue": "/datasets?suite=blind", "home": "/"}
    before = {name: readable_numbers(client.get(url).text, []) for name, url in shared.items()}
    order = {"features": ["sphere", "cylinder"], "datasets_per_feature": 1, "difficulty": "average"}
    r = client.post("/v1/test-runs", json=order, headers={"X-API-Key": key})
    assert r.status_code == 201, r.text
    view = r.json()
    run_id = view["id"]
    seen: dict[str, str] = {"order": json.dumps(_without_points(view))}
    anon = [("catalogue", "/v1/datasets?limit=1000"), ("catalogue-blind", "/v1/datasets?suite=blind"),
            ("web-catalogue", "/datasets?suite=blind"), ("home", "/"), ("report", f"/v1/test-runs/{run_id}/report"),
            ("certificate", f"/v1/test-runs/{run_id}/certificate"),
            ("certificate-json", f"/v1/test-runs/{run_id}/certificate?format=json"),
            ("run-anonymous", f"/v1/test-runs/{run_id}")]
    for d in view["datasets"]:
        i = d["id"]
        anon += [(f"{i}-doc", f"/v1/datasets/{i}"), (f"{i}-points", f"/v1/datasets/{i}/points"),
                 (f"{i}-csv", f"/v1/datasets/{i}/points?format=csv"), (f"{i}-ds", f"/v1/datasets/{i}/points?format=ds"),
                 (f"{i}-reference", f"/v1/datasets/{i}/reference"), (f"{i}-page", f"/datasets/{i}"),
                 (f"{i}-page-html", f"/datasets/{i}/reference"), (f"{i}-submit", f"/submit?dataset_id={i}")]
    for name, url in anon:
        resp = client.get(url, headers={"accept": "text/html"} if name.endswith("-html") else {})
        assert resp.status_code < 500, (url, resp.text)
        if resp.headers.get("content-type", "").startswith("application/json"):
            seen[name] = json.dumps(_without_points(resp.json()))
        else:
            seen[name] = resp.text
    seen["own-view"] = json.dumps(_without_points(client.get(f"/v1/test-runs/{run_id}",
                                                             headers={"X-API-Key": key}).json()))
    d0 = view["datasets"][0]
    r = client.post("/v1/evaluations", json={"dataset_id": d0["id"], "parameters": {"center": [0, 0, 0], "radius": 1}})
    seen["evaluation"] = r.text
    r = client.post("/v1/fits", json={"feature": d0["feature"], "points": d0["points"]})
    seen["fit"] = r.text
    # refused results leave the run open: their sentences must not tell the answer either
    for n, bad in enumerate(({"radius": "1"}, {"center": ["1", "2"], "radius": "1"},
                             {"center": ["0", "0", "0"], "radius": "1" + "0" * 2000})):
        r = client.post(f"/v1/test-runs/{run_id}/results", headers={"X-API-Key": key},
                        json={"software": {"name": "probe"},
                              "results": [{"dataset_id": d["id"], "parameters": bad} for d in view["datasets"]]})
        assert r.status_code == 422, r.text
        seen[f"refused-results-{n}"] = r.text
    assert client.get(f"/v1/test-runs/{run_id}", headers={"X-API-Key": key}).json()["status"] == "open"
    picture = client.get(f"/datasets/{d0['id']}/picture.svg").text
    assert "reference fit" not in picture

    for d in view["datasets"]:
        doc = client.get(f"/v1/datasets/{d['id']}").json()
        assert set(doc) <= {"id", "suite", "feature", "criterion", "coordinates", "units", "difficulty", "n_points",
                            "points_sha256", "points"}, sorted(doc)

    results = [{"dataset_id": d["id"], "parameters": fit(d["feature"], d["points"], digits=20).parameters}
               for d in view["datasets"]]
    rep = client.post(f"/v1/test-runs/{run_id}/results", headers={"X-API-Key": key},
                      json={"software": {"name": "honest", "version": "1"}, "results": results})
    assert rep.status_code == 201, rep.text
    points = [row for d in view["datasets"] for row in d["points"]]
    # the blind view publishes every dataset's point count: a page showing 256 leaks nothing when one has 256 points
    # (a design value of 25.6 or 2.56 has the same significant digits)
    counts = {_significant(str(d["n_points"])) for d in view["datasets"]}
    for d in view["datasets"]:
        revealed = client.get(f"/v1/datasets/{d['id']}").json()
        assert revealed["description"] and revealed["design"] and revealed["reference"]   # the reveal
        secrets_ = secret_numbers(revealed)
        assert len(secrets_) >= 5, secrets_
        page = client.get(f"/datasets/{d['id']}").text
        assert revealed["description"] in page.replace("&#39;", "'")
        for name, text in seen.items():
            assert revealed["description"] not in text, name
            leaked = (secrets_ & readable_numbers(text, points)) - before.get(name, set()) - counts
            assert not leaked, (name, sorted(leaked), d["id"])


def _shifted(points, by="0.000000001"):
    from decimal import Decimal

    return [[str(Decimal(c) + Decimal(by)) for c in row] for row in points]


def test_fingerprints_survive_a_shift_a_reordering_a_rotation_and_a_dropped_point():
    import math
    import random

    from service.services.fingerprint import same_data, signatures
    from tests.service.factories import sphere_points

    pts = sphere_points(40)
    base = signatures(pts)
    assert len(base) >= 20          # the golden-spiral points repeat some neighbour distances

    def shares(other):
        s = signatures(other)
        return same_data(len(base & s), len(s), len(base))

    rng = random.Random(5)
    shuffled = pts[:]
    rng.shuffle(shuffled)
    rotated = [[f"{-float(y):.5f}", f"{float(x):.5f}", z] for x, y, z in pts]
    assert shares(pts) and shares(_shifted(pts)) and shares(shuffled) and shares(pts[1:]) and shares(rotated)
    assert shares(_shifted(shuffled[:-1], "0.0000000013"))
    assert not shares(sphere_points(40, center=(1.0, 2.0, 3.0), radius=7.0))
    assert not shares(sphere_points(40, wobble=2e-2))
    # polar range readings and the same points as x, y, z are the same data
    polar = [[f"{1000 + i:.4f}", f"{0.01 * i:.10f}", f"{0.02 * i - 0.3:.10f}"] for i in range(30)]
    cart = [[repr(d * math.cos(t) * math.cos(p)), repr(d * math.cos(t) * math.sin(p)), repr(d * math.sin(t))]
            for d, p, t in ([float(v) for v in row] for row in polar)]
    assert signatures(polar, "polar") == signatures(cart)


def test_fits_refuse_an_open_runs_points_and_near_copies_until_the_results_are_in(client, make_participant, suite_docs):
    from reference.fitting.fit import fit

    _, key = make_participant("oracle")
    r = client.post("/v1/test-runs", json={"features": ["sphere", "circle2d"], "datasets_per_feature": 1,
                                           "difficulty": "lower"}, headers={"X-API-Key": key})
    assert r.status_code == 201, r.text
    view = r.json()
    for d in view["datasets"]:
        pts = d["points"]
        variants = {"exact": pts, "shifted 1e-9": _shifted(pts), "reversed": pts[::-1], "one dropped": pts[1:],
                    "shifted, reordered and one dropped": _shifted(pts[::-1][:-1])}
        for name, variant in variants.items():
            e = error_of(client.post("/v1/fits", json={"feature": d["feature"], "points": variant}), 409)
            assert e["error"] == "BlindDataRefused", name
            assert e["detail"] == ("these points are those of a blind dataset of a test run still open (or within "
                                   "rounding of them), and the service fits them only after that run's results are in")
    # other points are fitted as before
    assert client.post("/v1/fits", json={"feature": "sphere", "points": suite_docs[0]["points"]}).status_code == 200
    results = [{"dataset_id": d["id"], "parameters": fit(d["feature"], d["points"]).parameters} for d in view["datasets"]]
    rep = client.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                      json={"software": {"name": "honest", "version": "1"}, "results": results})
    assert rep.status_code == 201, rep.text
    d = view["datasets"][0]
    assert client.post("/v1/fits", json={"feature": d["feature"], "points": d["points"]}).status_code == 200
