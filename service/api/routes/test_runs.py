"""Blind test runs: order, fetch the datasets, submit the results once, get the certificate."""
from __future__ import annotations

import json
from typing import Annotated, Literal

import anyio

from fastapi import APIRouter, Body, Query, Request
from fastapi.responses import HTMLResponse, JSONResponse, Response

from ... import crud
from ...errors import CertificateNotFound, ResultsPending, error_responses
from ...schemas import SignedCertificatePublic, TestRunCreate, TestRunPublic, TestRunReportPublic, TestRunResultsCreate
from ...services import certificate
from ...services.fitting import FitCancelled
from ...services.test_runs import (certificate_text, issuer_url, order_run, owned_run, quota_of, report_of, run_view,
                                   submit_results)
from ..decimal_json import DecimalRoute
from ..deps import ParticipantDep, SessionDep, SettingsDep
from ..examples import RESULTS_EXAMPLES, TEST_RUN_EXAMPLES, RunIdPath

router = APIRouter(prefix="/test-runs", tags=["test-runs"], route_class=DecimalRoute)


@router.post("", operation_id="create_test_run", status_code=201, response_model=TestRunPublic,
             summary="Order a test run", responses=error_responses(400, 401, 413, 429, 503))
def create_test_run(body: Annotated[TestRunCreate, Body(openapi_examples=TEST_RUN_EXAMPLES)], participant: ParticipantDep,
                    session: SessionDep, settings: SettingsDep,
                    request: Request):
    """Generate fresh blind datasets (from the service's secret seed) for the features asked for.

    Their references stay inside the service until the run's results are in.  A participant has at most
    ``run_max_open`` runs open and orders at most ``runs_per_hour`` an hour (429 with Retry-After).  The datasets
    are certified by jobs on the service's queue (503 with Retry-After when it is full); a client that hangs up
    stops them, and the order is dropped.
    """
    try:
        run = order_run(session=session, participant=participant, order=body, secret=request.app.state.secret_key,
                        max_datasets=settings.run_max_datasets,
                        max_points=settings.run_max_scan_points if body.data == "scanned" else settings.run_max_points,
                        pool=request.app.state.jobs, timeout_s=settings.fit_timeout_s,
                        quota=quota_of(settings), cancelled=lambda: anyio.from_thread.run(request.is_disconnected))
    except FitCancelled:    # the client hung up: the blind dataset's job was stopped, the run's slot given back
        return Response(status_code=499)
    view = run_view(session=session, run=crud.get_test_run(session=session, run_id=run.id))
    return JSONResponse(view, status_code=201, headers={"Location": f"/v1/test-runs/{run.id}"})


@router.get("/{run_id}", operation_id="get_test_run", response_model=TestRunPublic, summary="A test run's datasets",
            responses=error_responses(401, 403, 404))
def get_test_run(run_id: RunIdPath, participant: ParticipantDep, session: SessionDep):
    """The run's blind datasets, points only (the participant who ordered it)."""
    run = owned_run(session=session, run_id=run_id, participant=participant)
    return JSONResponse(run_view(session=session, run=run))


@router.post("/{run_id}/results", operation_id="submit_test_run_results", status_code=201,
             response_model=TestRunReportPublic, summary="Submit a run's results (once)",
             responses=error_responses(400, 401, 403, 404, 409, 413))
def submit_test_run_results(run_id: RunIdPath,
                            body: Annotated[TestRunResultsCreate, Body(openapi_examples=RESULTS_EXAMPLES)],
                            participant: ParticipantDep, session: SessionDep, settings: SettingsDep, request: Request):
    """Score all results of the run at once and return the run report; a second submission is refused (409).

    The signed certificate is issued in the same transaction (GET .../certificate?format=json).
    """
    run = owned_run(session=session, run_id=run_id, participant=participant)
    report = submit_results(session=session, run=run, participant=participant, body=body,
                            data_dir=settings.data_dir, issuer_url=issuer_url(settings, request),
                            pool=request.app.state.scoring_pool)
    return JSONResponse(report, status_code=201)


@router.get("/{run_id}/report", operation_id="get_test_run_report", response_model=TestRunReportPublic,
            summary="A completed run's report", responses=error_responses(404, 409))
def get_test_run_report(run_id: RunIdPath, session: SessionDep):
    """The run report, as returned when the results were submitted (public, so that it can be verified)."""
    report = report_of(crud.get_test_run(session=session, run_id=run_id))
    if report is None:
        raise ResultsPending(f"test run {run_id!r} has no results yet")
    return JSONResponse(report)


@router.get(
    "/{run_id}/certificate", operation_id="get_test_run_certificate", summary="A completed run's certificate",
    response_model=SignedCertificatePublic,
    responses={**error_responses(404, 409), 200: {
        "content": {"text/html": {"schema": {"type": "string"}},
                    "application/pdf": {"schema": {"type": "string", "format": "binary"}}},
        "description": "The signed certificate as JSON (format=json, or Accept: application/json; verify it with "
                       "`fitref verify`), or its HTML page (default) or PDF document (format=pdf, or Accept: "
                       "application/pdf)."}},
)
def get_test_run_certificate(
    run_id: RunIdPath, session: SessionDep, request: Request,
    format: Annotated[Literal["json", "html", "pdf"] | None,
                      Query(description="json (signed), html or pdf; default from the Accept header, else html.")] = None,
):
    """The run certificate with dataset hashes, software, measures and verdicts (public, like the report).

    As JSON it is the signed record: the report, the software, the participant, the fitref version, per dataset
    the points hash, the reference and the submitted values, a serial number and the issue date, and an Ed25519
    signature over the RFC 8785 (JSON Canonicalization Scheme) form of its ``certificate`` member, checked by
    ``fitref verify`` with a public key of GET /v1/keys.
    """
    run = crud.get_test_run(session=session, run_id=run_id)
    report = report_of(run)
    if report is None:
        raise ResultsPending(f"test run {run_id!r} has no results yet, so it has no certificate")
    text = certificate_text(run)
    signed = json.loads(text) if text else None
    if format is None:
        accept = request.headers.get("accept", "")
        format = "pdf" if "application/pdf" in accept else "json" if accept.startswith("application/json") else "html"
    if format == "json":
        if text is None:
            raise CertificateNotFound(f"test run {run_id!r} was completed before certificates were signed, so it "
                                      "has its report but no signed certificate")
        return Response(text, media_type="application/json",
                        headers={"Content-Disposition": f'inline; filename="fitref-certificate-{run_id}.json"'})
    if format == "pdf":
        return Response(certificate.pdf(report, signed), media_type="application/pdf",
                        headers={"Content-Disposition": f'inline; filename="fitref-certificate-{run_id}.pdf"'})
    return HTMLResponse(certificate.html(report, signed))

