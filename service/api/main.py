"""The v1 API router, assembled from one router per resource."""
from fastapi import APIRouter

from .routes import datasets, evaluations, features, fits, keys, participants, test_runs

api_router = APIRouter(prefix="/v1")
for _module in (features, datasets, evaluations, participants, test_runs, fits, keys):
    api_router.include_router(_module.router)
