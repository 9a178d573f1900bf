"""A fit worker: reads one JSON request per line on stdin, answers one JSON line on stdout.

Three tasks: ``fit`` (the default; ``reference.fitting.fit.fit`` of the user's points),
``blind`` (a test run's blind dataset, ``service.services.blind``) and ``score``
(a large evaluation request's comparisons, ``service.services.evaluations``).  An
error the caller should see comes back by its class name and its sentence,
with ``source`` saying which hierarchy it belongs to.
"""
from __future__ import annotations

import json
import sys


def _fit(req: dict) -> dict:
    from reference.fitting.fit import fit

    return fit(req["feature"], req["points"], criterion=req["criterion"], digits=req["digits"], sigma=req["sigma"],
               coordinates=req.get("coordinates", "cartesian"), radius=req.get("radius"),
               dimension=req.get("dimension")).to_dict()


def _blind(req: dict) -> dict:
    from service.services.blind import blind_dataset

    return blind_dataset(**req["arguments"])


def _score(req: dict) -> list:
    """The reports of a queued scoring job (``service.services.evaluations.scoring_job``), in its items' order."""
    from service.services.evaluations import score_job

    return score_job(req)


TASKS = {"fit": _fit, "blind": _blind, "score": _score}


def main() -> None:
    from reference.errors import FitrefError
    from service.errors import ServiceError

    for line in sys.stdin:
        req = json.loads(line)
        try:
            out = {"status": "ok", "result": TASKS[req.get("task", "fit")](req)}
        except FitrefError as exc:
            out = {"status": "error", "source": "reference", "kind": type(exc).__name__, "message": str(exc)}
        except ServiceError as exc:
            out = {"status": "error", "source": "service", "kind": type(exc).__name__, "message": exc.message}
        except Exception as exc:  # reported to the service, which answers 500
            out = {"status": "crash", "kind": type(exc).__name__, "message": str(exc)}
        sys.stdout.write(json.dumps(out) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
