"""The dataset catalogue and downloads."""
from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query
from fastapi.responses import JSONResponse, Response

from reference.formats.io import POLAR_NAMES, axis_names

from ... import crud
from ...errors import FormatUnavailable, error_responses
from ...schemas import DatasetDocumentPublic, DatasetPublic, DatasetsPublic, PointsPublic, ReferencePublic
from ...services.catalogue import check_filters
from ...services.datasets import dataset_info, points_csv, points_ds, public_document, reference_of
from ..deps import SessionDep
from ..examples import DatasetIdPath

router = APIRouter(prefix="/datasets", tags=["datasets"])


@router.get("", operation_id="list_datasets", response_model=DatasetsPublic, summary="The dataset catalogue",
            responses=error_responses())
def list_datasets(
    session: SessionDep,
    feature: Annotated[str | None, Query(max_length=40, description="Only this feature.")] = None,
    criterion: Annotated[str | None, Query(max_length=40, description="Only this fit criterion.")] = None,
    difficulty: Annotated[str | None, Query(max_length=40, description="Only this difficulty: lower, average or higher.")] = None,
    suite: Annotated[str | None, Query(max_length=60, description="Only this suite.")] = None,
    coordinates: Annotated[Literal["cartesian", "polar"] | None,
                           Query(description="Only datasets whose rows are these: cartesian, or polar range readings.")] = None,
    limit: Annotated[int, Query(ge=1, le=1000, description="Page size, at most 1000.")] = 100,
    offset: Annotated[int, Query(ge=0, le=10**9, description="Entries to skip.")] = 0,
) -> DatasetsPublic:
    """Open datasets (blind ones are never listed), ordered by id, a page at a time.

    A filter value that names no feature, criterion, difficulty or suite is refused (422), so that a
    misspelling is not mistaken for an empty catalogue.
    """
    check_filters(session=session, feature=feature, criterion=criterion, difficulty=difficulty, suite=suite)
    rows, count = crud.list_datasets(session=session, feature=feature, criterion=criterion, difficulty=difficulty,
                                     suite=suite, coordinates=coordinates, limit=limit, offset=offset)
    return DatasetsPublic(data=[DatasetPublic(**r._asdict()) for r in rows], count=count, limit=limit, offset=offset)


@router.get("/{dataset_id}", operation_id="get_dataset", summary="A dataset document",
            response_model=DatasetDocumentPublic, responses=error_responses(404))
def get_dataset(dataset_id: DatasetIdPath, session: SessionDep):
    """The dataset file as published: points, reference (open datasets), design and hash."""
    info = dataset_info(session=session, dataset_id=dataset_id)
    return JSONResponse(public_document(info))


@router.get(
    "/{dataset_id}/points", operation_id="get_dataset_points", summary="A dataset's points",
    response_model=PointsPublic,
    responses={**error_responses(404), 200: {"content": {"text/csv": {}, "text/plain": {}},
                                             "description": "JSON, CSV (no header) or NIST .ds."}},
)
def get_dataset_points(
    dataset_id: DatasetIdPath, session: SessionDep,
    format: Annotated[Literal["json", "csv", "ds"], Query(description="json, csv (no header; its SHA-256 is points_sha256) or ds (NIST).")] = "json",
):
    """The points alone, in the format asked for."""
    info = dataset_info(session=session, dataset_id=dataset_id)
    pts = info.document["points"]
    if format == "csv":
        return Response(points_csv(pts), media_type="text/csv",
                        headers={"Content-Disposition": f'attachment; filename="{info.id}.csv"'})
    if format == "ds":
        if info.coordinates != "cartesian":
            raise FormatUnavailable(
                f"dataset {info.id!r} holds polar range readings (d, phi, theta), and NIST's .ds format holds "
                "cartesian points: ask for format=json or format=csv"
            )
        return Response(points_ds(pts), media_type="text/plain",
                        headers={"Content-Disposition": f'attachment; filename="{info.id}.ds"'})
    columns = list(POLAR_NAMES) if info.coordinates == "polar" else list(axis_names(len(pts[0])))
    return JSONResponse({"dataset_id": info.id, "dim": len(pts[0]), "coordinates": info.coordinates, "columns": columns,
                         "points_sha256": info.points_sha256, "points": pts})


@router.get("/{dataset_id}/reference", operation_id="get_dataset_reference", summary="A dataset's reference fit",
            response_model=ReferencePublic, responses=error_responses(403, 404))
def get_dataset_reference(dataset_id: DatasetIdPath, session: SessionDep):
    """The certified reference of an open dataset (403 for a blind dataset whose run is still open)."""
    info = dataset_info(session=session, dataset_id=dataset_id)
    return JSONResponse(reference_of(info))
