"""Records nobody can rewrite, a chain that shows it (`fitref audit`), certificates anyone can verify (`fitref verify`).

The adversarial checks of issue 12, on SQLite and on PostgreSQL: with the database in hand, UPDATE, DELETE and
INSERT OR REPLACE / ON CONFLICT of evaluations and of completed runs are refused; with the triggers dropped, an
altered row breaks the chain and `fitref audit` names it; one changed digit of a certificate fails `fitref verify`.
"""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.exc import DBAPIError
from typer.testing import CliRunner


from service.cli import app as cli_app
from service.db import MIGRATIONS_DIR

from .conftest import error_of

runner = CliRunner()


def _migration_0004():
    spec = importlib.util.spec_from_file_location("m0004", MIGRATIONS_DIR / "versions" / "0004_append_only_records.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def completed(client, make_participant):
    """A completed run of a participant with a non-ASCII name: (key, run id, report, signed certificate)."""
    from reference.fitting.fit import fit

    _, key = make_participant("Müller Messtechnik")
    r = client.post("/v1/test-runs", json={"features": ["sphere"], "datasets_per_feature": 1, "difficulty": "lower",
                                           "mpe": {"length": "0.01"}}, headers={"X-API-Key": key})
    assert r.status_code == 201, r.text
    view = r.json()
    d = view["datasets"][0]
    rep = client.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                      json={"software": {"name": "Präzisionsfit", "version": "3.1"},
                            "results": [{"dataset_id": d["id"], "parameters": fit("sphere", d["points"]).parameters}]})
    assert rep.status_code == 201, rep.text
    cert = client.get(f"/v1/test-runs/{view['id']}/certificate?format=json")
    assert cert.status_code == 200 and cert.headers["content-type"].startswith("application/json")
    return key, view, rep.json(), cert


def _raw(settings):
    return create_engine(settings.url)


def _refused(engine, sql, params=None):
    with pytest.raises(DBAPIError, match="immutable"):
        with engine.begin() as c:
            c.execute(text(sql), params or {})


def test_the_database_refuses_to_rewrite_evaluations_completed_runs_blind_datasets_and_the_chain(client, completed,
                                                                                               settings):
    _, view, rep, _ = completed
    run_id, ev = view["id"], rep["evaluations"][0]["id"]
    ds = view["datasets"][0]["id"]
    eng = _raw(settings)
    with eng.connect() as c:
        before = c.execute(text("SELECT id, document FROM evaluations ORDER BY id")).all()
        report_before = c.execute(text("SELECT report, certificate FROM test_runs WHERE id = :r"), {"r": run_id}).one()
        cols = ", ".join(c.execute(text("SELECT * FROM evaluations WHERE id = :e"), {"e": ev}).keys())
    _refused(eng, "UPDATE evaluations SET verdict = 'conformance', document = '{}' WHERE id = :e", {"e": ev})
    _refused(eng, "DELETE FROM evaluations WHERE id = :e", {"e": ev})
    _refused(eng, "UPDATE test_runs SET report = '{}' WHERE id = :r", {"r": run_id})
    _refused(eng, "UPDATE test_runs SET status = 'open' WHERE id = :r", {"r": run_id})
    _refused(eng, "DELETE FROM test_runs WHERE id = :r", {"r": run_id})
    _refused(eng, "UPDATE datasets SET document = '{}' WHERE id = :d", {"d": ds})
    _refused(eng, "DELETE FROM datasets WHERE id = :d", {"d": ds})
    _refused(eng, "UPDATE ledger SET record_sha256 = 'x'")
    _refused(eng, "DELETE FROM ledger")
    copy = f"SELECT {cols.replace('document', chr(39) + '{}' + chr(39) + ' AS document')} FROM evaluations WHERE id = :e"
    run_copy = ("SELECT id, participant_id, status, \"order\", created_at, completed_at, software, '{}', serial, "
                "certificate FROM test_runs WHERE id = :r")
    if settings.url.startswith("sqlite"):
        _refused(eng, f"INSERT OR REPLACE INTO evaluations ({cols}) {copy}", {"e": ev})
        _refused(eng, f"REPLACE INTO evaluations ({cols}) {copy}", {"e": ev})
        _refused(eng, "INSERT OR REPLACE INTO test_runs (id, participant_id, status, \"order\", created_at, "
                      f"completed_at, software, report, serial, certificate) {run_copy}", {"r": run_id})
    else:
        _refused(eng, f"INSERT INTO evaluations ({cols}) {copy} ON CONFLICT (id) DO UPDATE SET document = "
                      "EXCLUDED.document", {"e": ev})
        _refused(eng, "INSERT INTO test_runs (id, participant_id, status, \"order\", created_at, completed_at, "
                      f"software, report, serial, certificate) {run_copy} ON CONFLICT (id) DO UPDATE SET "
                      "report = EXCLUDED.report", {"r": run_id})
        _refused(eng, "TRUNCATE evaluations CASCADE")
        _refused(eng, "TRUNCATE test_runs CASCADE")
    with eng.connect() as c:
        assert c.execute(text("SELECT id, document FROM evaluations ORDER BY id")).all() == before
        assert c.execute(text("SELECT report, certificate FROM test_runs WHERE id = :r"), {"r": run_id}).one() == \
            report_before
    eng.dispose()
    res = runner.invoke(cli_app, ["audit", "--database-url", settings.url])
    assert res.exit_code == 0, res.output
    assert "records chained, every link and signature holds" in res.output


