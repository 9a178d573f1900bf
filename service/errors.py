"""The service's error hierarchy and its one response shape.

Every failure answers ``{"error": <type>, "detail": <one sentence>}`` with the
status code of its class.  The reference library's own errors are mapped in
:mod:`service.main` (``NotFoundError`` → 404, ``InputError`` → 422).
"""
from __future__ import annotations

from pydantic import BaseModel, Field

__all__ = [
    "ServiceError", "ErrorPublic", "DatasetNotFound", "EvaluationNotFound", "TestRunNotFound",
    "SubmissionRejected", "ReferenceWithheld", "AuthenticationRequired", "InvalidAPIKey", "NotYourTestRun",
    "AlreadySubmitted", "BlindDataRefused", "CertificateNotFound", "ResultsPending", "LimitExceeded", "TooManyRequests", "QueueFull", "BodyTooLarge", "MalformedJSON", "ValidationFailed",
    "error_responses",
]


class ErrorPublic(BaseModel):
    """The body of every error response."""

    error: str = Field(description="The kind of error, e.g. DatasetNotFound, ValidationFailed.")
    detail: str = Field(description="One sentence saying what is wrong.")


class ServiceError(Exception):
    """Base of the errors a route raises on purpose; carries its status code."""

    status_code: int = 400

    def __init__(self, message: str, status_code: int | None = None):
        super().__init__(message)
        self.message = message
        if status_code is not None:
            self.status_code = status_code

    @property
    def kind(self) -> str:
        return type(self).__name__


class DatasetNotFound(ServiceError):
    status_code = 404


class EvaluationNotFound(ServiceError):
    status_code = 404


class TestRunNotFound(ServiceError):
    status_code = 404
    __test__ = False  # not a pytest class


class SubmissionRejected(ServiceError):
    status_code = 422


class FormatUnavailable(ServiceError):
    """A download format that cannot hold this dataset's rows (NIST .ds for polar range readings)."""

    status_code = 422


class ReferenceWithheld(ServiceError):
    status_code = 403


class AuthenticationRequired(ServiceError):
    status_code = 401


class InvalidAPIKey(ServiceError):
    status_code = 401


class NotYourTestRun(ServiceError):
    status_code = 403


class AlreadySubmitted(ServiceError):
    status_code = 409


class BlindDataRefused(ServiceError):
    """POST /v1/fits on the points of a blind dataset still in play (or near copies of them)."""

    status_code = 409


class CertificateNotFound(ServiceError):
    status_code = 404


class ResultsPending(ServiceError):
    status_code = 409


class LimitExceeded(ServiceError):
    status_code = 422


class TooManyRequests(ServiceError):
    """A participant's quota is used up; ``retry_after`` (seconds) goes out as the Retry-After header."""

    status_code = 429

    def __init__(self, message: str, status_code: int | None = None, retry_after: int = 60):
        super().__init__(message, status_code)
        self.retry_after = max(1, int(retry_after))


class QueueFull(ServiceError):
    """The job queue holds its most; ``retry_after`` (seconds) goes out as the Retry-After header."""

    status_code = 503

    def __init__(self, message: str, status_code: int | None = None, retry_after: int = 30):
        super().__init__(message, status_code)
        self.retry_after = max(1, int(retry_after))


class BodyTooLarge(ServiceError):
    status_code = 413


class MalformedJSON(ServiceError):
    status_code = 400


class GenerationFailed(ServiceError):
    """The service could not certify a blind dataset (every design it drew was refused); asking again may succeed."""

    status_code = 503


class ValidationFailed(ServiceError):
    status_code = 422


_DESCRIPTIONS = {
    400: "Malformed request (e.g. the body is not valid JSON).",
    401: "No API key, or an unknown one.",
    403: "The thing exists but is not yours to see or change.",
    404: "No such thing.",
    409: "Conflicts with what is already stored.",
    413: "The request body is larger than the service accepts.",
    422: "The request is well-formed but its content is invalid.",
    429: "A participant's quota is used up (open test runs, runs per hour); the Retry-After header says when to ask again.",
    503: "The service could not do it this time (its job queue is full, or a blind dataset could not be certified); "
         "try again, after the Retry-After header's seconds when it has one.",
}


def error_responses(*codes: int) -> dict:
    """``responses=`` for a route: each listed status with the error shape (Polar's habit)."""
    codes = sorted(set(codes) | {422})
    return {c: {"model": ErrorPublic, "description": _DESCRIPTIONS[c]} for c in codes}
