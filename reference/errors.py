"""The one error hierarchy of fitref.

Every error meant for a user carries one sentence saying what is wrong.  The
service maps these classes to status codes; the command line prints the
sentence and exits with status 2.
"""
from __future__ import annotations

__all__ = ["a_or_an", "FitrefError", "InputError", "DegenerateDataError", "UnknownFeatureError", "NotFoundError",
           "GenerationError", "CertificationError"]


class FitrefError(Exception):
    """Base of every error fitref raises on purpose."""


class InputError(FitrefError, ValueError):
    """The input (points, parameters, options) is malformed or out of range."""


class DegenerateDataError(InputError):
    """The points do not determine the feature (e.g. collinear points for a plane)."""


class UnknownFeatureError(InputError):
    """The feature or criterion name is not one fitref knows."""


class NotFoundError(FitrefError):
    """A named thing (dataset id, file) does not exist."""


class GenerationError(FitrefError):
    """A design could not be turned into a certified dataset."""


class CertificationError(FitrefError):
    """A candidate optimum was found but its optimality conditions could not be proven."""


def a_or_an(noun) -> str:
    """``noun`` with its indefinite article, for the sentences errors carry ("an ellipse", "a sphere")."""
    noun = str(noun)
    return ("an " if noun[:1].lower() in "aeiou" else "a ") + noun
