"""Write the published OpenAPI document: ``python -m service.openapi`` → ``openapi/openapi.json``."""
from __future__ import annotations

import json
import sys
from pathlib import Path

OPENAPI_PATH = Path(__file__).resolve().parents[1] / "openapi" / "openapi.json"


def document() -> dict:
    from .main import app

    return app.openapi()


def text() -> str:
    return json.dumps(document(), indent=2, sort_keys=False, ensure_ascii=False) + "\n"


def main(argv=None) -> int:
    path = Path(argv[0]) if argv else OPENAPI_PATH
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text(), encoding="utf-8")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
