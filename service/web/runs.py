"""Pages for the blind workflow: sign in with an API key, order a test run, download its points, submit the
results, read the report and certificate; and a participant's history.

The key is kept in an HttpOnly, SameSite=Strict cookie once the participant signs in (the pages have no
JavaScript to send the X-API-Key header); a form posted from another site carries no cookie.
"""
from __future__ import annotations

import json
from typing import Annotated

import anyio
from fastapi import APIRouter, Depends, File, Form, Query, Request, UploadFile
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from pydantic import ValidationError
from sqlalchemy import select

from reference.errors import FitrefError
from reference.geometry import CRITERIA, FEATURES

from .. import crud
from ..api.decimal_json import loads
from ..api.deps import SessionDep
from ..errors import AuthenticationRequired, ServiceError
from ..models import Participant, TestRun
from ..schemas import TestRunCreate, TestRunResultsCreate
from ..security import same_origin
from ..services.fitting import FitCancelled
from ..services.test_runs import issuer_url, order_run, owned_run, quota_of, report_of, run_view, submit_results
from .templating import templates

__all__ = ["router", "COOKIE"]

router = APIRouter(include_in_schema=False)

COOKIE = "fitref_key"
PAGE = 50


def _participant(request: Request, session) -> Participant | None:
    key = request.cookies.get(COOKIE)
    if not key:
        return None
    try:
        return crud.participant_by_key(session=session, key=key)
    except ServiceError:
        return None


def _need_participant(request: Request, session) -> Participant:
    p = _participant(request, session)
    if p is None:
        raise AuthenticationRequired("sign in with your participant's API key first, at /sign-in")
    return p


def _sentence(exc: Exception) -> tuple[str, int]:
    if isinstance(exc, ValidationError):
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        return f"{where} is invalid: {err['msg']}", 422
    return getattr(exc, "message", None) or str(exc), getattr(exc, "status_code", 422)


def _from_this_service(request: Request) -> None:
    """Every form POST of these pages, as the submit form: its Origin (else Referer) must be this service (403)."""
    if not same_origin(request.headers, request.app.state.settings.public_url):
        raise ServiceError("the form must be sent from this service's own page (the request's Origin names another "
                           "site, or none)", 403)


FORM = [Depends(_from_this_service)]


@router.get("/sign-in", response_class=HTMLResponse)
def sign_in_form(request: Request):
    return templates.TemplateResponse(request, "sign_in.html", {"error": None})


@router.post("/sign-in", response_class=HTMLResponse, dependencies=FORM)
def sign_in(request: Request, session: SessionDep, api_key: Annotated[str, Form(max_length=200)] = ""):
    try:
        crud.participant_by_key(session=session, key=api_key.strip())
    except ServiceError as exc:
        return templates.TemplateResponse(request, "sign_in.html", {"error": exc.message}, status_code=exc.status_code)
    resp = RedirectResponse("/me", status_code=303)
    resp.set_cookie(COOKIE, api_key.strip(), httponly=True, samesite="strict", path="/")
    return resp


@router.post("/sign-out", dependencies=FORM)
def sign_out():
    resp = RedirectResponse("/", status_code=303)
    resp.delete_cookie(COOKIE, path="/")
    return resp


def _me_page(request, session, participant, offset=0, form=None, error=None, status=200):
    runs = session.scalars(select(TestRun).where(TestRun.participant_id == participant.id)
                           .order_by(TestRun.created_at.desc())).all()
    rows, count = crud.list_participant_evaluations(session=session, participant_id=participant.id, limit=PAGE,
                                                    offset=offset)
    evaluations = [json.loads(r.document) for r in rows]
    return templates.TemplateResponse(request, "me.html", {
        "p": participant, "runs": [(r, json.loads(r.order), report_of(r)) for r in runs],
        "evaluations": evaluations, "count": count, "offset": offset, "page": PAGE,
        "features": FEATURES, "criteria": CRITERIA, "form": form or {}, "error": error,
    }, status_code=status)


@router.get("/me", response_class=HTMLResponse)
def me(request: Request, session: SessionDep, offset: Annotated[int, Query(ge=0, le=10**9)] = 0):
    """The signed-in participant: its test runs, an order form, and its evaluations, newest first."""
    participant = _participant(request, session)
    if participant is None:
        return RedirectResponse("/sign-in", status_code=303)
    return _me_page(request, session, participant, offset)


