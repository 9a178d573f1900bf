"""The client commands: ``fitref submit`` and ``fitref test-run``, talking to a fitref server over HTTP.

They print what the offline commands print (``fitref submit`` the report of ``fitref compare``, with the
same exit status: 0 conformance or no MPE, 1 non-conformance or undecided, 2 bad input), and every failure
is one sentence on stderr: the server's own ``detail`` for a refused request, or why the server could not
be reached.  Only the standard library's ``urllib`` is used.
"""
from __future__ import annotations

import json
import os
import urllib.error
import urllib.parse
import urllib.request
from decimal import Decimal
from pathlib import Path
from typing import Annotated, Optional

import typer

__all__ = ["register", "Client", "ClientError"]

DEFAULT_SERVER = "http://127.0.0.1:8000"
EXIT_BAD_INPUT = 2
# what the service adds to a comparison's report when it stores it
SERVICE_KEYS = ("id", "created_at", "points_sha256", "software", "test_run_id", "submission", "participant_id")

ServerOpt = Annotated[str, typer.Option("--server", envvar="FITREF_SERVER",
                                        help="The fitref server's base URL (or FITREF_SERVER).")]
KeyOpt = Annotated[Optional[str], typer.Option("--api-key", envvar="FITREF_API_KEY", show_default=False,
                                               help="The participant's API key (or FITREF_API_KEY).")]


class ClientError(Exception):
    """A request that failed: its one sentence."""


def dumps_exact(obj) -> bytes:
    """JSON with every Decimal written as the number it is, digit for digit (no float in between)."""
    marks: dict[str, str] = {}

    def default(x):
        if isinstance(x, Decimal):
            token = f"__fitref_decimal_{len(marks)}__"
            marks[f'"{token}"'] = str(x)
            return token
        raise TypeError(f"{type(x).__name__} is not JSON")

    text = json.dumps(obj, default=default, ensure_ascii=False)
    for token, number in marks.items():
        text = text.replace(token, number, 1)
    return text.encode("utf-8")


class Client:
    """The HTTP API of one fitref server."""

    def __init__(self, server: str, api_key: str | None = None, timeout: float = 600):
        server = server.rstrip("/")
        if urllib.parse.urlsplit(server).scheme not in ("http", "https"):
            raise ClientError(f"the server URL must start with http:// or https://, got {server!r}")
        self.server, self.api_key, self.timeout = server, api_key, timeout

    def _request(self, method: str, path: str, body=None, accept: str = "application/json") -> bytes:
        headers = {"Accept": accept}
        if self.api_key:
            headers["X-API-Key"] = self.api_key
        data = None
        if body is not None:
            data = dumps_exact(body)
            headers["Content-Type"] = "application/json"
        req = urllib.request.Request(self.server + path, data=data, method=method, headers=headers)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as resp:
                return resp.read()
        except urllib.error.HTTPError as exc:
            raw = exc.read()
            try:
                detail = json.loads(raw)["detail"]
            except (ValueError, KeyError, TypeError):
                detail = f"the server answered {exc.code} {exc.reason}"
            raise ClientError(detail) from None
        except (urllib.error.URLError, OSError) as exc:
            reason = getattr(exc, "reason", exc)
            raise ClientError(f"cannot reach the fitref server at {self.server} ({reason})") from None

    def get_json(self, path: str):
        return json.loads(self._request("GET", path))

    def post_json(self, path: str, body):
        return json.loads(self._request("POST", path, body))

    def get_bytes(self, path: str, accept: str) -> bytes:
        return self._request("GET", path, accept=accept)


def _fail(message: str):
    typer.echo(f"fitref: {message}", err=True)
    raise typer.Exit(EXIT_BAD_INPUT)


def _quote(s: str) -> str:
    return urllib.parse.quote(s, safe="")


def _mpe(mpe_length, mpe_angle):
    mpe = {k: v for k, v in (("length", mpe_length), ("angle", mpe_angle)) if v is not None}
    return mpe or None


# --- fitref submit ----------------------------------------------------------------------------------------

