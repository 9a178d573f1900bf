"""GET /v1/keys: the public keys that verify signed certificates."""
from __future__ import annotations

import base64

from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PublicKey
from fastapi import APIRouter, Request
from sqlalchemy import select

from ...errors import error_responses
from ...models import SigningKeyRecord
from ...schemas import KeyPublic, KeysPublic
from ...signing import signing_key
from ..deps import SessionDep, SettingsDep

router = APIRouter(prefix="/keys", tags=["keys"])


def _pem(public_b64: str) -> str:
    key = Ed25519PublicKey.from_public_bytes(base64.b64decode(public_b64))
    return key.public_bytes(serialization.Encoding.PEM, serialization.PublicFormat.SubjectPublicKeyInfo).decode()


@router.get("", operation_id="list_keys", response_model=KeysPublic, summary="Public keys of the certificates",
            responses=error_responses())
def list_keys(session: SessionDep, settings: SettingsDep, request: Request) -> KeysPublic:
    """Every Ed25519 public key this service has signed certificates with (rotated keys stay listed)."""
    current = signing_key(settings.data_dir).key_id
    rows = session.scalars(select(SigningKeyRecord).order_by(SigningKeyRecord.created_at, SigningKeyRecord.key_id)).all()
    data = [KeyPublic(key_id=r.key_id, algorithm="Ed25519", public_key=r.public_key, public_key_pem=_pem(r.public_key),
                      created_at=r.created_at, current=r.key_id == current) for r in rows]
    return KeysPublic(data=data, count=len(data))