def _audit(settings):
    res = runner.invoke(cli_app, ["audit", "--database-url", settings.url])
    return res.exit_code, res.output


@pytest.fixture
def triggers_dropped(settings):
    """Drop the append-only triggers (as an attacker with the database file could); restore them after (PostgreSQL)."""
    m = _migration_0004()
    eng = _raw(settings)
    with eng.begin() as c:
        for table, _ in m.PROTECTED:
            if eng.dialect.name == "sqlite":
                for suffix in ("no_update", "no_delete", "no_replace"):
                    c.execute(text(f"DROP TRIGGER IF EXISTS {table}_{suffix}"))
            else:
                c.execute(text(f"DROP TRIGGER IF EXISTS {table}_append_only ON {table}"))
                c.execute(text(f"DROP TRIGGER IF EXISTS {table}_no_truncate ON {table}"))
        if eng.dialect.name == "postgresql":   # and the one that chains each inserted evaluation
            c.execute(text("DROP TRIGGER IF EXISTS evaluations_chained ON evaluations"))
    yield eng
    if eng.dialect.name == "postgresql":
        with eng.begin() as c:
            for stmt in m._postgresql_triggers():
                c.execute(text(stmt))
            c.execute(text("CREATE TRIGGER evaluations_chained AFTER INSERT ON evaluations FOR EACH ROW "
                           "EXECUTE FUNCTION fitref_chain_evaluation()"))
    eng.dispose()


def _one_digit_changed(s: str) -> str:
    i = next(i for i, ch in enumerate(s) if ch in "123456789")
    return s[:i] + ("2" if s[i] != "2" else "3") + s[i + 1:]


@pytest.mark.parametrize("tamper", ["evaluation document", "run report", "certificate", "deleted evaluation",
                                    "forged evaluation", "ledger entry"])