@router.post("/test-runs", response_class=HTMLResponse, dependencies=FORM)
def order_page(
    request: Request, session: SessionDep,
    features: Annotated[list[str], Form()] = [],  # noqa: B006 (FastAPI's form default)
    per_feature: Annotated[str, Form(max_length=4)] = "2",
    difficulty: Annotated[str, Form(max_length=20)] = "average",
    data: Annotated[str, Form(max_length=20)] = "designed",
    mpe_length: Annotated[str, Form(max_length=60)] = "",
    mpe_angle: Annotated[str, Form(max_length=60)] = "",
):
    participant = _need_participant(request, session)
    form = {"features": features, "per_feature": per_feature, "difficulty": difficulty, "data": data,
            "mpe_length": mpe_length, "mpe_angle": mpe_angle}
    settings = request.app.state.settings
    try:
        if not features:
            raise ServiceError("tick at least one feature to test", 422)
        if not per_feature.strip().isdigit():
            raise ServiceError(f"datasets per feature must be a whole number, got {per_feature!r}", 422)
        mpe = {k: v.strip() for k, v in (("length", mpe_length), ("angle", mpe_angle)) if v.strip()}
        body = TestRunCreate(features=features, datasets_per_feature=int(per_feature), difficulty=difficulty,
                             data=data, mpe=mpe or None)
        run = order_run(session=session, participant=participant, order=body, secret=request.app.state.secret_key,
                        max_datasets=settings.run_max_datasets,
                        max_points=settings.run_max_scan_points if body.data == "scanned" else settings.run_max_points,
                        pool=request.app.state.jobs, timeout_s=settings.fit_timeout_s, quota=quota_of(settings),
                        cancelled=lambda: anyio.from_thread.run(request.is_disconnected))
    except FitCancelled:    # the browser went away: the blind dataset's job was stopped, the order dropped
        session.rollback()
        return Response(status_code=499)
    except (ServiceError, FitrefError, ValidationError) as exc:
        session.rollback()
        message, status = _sentence(exc)
        return _me_page(request, session, participant, form=form, error=message, status=status)
    return RedirectResponse(f"/test-runs/{run.id}", status_code=303)


def _run_page(request, session, run_id, error=None, form=None, status=200):
    run = crud.get_test_run(session=session, run_id=run_id)
    report = report_of(run)
    participant = _participant(request, session)
    if report is None:
        # an open run is its participant's alone
        participant = _need_participant(request, session)
        owned_run(session=session, run_id=run_id, participant=participant)
    view = run_view(session=session, run=run)
    template = {"run": view, "report": report, "order": json.loads(run.order), "error": error, "form": form or {},
                "mine": participant is not None and participant.id == run.participant_id}
    return templates.TemplateResponse(request, "test_run.html", template, status_code=status)


@router.get("/test-runs/{run_id}", response_class=HTMLResponse)
def run_page(run_id: str, request: Request, session: SessionDep):
    """An open run: its datasets and the results form (its participant only); a completed run: its report."""
    return _run_page(request, session, run_id)


@router.post("/test-runs/{run_id}/results", response_class=HTMLResponse, dependencies=FORM)
async def run_results(
    run_id: str, request: Request, session: SessionDep,
    results: Annotated[str, Form(max_length=20_000_000)] = "",
    software: Annotated[str, Form(max_length=200)] = "",
    software_version: Annotated[str, Form(max_length=100)] = "",
    file: Annotated[UploadFile | None, File()] = None,
):
    from starlette.concurrency import run_in_threadpool

    participant = _need_participant(request, session)
    form = {"results": results, "software": software, "software_version": software_version}
    text = results.strip()
    if file is not None and file.filename:
        try:
            text = (await file.read()).decode("utf-8").strip()
        except UnicodeDecodeError:
            return _run_page(request, session, run_id, "the uploaded file is not UTF-8 text", form, 422)
        form["results"] = text

    def submit():
        run = owned_run(session=session, run_id=run_id, participant=participant)
        if not software.strip():
            raise ServiceError("say which software produced the results (its name)", 422)
        if not text:
            raise ServiceError('paste the results as JSON, [{"dataset_id": ..., "parameters": {...}}, ...], '
                               "or upload a file", 422)
        try:
            doc = loads(text)
        except json.JSONDecodeError as exc:
            raise ServiceError(f"the results are not valid JSON ({exc.msg}, line {exc.lineno})", 422) from None
        items = doc.get("results") if isinstance(doc, dict) else doc
        if not isinstance(items, list) or not items:
            raise ServiceError('the results must be a non-empty JSON list [{"dataset_id": ..., "parameters": {...}}, ...] '
                               'or an object with "results"', 422)
        body = TestRunResultsCreate(software={"name": software.strip(), "version": software_version.strip()},
                                    results=items)
        settings = request.app.state.settings
        submit_results(session=session, run=run, participant=participant, body=body, data_dir=settings.data_dir,
                       issuer_url=issuer_url(settings, request), pool=request.app.state.scoring_pool)

    try:
        await run_in_threadpool(submit)
    except (ServiceError, FitrefError, ValidationError) as exc:
        session.rollback()
        message, status = _sentence(exc)
        return _run_page(request, session, run_id, message, form, status)
    return RedirectResponse(f"/test-runs/{run_id}", status_code=303)
