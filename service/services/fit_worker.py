"""A fit worker: reads one JSON request per line on stdin, answers one JSON line on stdout."""
from __future__ import annotations

import json
import sys


def main() -> None:
    from reference.errors import FitrefError
    from reference.fit import fit

    for line in sys.stdin:
        req = json.loads(line)
        try:
            res = fit(req["feature"], req["points"], criterion=req["criterion"], digits=req["digits"], sigma=req["sigma"],
                      coordinates=req.get("coordinates", "cartesian"), radius=req.get("radius"))
            out = {"status": "ok", "result": res.to_dict()}
        except FitrefError as exc:
            out = {"status": "error", "kind": type(exc).__name__, "message": str(exc)}
        except Exception as exc:  # reported to the service, which answers 500
            out = {"status": "crash", "kind": type(exc).__name__, "message": str(exc)}
        sys.stdout.write(json.dumps(out) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
