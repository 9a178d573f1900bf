"""GET /v1/health and GET /v1/features."""
from fastapi import APIRouter

from ... import __version__
from ...schemas import FeaturesPublic, HealthPublic
from ...services.catalogue import feature_list

router = APIRouter(tags=["meta"])


@router.get("/health", operation_id="get_health", response_model=HealthPublic, summary="Health check")
def get_health() -> HealthPublic:
    """Answers at once, touching nothing: the baseline of the load benchmark."""
    return HealthPublic(status="ok", version=__version__)


@router.get("/features", operation_id="list_features", response_model=FeaturesPublic, summary="Features and criteria")
def list_features() -> FeaturesPublic:
    """Every feature with its fit criteria, canonical parameters, accepted alternative forms and comparison measures.

    The forms and measures are defined in [the conventions](/conventions#accepted-alternative-forms).
    """
    data = feature_list()
    return FeaturesPublic(data=data, count=len(data))
