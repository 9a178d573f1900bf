"""OpenAPI examples of every request body and the descriptions of the path parameters.

The examples are real requests: ``tests/service/test_meta.py`` checks each against the request models and
the submission parser, so they cannot drift from what the service takes.
"""
from __future__ import annotations

from typing import Annotated

from fastapi import Path

__all__ = ["EVALUATION_EXAMPLES", "TEST_RUN_EXAMPLES", "RESULTS_EXAMPLES", "FIT_EXAMPLES",
           "DatasetIdPath", "EvaluationIdPath", "RunIdPath"]

_SPHERE = {"center": ["1.2345678901234567", "2.3456789012345678", "3.4567890123456789"], "radius": "10.000012345678"}

EVALUATION_EXAMPLES = {
    "one": {
        "summary": "One result, with MPEs and the software",
        "value": {"dataset_id": "sphere-lower-001", "parameters": _SPHERE, "mpe": {"length": "0.0001"},
                  "software": {"name": "MyFit", "version": "2.1"}},
    },
    "diameter": {
        "summary": "The same sphere by its diameter, numbers as JSON numbers",
        "value": {"dataset_id": "sphere-lower-001",
                  "parameters": {"center": [1.2345678901234567, 2.3456789012345678, 3.4567890123456789],
                                 "diameter": 20.000024691356}},
    },
    "tracim-cone": {
        "summary": "A cone by its apex, axis toward the apex (TraCIM)",
        "value": {"dataset_id": "cone-lower-001", "convention": "tracim",
                  "parameters": {"apex": ["0.5", "-1.25", "40.0"], "direction": ["0", "0", "-1"], "apex_angle_deg": "30.0"}},
    },
    "batch": {
        "summary": "A batch: stored whole or not at all",
        "value": [{"dataset_id": "sphere-lower-001", "parameters": _SPHERE},
                  {"dataset_id": "plane-lower-001", "parameters": {"point": ["0", "0", "1.5"], "normal": ["0", "0", "1"]}}],
    },
}

TEST_RUN_EXAMPLES = {
    "designed": {
        "summary": "Two features, two datasets each, with the MPEs claimed",
        "value": {"features": ["sphere", "cylinder"], "datasets_per_feature": 2, "difficulty": "average",
                  "mpe": {"length": "0.0001", "angle": "1e-6"}},
    },
    "scanned": {
        "summary": "Simulated scans of sphere targets, fitted by the directional criterion",
        "value": {"features": ["sphere"], "datasets_per_feature": 1, "data": "scanned",
                  "criteria": {"sphere": "directional"}, "mpe": {"length": "0.01"}},
    },
}

RESULTS_EXAMPLES = {
    "results": {
        "summary": "One result per dataset of the run, all at once",
        "value": {"software": {"name": "MyFit", "version": "2.1"},
                  "results": [{"dataset_id": "run_0123456789abcdef0123-sphere-01", "parameters": _SPHERE}]},
    },
}

FIT_EXAMPLES = {
    "circle": {
        "summary": "A 2D circle through four points",
        "value": {"feature": "circle2d", "points": [["1", "0"], ["0", "1"], ["-1", "0"], ["0", "-1.001"]], "digits": 30},
    },
    "range-sphere": {
        "summary": "Range readings d, phi, theta of a sphere target, directional criterion, known radius",
        "value": {"feature": "sphere", "criterion": "directional", "coordinates": "polar", "radius": "1",
                  "points": [["9.0", "0.0", "0.0"], ["9.02", "0.05", "0.0"], ["9.02", "-0.05", "0.0"],
                             ["9.02", "0.0", "0.05"], ["9.02", "0.0", "-0.05"]], "sigma": 0.001},
    },
}

DatasetIdPath = Annotated[str, Path(description="A dataset id, e.g. 'sphere-average-007' (GET /v1/datasets "
                                                                  "lists them; a test run's blind ids come with the run).")]
EvaluationIdPath = Annotated[str, Path(description="An evaluation id, 'ev_…', as returned by POST /v1/evaluations.")]
RunIdPath = Annotated[str, Path(description="A test run id, 'run_…', as returned by POST /v1/test-runs.")]