def test_audit_is_clean_and_names_the_first_break_after_a_row_is_altered(client, completed, settings, tamper,
                                                                          request, suite_docs):
    _, view, rep, _ = completed
    # an open evaluation after the run, so that the chain has a record after the certificate
    doc = suite_docs[0]
    r = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": doc["reference"]["parameters"]})
    assert r.status_code == 201, r.text
    assert _audit(settings)[0] == 0
    eng = request.getfixturevalue("triggers_dropped")
    run_id, ev = view["id"], rep["evaluations"][0]["id"]
    with eng.begin() as c:
        if tamper == "evaluation document":
            d = c.execute(text("SELECT document FROM evaluations WHERE id = :e"), {"e": ev}).scalar()
            c.execute(text("UPDATE evaluations SET document = :d WHERE id = :e"),
                      {"d": d.replace('"verdict":"conformance"', '"verdict":"non-conformance"', 1), "e": ev})
            expect = f"(evaluation {ev}): the stored record was changed after it was chained"
        elif tamper == "run report":
            d = c.execute(text("SELECT report FROM test_runs WHERE id = :r"), {"r": run_id}).scalar()
            c.execute(text("UPDATE test_runs SET report = :d WHERE id = :r"),
                      {"d": d.replace('"version":"3.1"', '"version":"3.2"', 1), "r": run_id})
            assert '"version":"3.2"' in c.execute(text("SELECT report FROM test_runs")).scalar()
            expect = f"(certificate {run_id}): the run's stored report differs from its certificate's"
        elif tamper == "certificate":
            d = c.execute(text("SELECT certificate FROM test_runs WHERE id = :r"), {"r": run_id}).scalar()
            c.execute(text("UPDATE test_runs SET certificate = :d WHERE id = :r"),
                      {"d": d.replace("Präzisionsfit", "Other"), "r": run_id})
            expect = f"(certificate {run_id}): the stored record was changed after it was chained"
        elif tamper == "deleted evaluation":
            c.execute(text("DELETE FROM evaluations WHERE id = :e"), {"e": ev})
            expect = f"(evaluation {ev}) names a record that is not in the database"
        elif tamper == "forged evaluation":
            cols = ", ".join(c.execute(text("SELECT * FROM evaluations WHERE id = :e"), {"e": ev}).keys())
            c.execute(text(f"INSERT INTO evaluations ({cols}) SELECT {cols.replace('id,', chr(39) + 'ev_forged' + chr(39) + ',', 1)} "
                           "FROM evaluations WHERE id = :e"), {"e": ev})
            expect = "evaluation ev_forged is not in the chain"
        else:
            seq, rsha = c.execute(text("SELECT seq, record_sha256 FROM ledger ORDER BY seq LIMIT 1")).one()
            c.execute(text("UPDATE ledger SET record_sha256 = :h WHERE seq = :s"),
                      {"h": _one_digit_changed(rsha), "s": seq})
            expect = f"ledger entry {seq} "
    code, out = _audit(settings)
    assert code == 1, out
    assert expect in out and out.startswith("fitref audit: ledger entry" if "forged" not in tamper else "fitref audit:")


