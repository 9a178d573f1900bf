"""JSON bodies read with every digit kept: numbers become ``Decimal``, not float.

A submitted ``"radius": 12.34567890123456789`` carries 19 significant digits;
read as a float it would keep 17 and its quantization (half a unit in the
last written place, docs/conventions.md, "What a submitted number means") would be misjudged.  ``NaN`` and
``Infinity``, which Python's json accepts but JSON does not, are refused as
malformed JSON.
"""
from __future__ import annotations

import json
from decimal import Decimal

from fastapi import Request
from fastapi.routing import APIRoute

__all__ = ["DecimalRoute", "loads"]


def _no_constants(name: str):
    raise json.JSONDecodeError(f"{name} is not a number JSON allows", name, 0)


def loads(body: bytes | str):
    """``json.loads`` with Decimal numbers and no NaN/Infinity."""
    return json.loads(body, parse_float=Decimal, parse_constant=_no_constants)


class _DecimalRequest(Request):
    async def json(self):
        if not hasattr(self, "_json"):
            self._json = loads(await self.body())
        return self._json


class DecimalRoute(APIRoute):
    """An APIRoute whose JSON body keeps decimal numbers exact (FastAPI's custom-request recipe)."""

    def get_route_handler(self):
        handler = super().get_route_handler()

        async def route_handler(request: Request):
            return await handler(_DecimalRequest(request.scope, request.receive))

        return route_handler