def submit_command(
    dataset: str = typer.Argument(..., help="The id of a dataset on the server."),
    result: str = typer.Argument(..., help="Your fit: JSON {\"feature\", \"parameters\"} or a NIST .fit file."),
    server: ServerOpt = DEFAULT_SERVER,
    api_key: KeyOpt = None,
    mpe_length: str = typer.Option(None, "--mpe-length", help="MPE for separation and radii, in data units."),
    mpe_angle: str = typer.Option(None, "--mpe-angle", help="MPE for tilt and apex angle, in radians."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document instead of a table."),
) -> None:
    """Post RESULT for DATASET to a fitref server, store it, and print the report `fitref compare` prints.

    With an API key the evaluation joins the participant's history. Exit status 0 when every verdict is
    conformance or no MPE was given, 1 on any non-conformance or undecided verdict, 2 on bad input.
    """
    from reference.compare.submission import parse_submission
    from reference.errors import FitrefError

    from .cli import _compare_table, _read_result

    try:
        client = Client(server, api_key)
        ref = client.get_json(f"/v1/datasets/{_quote(dataset)}/reference")
        sub = _read_result(result, ref["feature"])
        parse_submission(ref["feature"], sub)  # the same sentences as fitref compare, before anything is sent
        body = {"dataset_id": dataset, "parameters": sub["parameters"]}
        for key in ("convention", "software"):
            if key in sub:
                body[key] = sub[key]
        if _mpe(mpe_length, mpe_angle):
            body["mpe"] = _mpe(mpe_length, mpe_angle)
        doc = client.post_json("/v1/evaluations", body)
    except (FitrefError, ClientError) as exc:
        _fail(str(exc))
    report = {k: v for k, v in doc.items() if k not in SERVICE_KEYS}
    typer.echo(json.dumps(report, indent=2) if as_json else _compare_table(report, ref))
    typer.echo(f"fitref: stored as {client.server}/evaluations/{doc['id']}", err=True)
    if doc.get("verdict") not in (None, "conformance"):
        raise typer.Exit(1)


# --- fitref test-run --------------------------------------------------------------------------------------

test_run_app = typer.Typer(add_completion=False, no_args_is_help=True,
                           help="Blind test runs on a fitref server: order, show, submit, certificate.")


def _client(server, api_key, need_key=True) -> Client:
    if need_key and not api_key:
        _fail("a test run needs the participant's API key: give --api-key or set FITREF_API_KEY")
    try:
        return Client(server, api_key)
    except ClientError as exc:
        _fail(str(exc))


def _write_points(view: dict, out: Path) -> None:
    """The run's document and each dataset's points as CSV (its SHA-256 is the dataset's points_sha256)."""
    from reference.datasets.dataset_file import points_text

    out.mkdir(parents=True, exist_ok=True)
    (out / "run.json").write_text(json.dumps(view, indent=1) + "\n", encoding="utf-8")
    for d in view.get("datasets", []):
        (out / f"{d['id']}.csv").write_text(points_text(d["points"]), encoding="ascii")


def _summary(view: dict) -> str:
    lines = [f"test run {view['id']}: {view.get('status', '?')}, {len(view.get('datasets', []))} blind datasets"]
    for d in view.get("datasets", []):
        lines.append(f"  {d['id']}  {d['feature']}  {d['criterion']}  {d['n_points']} points  ({d['coordinates']})")
    return "\n".join(lines)


@test_run_app.command("order")
def order_command(
    feature: list[str] = typer.Option(..., "--feature", help="A feature to test (repeatable), e.g. sphere."),
    per_feature: int = typer.Option(2, "--per-feature", help="Blind datasets per feature (1-10)."),
    difficulty: str = typer.Option("average", help="lower, average or higher."),
    criterion: list[str] = typer.Option([], "--criterion", help="FEATURE=CRITERION, e.g. sphere=directional (repeatable)."),
    data: str = typer.Option("designed", help="designed, or scanned (simulated scans of sphere targets)."),
    mpe_length: str = typer.Option(None, "--mpe-length", help="The MPE claimed for lengths, in data units."),
    mpe_angle: str = typer.Option(None, "--mpe-angle", help="The MPE claimed for angles, in radians."),
    out: Optional[Path] = typer.Option(None, "--out", help="Write run.json and one ID.csv of points per dataset here."),
    server: ServerOpt = DEFAULT_SERVER,
    api_key: KeyOpt = None,
) -> None:
    """Order a blind test run; print its id on stdout (and a summary on stderr)."""
    crits = {}
    for c in criterion:
        name, sep, value = c.partition("=")
        if not sep or not name or not value:
            _fail(f"--criterion takes FEATURE=CRITERION, e.g. sphere=directional, got {c!r}")
        crits[name] = value
    body = {"features": feature, "datasets_per_feature": per_feature, "difficulty": difficulty, "data": data}
    if crits:
        body["criteria"] = crits
    if _mpe(mpe_length, mpe_angle):
        body["mpe"] = _mpe(mpe_length, mpe_angle)
    client = _client(server, api_key)
    try:
        view = client.post_json("/v1/test-runs", body)
    except ClientError as exc:
        _fail(str(exc))
    if out is not None:
        _write_points(view, out)
    typer.echo(_summary(view), err=True)
    typer.echo(view["id"])


@test_run_app.command("show")
def show_command(
    run_id: str = typer.Argument(..., help="The test run's id."),
    out: Optional[Path] = typer.Option(None, "--out", help="Write run.json and one ID.csv of points per dataset here."),
    server: ServerOpt = DEFAULT_SERVER,
    api_key: KeyOpt = None,
) -> None:
    """Print a test run's blind datasets (points only) as JSON, or write them to --out."""
    client = _client(server, api_key)
    try:
        view = client.get_json(f"/v1/test-runs/{_quote(run_id)}")
    except ClientError as exc:
        _fail(str(exc))
    if out is not None:
        _write_points(view, out)
        typer.echo(_summary(view))
    else:
        typer.echo(json.dumps(view, indent=2))


def _read_results(path: str):
    from reference.errors import FitrefError
    from reference.formats.io import read_json

    try:
        doc = read_json(path, "results file", parse_float=Decimal, parse_int=Decimal)
    except FitrefError as exc:
        _fail(str(exc))
    if isinstance(doc, list):
        doc = {"results": doc}
    if not isinstance(doc, dict) or not isinstance(doc.get("results"), list):
        _fail(f"{path} must hold a list of results [{{\"dataset_id\", \"parameters\"}}, ...] "
              "or an object with \"results\" (and \"software\")")
    return doc


@test_run_app.command("submit")
def submit_run_command(
    run_id: str = typer.Argument(..., help="The test run's id."),
    results: str = typer.Argument(..., help="JSON: [{\"dataset_id\", \"parameters\"}, ...] or {\"software\", \"results\"}."),
    software: str = typer.Option(None, "--software", help="The software's name (else the file's \"software\")."),
    software_version: str = typer.Option("", "--software-version", help="The software's version."),
    as_json: bool = typer.Option(False, "--json", help="Print the run report as JSON instead of a table."),
    server: ServerOpt = DEFAULT_SERVER,
    api_key: KeyOpt = None,
) -> None:
    """Submit every result of a run (once) and print the run report.

    Exit status 0 when every verdict is conformance or no MPE was claimed, 1 on any non-conformance or
    undecided verdict, 2 on bad input or a refused submission.
    """
    client = _client(server, api_key)
    body = _read_results(results)
    if software:
        body["software"] = {"name": software, "version": software_version}
    if "software" not in body:
        _fail("say which software produced the results: --software NAME [--software-version V]")
    try:
        report = client.post_json(f"/v1/test-runs/{_quote(run_id)}/results", body)
    except ClientError as exc:
        _fail(str(exc))
    if as_json:
        typer.echo(json.dumps(report, indent=2))
    else:
        lines = [f"test run {report['test_run_id']} for {report['software'].get('name', '')} "
                 f"{report['software'].get('version', '')}".rstrip(), ""]
        rows = [("dataset", "feature", "measure", "value", "unit", "U", "MPE", "verdict")]
        for e in report["evaluations"]:
            for name, m in e["measures"].items():
                rows.append((e["dataset_id"], e["feature"], name, m["value"], m["unit"],
                             m.get("expanded_uncertainty") or "-", m.get("mpe") or "-", m.get("verdict") or "-"))
        widths = [max(len(str(r[i])) for r in rows) for i in range(len(rows[0]))]
        lines += ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
        lines += ["", f"verdict: {report.get('verdict') or 'not assessed (no MPE claimed)'}",
                  f"certificate: {client.server}/v1/test-runs/{report['test_run_id']}/certificate",
                  f"report SHA-256: {report['certificate_sha256']}"]
        typer.echo("\n".join(lines))
    if report.get("verdict") not in (None, "conformance"):
        raise typer.Exit(1)


@test_run_app.command("certificate")
def certificate_command(
    run_id: str = typer.Argument(..., help="The test run's id."),
    format: str = typer.Option("pdf", "--format", help="pdf or html."),
    out: Optional[Path] = typer.Option(None, "--out", help="File to write (default: fitref-certificate-RUN.FORMAT)."),
    server: ServerOpt = DEFAULT_SERVER,
) -> None:
    """Download a completed run's certificate (public: no key needed)."""
    if format not in ("pdf", "html"):
        _fail(f"--format is pdf or html, got {format!r}")
    client = _client(server, None, need_key=False)
    try:
        data = client.get_bytes(f"/v1/test-runs/{_quote(run_id)}/certificate?format={format}",
                                accept="application/pdf" if format == "pdf" else "text/html")
    except ClientError as exc:
        _fail(str(exc))
    path = out if out is not None else Path(f"fitref-certificate-{run_id}.{format}")
    try:
        path.write_bytes(data)
    except OSError as exc:
        _fail(f"cannot write {path} ({exc.strerror})")
    typer.echo(str(path))


def register(app: typer.Typer) -> None:
    """Add the client commands to the ``fitref`` app."""
    app.command("submit")(submit_command)
    app.add_typer(test_run_app, name="test-run")