def test_the_json_certificate_is_signed_over_its_canonical_form_and_says_what_it_attests(client, completed):
    import rfc8785

    from service import __version__
    from service.signing import verify_document

    _, view, rep, cert = completed
    doc = cert.json()
    c, sig = doc["certificate"], doc["signature"]
    d = view["datasets"][0]
    ref = client.get(f"/v1/datasets/{d['id']}/reference").json()
    assert c["serial"].startswith("FR-") and c["issued_at"] == rep["completed_at"]
    assert c["participant"] == "Müller Messtechnik" and c["software"] == {"name": "Präzisionsfit", "version": "3.1"}
    assert c["issuer"]["version"] == __version__ and c["issuer"]["url"] == "http://testserver"
    assert c["report"] == rep and c["test_run_id"] == view["id"]
    (ds,) = c["datasets"]
    assert ds["points_sha256"] == d["points_sha256"]
    assert ds["reference"]["parameters"] == ref["parameters"]
    assert ds["submitted"]["parameters"] == rep["evaluations"][0]["submission"]["parameters"]
    assert "RFC 8785" in c["signature_scheme"] and "RFC 8785" in sig["signed"] and sig["algorithm"] == "Ed25519"
    keys = client.get("/v1/keys").json()
    assert [k["key_id"] for k in keys["data"]] == [sig["key_id"]] and keys["data"][0]["current"]
    assert verify_document(doc, keys["data"][0]["public_key"])
    # RFC 8785 is UTF-8, not Python's ASCII-escaped json.dumps: a UTF-8 canonicaliser gets the same bytes
    assert "Müller".encode() in rfc8785.dumps(c)
    assert rfc8785.dumps(c) == json.dumps(c, sort_keys=True, separators=(",", ":"), ensure_ascii=False).encode()
    # the report's own hash is over the same canonical form
    import hashlib

    body = {k: v for k, v in rep.items() if k != "certificate_sha256"}
    assert rep["certificate_sha256"] == hashlib.sha256(rfc8785.dumps(body)).hexdigest()
    # the HTML and PDF renderings show the serial, the key id and how to verify, with the host
    html = client.get(f"/v1/test-runs/{view['id']}/certificate").text
    pdf = client.get(f"/v1/test-runs/{view['id']}/certificate?format=pdf")
    from io import BytesIO

    from pypdf import PdfReader

    pdftext = " ".join("".join(p.extract_text() for p in PdfReader(BytesIO(pdf.content)).pages).split())
    for page in (" ".join(html.split()), pdftext):
        for s in (c["serial"], sig["key_id"], "fitref verify", "http://testserver/v1/keys", "Müller Messtechnik",
                  "Präzisionsfit 3.1"):
            assert s in page, s
    assert "?" not in pdftext.replace("?format=json", "")


def test_fitref_verify_exits_0_on_the_certificate_1_on_one_changed_digit_2_on_bad_input(client, completed, tmp_path):
    _, view, rep, cert = completed
    path = tmp_path / "cert.json"
    path.write_bytes(cert.content)
    keys = client.get("/v1/keys").json()
    pem = tmp_path / "key.pem"
    pem.write_text(keys["data"][0]["public_key_pem"])
    listing = tmp_path / "keys.json"
    listing.write_text(json.dumps(keys))

    def verify(*args):
        res = runner.invoke(cli_app, ["verify", *map(str, args)])
        return res.exit_code, res.output

    code, out = verify(path, "--key", pem)
    assert code == 0, out
    code, out = verify(path, "--key", listing)
    assert code == 0 and "the signature holds" in out, out
    doc = json.loads(cert.content)
    m = doc["certificate"]["datasets"][0]["submitted"]["parameters"]
    m["radius"] = _one_digit_changed(m["radius"])
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    code, out = verify(bad, "--key", pem)
    assert code == 1 and "does NOT hold" in out
    # any changed byte of the content, anywhere: here one digit of the report's first measure
    text_ = cert.content.decode()
    i = text_.index('"value":"') + len('"value":"')
    j = next(k for k in range(i, len(text_)) if text_[k] in "123456789")
    (tmp_path / "bad2.json").write_text(text_[:j] + ("2" if text_[j] != "2" else "3") + text_[j + 1:])
    assert verify(tmp_path / "bad2.json", "--key", pem)[0] == 1
    (tmp_path / "nojson.json").write_text("{not json")
    assert verify(tmp_path / "nojson.json", "--key", pem)[0] == 2
    assert verify(tmp_path / "missing.json", "--key", pem)[0] == 2
    assert verify(path)[0] == 2
    assert verify(path, "--key", tmp_path / "nojson.json")[0] == 2
    (tmp_path / "other.json").write_text(json.dumps({"certificate": {}}))
    assert verify(tmp_path / "other.json", "--key", pem)[0] == 2


