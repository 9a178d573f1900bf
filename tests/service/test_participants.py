import hashlib

from sqlalchemy import text
from typer.testing import CliRunner

from service.cli import app as cli_app

from .conftest import error_of


def test_cli_adds_a_participant_and_prints_its_key_once(settings, monkeypatch, client):
    monkeypatch.setenv("FITREF_DATA_DIR", str(settings.data_dir))
    monkeypatch.setenv("FITREF_DATASETS_DIR", str(settings.datasets_dir))
    if settings.database_url:
        monkeypatch.setenv("FITREF_DATABASE_URL", settings.database_url)
    res = CliRunner().invoke(cli_app, ["participants", "add", "ACME Metrology"])
    assert res.exit_code == 0, res.output
    key = res.stdout.strip().splitlines()[-1]
    assert key.startswith("fr_") and len(key) > 40
    with client.app.state.engine.connect() as c:
        rows = c.execute(text("select name, key_hash from participants")).all()
    assert rows == [("ACME Metrology", hashlib.sha256(key.encode()).hexdigest())]   # only the hash is kept
    me = client.get("/v1/participants/me", headers={"X-API-Key": key}).json()
    assert me["name"] == "ACME Metrology"
    again = CliRunner().invoke(cli_app, ["participants", "add", "ACME Metrology"])
    assert again.exit_code == 2 and "a participant named 'ACME Metrology' already exists" in again.output


def test_me_needs_a_valid_key(client):
    assert error_of(client.get("/v1/participants/me"), 401)["detail"] == (
        "this request needs a participant's API key in the X-API-Key header")
    assert error_of(client.get("/v1/participants/me", headers={"X-API-Key": "fr_x"}), 401)["detail"] == (
        "the API key is not known to this service")


def test_an_unknown_key_is_refused_before_the_body_is_judged(client, suite_docs):
    """A bad key with a bad body: 401 first (the key is checked before the body), and nothing is stored."""
    bad_body = {"dataset_id": suite_docs[0]["id"], "parameters": {"center": [0, 0], "radius": 1}}
    e = error_of(client.post("/v1/evaluations", json=bad_body, headers={"X-API-Key": "fr_x"}), 401)
    assert e == {"error": "InvalidAPIKey", "detail": "the API key is not known to this service"}
    good = {"dataset_id": suite_docs[0]["id"], "parameters": dict(suite_docs[0]["reference"]["parameters"])}
    assert error_of(client.post("/v1/evaluations", json=good, headers={"X-API-Key": "fr_x"}), 401)["error"] == "InvalidAPIKey"
    assert error_of(client.post("/v1/evaluations", json=bad_body), 422)["error"] != "InvalidAPIKey"


def test_cli_says_which_database_and_refuses_to_make_one_silently(tmp_path, monkeypatch):
    monkeypatch.delenv("FITREF_DATABASE_URL", raising=False)
    monkeypatch.setenv("FITREF_DATA_DIR", str(tmp_path / "elsewhere"))
    res = CliRunner().invoke(cli_app, ["participants", "add", "ACME"])
    db = tmp_path / "elsewhere" / "fitref.db"
    assert res.exit_code == 2 and not db.exists()
    assert f"there is no fitref database at sqlite:///{db}" in res.stderr and "--create" in res.stderr
    assert res.stdout == ""
    listed = CliRunner().invoke(cli_app, ["participants", "list"])
    assert listed.exit_code == 2 and not db.exists()
    monkeypatch.setenv("FITREF_LOAD_OPEN_SUITE", "false")
    made = CliRunner().invoke(cli_app, ["participants", "add", "ACME", "--create"])
    assert made.exit_code == 0 and db.exists()
    assert f"fitref: database sqlite:///{db} (created)" in made.stderr
    listed = CliRunner().invoke(cli_app, ["participants", "list"])
    assert listed.exit_code == 0 and f"fitref: database sqlite:///{db}\n" in listed.stderr
    assert "\tACME\t" in listed.stdout