def test_a_rotated_key_signs_new_certificates_and_old_ones_still_verify(client, completed, make_participant, settings):
    from reference.fitting.fit import fit
    from service.db import record_signing_key
    from service.signing import rotate_signing_key, verify_document

    _, view, _, cert = completed
    old = cert.json()
    new_key = rotate_signing_key(settings.data_dir)
    with client.app.state.engine.begin() as c:
        record_signing_key(c, new_key)
    _, key = make_participant()
    r = client.post("/v1/test-runs", json={"features": ["sphere"], "datasets_per_feature": 1, "difficulty": "lower"},
                    headers={"X-API-Key": key}).json()
    d = r["datasets"][0]
    assert client.post(f"/v1/test-runs/{r['id']}/results", headers={"X-API-Key": key},
                       json={"software": {"name": "x"}, "results": [{"dataset_id": d["id"], "parameters":
                                                                     fit("sphere", d["points"]).parameters}]}
                       ).status_code == 201
    new = client.get(f"/v1/test-runs/{r['id']}/certificate?format=json").json()
    assert new["signature"]["key_id"] == new_key.key_id != old["signature"]["key_id"]
    assert new["certificate"]["serial"] != old["certificate"]["serial"]
    keys = {k["key_id"]: k for k in client.get("/v1/keys").json()["data"]}
    assert set(keys) == {new_key.key_id, old["signature"]["key_id"]} and keys[new_key.key_id]["current"]
    assert verify_document(old, keys[old["signature"]["key_id"]]["public_key"])
    assert not verify_document(old, keys[new_key.key_id]["public_key"])
    assert _audit(settings)[0] == 0


def test_a_run_completed_without_results_has_no_certificate(client, make_participant):
    _, key = make_participant()
    r = client.post("/v1/test-runs", json={"features": ["sphere"], "datasets_per_feature": 1, "difficulty": "lower"},
                    headers={"X-API-Key": key}).json()
    assert error_of(client.get(f"/v1/test-runs/{r['id']}/certificate?format=json"), 409)["error"] == "ResultsPending"


def test_on_postgresql_the_service_role_cannot_update_delete_or_truncate_the_records(client, completed, settings):
    import secrets

    if not settings.url.startswith("postgresql"):
        res = runner.invoke(cli_app, ["db", "grant-service-role", "fitref_service", "--database-url", settings.url])
        assert res.exit_code == 2 and "roles are PostgreSQL's" in res.output
        return
    role = f"fitref_service_{secrets.token_hex(3)}"
    eng = _raw(settings)
    with eng.begin() as c:
        c.execute(text(f"CREATE ROLE {role} NOLOGIN"))
    try:
        res = runner.invoke(cli_app, ["db", "grant-service-role", role, "--database-url", settings.url])
        assert res.exit_code == 0, res.output
        # the triggers dropped too: the role alone still refuses
        m = _migration_0004()
        with eng.begin() as c:
            for table in ("evaluations", "ledger"):
                c.execute(text(f"DROP TRIGGER {table}_append_only ON {table}"))
                c.execute(text(f"DROP TRIGGER {table}_no_truncate ON {table}"))
        for sql in ("UPDATE evaluations SET verdict = NULL", "DELETE FROM evaluations", "TRUNCATE evaluations CASCADE",
                    "UPDATE ledger SET kind = 'x'", "DELETE FROM ledger"):
            with pytest.raises(DBAPIError, match="permission denied"):
                with eng.begin() as c:
                    c.execute(text(f"SET LOCAL ROLE {role}"))
                    c.execute(text(sql))
        with eng.begin() as c:
            c.execute(text(f"SET LOCAL ROLE {role}"))
            assert c.execute(text("SELECT count(*) FROM evaluations")).scalar() == 1
            # the job queue's tables it may use as huey does: put, take out again
            c.execute(text("INSERT INTO fitref_queue_kv (queue, key, value) VALUES ('probe', 'k', '\\x00')"))
            c.execute(text("UPDATE fitref_queue_kv SET value = '\\x01' WHERE queue = 'probe'"))
            assert c.execute(text("DELETE FROM fitref_queue_kv WHERE queue = 'probe'")).rowcount == 1
    finally:
        with eng.begin() as c:
            for stmt in _migration_0004()._postgresql_triggers():
                if " ON evaluations " in stmt or " ON ledger " in stmt:
                    c.execute(text(stmt.replace("CREATE TRIGGER", "CREATE OR REPLACE TRIGGER")))
            c.execute(text(f"DROP OWNED BY {role}"))
            c.execute(text(f"DROP ROLE {role}"))
        eng.dispose()


def test_records_stored_before_the_chain_are_chained_by_the_migration(tmp_path):
    """A database (or a restored backup) from before migration 0004: its evaluations and completed runs get chained."""
    from alembic import command

    from service.config import Settings
    from service.db import alembic_config, make_engine, migrate

    settings = Settings(data_dir=tmp_path, load_open_suite=False)
    engine = make_engine(settings)
    command.upgrade(alembic_config(engine), "0003")
    now = "2026-01-01 00:00:00+00:00"
    with engine.begin() as c:
        c.execute(text("INSERT INTO participants (id, name, key_hash, created_at) VALUES (1, 'old lab', 'h', :t)"),
                  {"t": now})
        c.execute(text("INSERT INTO test_runs (id, participant_id, status, \"order\", created_at, completed_at, "
                       "software, report) VALUES ('run_old', 1, 'completed', '{}', :t, :t, '{}', :r)"),
                  {"t": now, "r": json.dumps({"test_run_id": "run_old", "evaluations": []})})
        c.execute(text("INSERT INTO datasets (id, suite, feature, criterion, units, n_points, points_sha256, blind, "
                       "document, created_at, coordinates) VALUES ('d1', 'open', 'sphere', 'orthogonal', 'mm', 4, "
                       "'x', false, '{}', :t, 'cartesian')"), {"t": now})
        for i in range(3):
            c.execute(text("INSERT INTO evaluations (id, dataset_id, participant_id, test_run_id, verdict, created_at, "
                           "document) VALUES (:i, 'd1', 1, NULL, NULL, :t, :d)"),
                      {"i": f"ev_old{i}", "t": now, "d": json.dumps({"id": f"ev_old{i}"})})
    migrate(engine)
    with engine.connect() as c:
        assert [r[0] for r in c.execute(text("SELECT kind FROM ledger ORDER BY seq"))] == ["evaluation"] * 3 + ["report"]
    engine.dispose()
    res = runner.invoke(cli_app, ["audit", "--database-url", settings.url])
    assert res.exit_code == 0 and "4 records chained" in res.output, res.output
    with engine.begin() as c:
        c.execute(text("DROP TRIGGER test_runs_no_update"))
        c.execute(text("UPDATE test_runs SET report = '{}' WHERE id = 'run_old'"))
    res = runner.invoke(cli_app, ["audit", "--database-url", settings.url])
    assert res.exit_code == 1 and "ledger entry 4 (report run_old): the stored record was changed" in res.output
    engine.dispose()


def test_concurrent_result_submissions_store_one_certificate_and_one_chain(client, make_participant, settings):
    import threading

    from reference.fitting.fit import fit

    _, key = make_participant()
    view = client.post("/v1/test-runs", json={"features": ["sphere"], "datasets_per_feature": 1,
                                              "difficulty": "lower"}, headers={"X-API-Key": key}).json()
    d = view["datasets"][0]
    body = {"software": {"name": "racer"}, "results": [{"dataset_id": d["id"],
                                                        "parameters": fit("sphere", d["points"]).parameters}]}
    codes, lock = [], threading.Lock()

    def submit():
        r = client.post(f"/v1/test-runs/{view['id']}/results", json=body, headers={"X-API-Key": key})
        with lock:
            codes.append(r.status_code)

    threads = [threading.Thread(target=submit) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert sorted(codes) == [201] + [409] * 7
    eng = _raw(settings)
    with eng.connect() as c:
        assert c.execute(text("SELECT count(*) FROM evaluations")).scalar() == 1
        assert c.execute(text("SELECT kind FROM ledger ORDER BY seq")).scalars().all() == ["evaluation", "certificate"]
    eng.dispose()
    assert _audit(settings)[0] == 0
