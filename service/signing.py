"""The service's secrets on disk (the blind-data seed, the Ed25519 signing key) and signatures over RFC 8785 JSON.

Both secrets live in the data directory, mode 0600, and are created race-free: the content is written to a
private temporary file opened with O_CREAT | O_EXCL, then published under its name with link(2), which fails
when another process published first; the loser reads the winner's file.  So processes started at once on a
fresh data directory agree on one secret and one key, and nobody ever reads a half-written file.

A signed document is ``{"certificate": {...}, "signature": {"algorithm": "Ed25519", "key_id", "value"}}``; the
signature is over the RFC 8785 (JSON Canonicalization Scheme) form of the ``certificate`` member, UTF-8.
The key id is the first 16 hex digits of the SHA-256 of the raw 32-byte public key.
"""
from __future__ import annotations

import base64
import hashlib
import os
import secrets
from dataclasses import dataclass
from pathlib import Path

import rfc8785
from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey

__all__ = ["canonical", "create_exclusive", "read_or_create", "SigningKey", "signing_key", "rotate_signing_key",
           "published_keys", "key_id_of", "sign_document", "verify_document", "SIGNING_KEY_FILE", "PUBLIC_KEYS_DIR"]

SIGNING_KEY_FILE = "signing_key.pem"
PUBLIC_KEYS_DIR = "public_keys"
ALGORITHM = "Ed25519"


def canonical(obj) -> bytes:
    """RFC 8785 canonical JSON, UTF-8."""
    return rfc8785.dumps(obj)


def _private_dir(path: Path) -> None:
    if not path.exists():
        path.mkdir(parents=True, exist_ok=True, mode=0o700)


def create_exclusive(path: Path, content: bytes, mode: int = 0o600) -> bool:
    """Publish ``content`` at ``path`` unless a file is already there; True when this call created it."""
    path = Path(path)
    _private_dir(path.parent)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(content)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        try:
            os.link(tmp, path)
            return True
        except FileExistsError:
            return False
    finally:
        os.unlink(tmp)


def read_or_create(path: Path, make) -> bytes:
    """The content of ``path``, created from ``make()`` (bytes) if absent, race-free across processes."""
    path = Path(path)
    try:
        return path.read_bytes()
    except FileNotFoundError:
        create_exclusive(path, make())
        return path.read_bytes()


def key_id_of(public_raw: bytes) -> str:
    return hashlib.sha256(public_raw).hexdigest()[:16]


@dataclass(frozen=True)
class SigningKey:
    private: Ed25519PrivateKey
    public_raw: bytes

    @property
    def key_id(self) -> str:
        return key_id_of(self.public_raw)

    @property
    def public_b64(self) -> str:
        return base64.b64encode(self.public_raw).decode()

    def public_pem(self) -> str:
        return self.private.public_key().public_bytes(serialization.Encoding.PEM,
                                                      serialization.PublicFormat.SubjectPublicKeyInfo).decode()


def _new_private_pem() -> bytes:
    return Ed25519PrivateKey.generate().private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                                      serialization.NoEncryption())


def _load(pem: bytes) -> SigningKey:
    private = serialization.load_pem_private_key(pem, password=None)
    if not isinstance(private, Ed25519PrivateKey):
        raise ValueError("the signing key file does not hold an Ed25519 key")
    raw = private.public_key().public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)
    return SigningKey(private, raw)


def _publish_public(data_dir: Path, key: SigningKey) -> None:
    path = Path(data_dir) / PUBLIC_KEYS_DIR / f"{key.key_id}.pem"
    if not path.exists():
        create_exclusive(path, key.public_pem().encode(), mode=0o644)


def signing_key(data_dir: Path) -> SigningKey:
    """The current signing key of this data directory, created on first use (0600, beside the secret)."""
    key = _load(read_or_create(Path(data_dir) / SIGNING_KEY_FILE, _new_private_pem))
    _publish_public(data_dir, key)
    return key


def rotate_signing_key(data_dir: Path) -> SigningKey:
    """Replace the current signing key by a new one (atomically); the old public key stays published."""
    data_dir = Path(data_dir)
    signing_key(data_dir)       # the current key exists and is published before it is replaced
    pem = _new_private_pem()
    new = _load(pem)
    _publish_public(data_dir, new)
    tmp = data_dir / f".{SIGNING_KEY_FILE}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(pem)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, data_dir / SIGNING_KEY_FILE)
    return new


def published_keys(data_dir: Path) -> dict[str, str]:
    """key id → base64 raw public key, for every key this data directory has signed with."""
    out = {}
    for p in sorted((Path(data_dir) / PUBLIC_KEYS_DIR).glob("*.pem")):
        pub = serialization.load_pem_public_key(p.read_bytes())
        raw = pub.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)
        out[key_id_of(raw)] = base64.b64encode(raw).decode()
    return out


def sign_document(content: dict, key: SigningKey) -> dict:
    """``{"certificate": content, "signature": {...}}`` signed over the RFC 8785 form of ``content``."""
    sig = key.private.sign(canonical(content))
    return {"certificate": content,
            "signature": {"algorithm": ALGORITHM, "key_id": key.key_id,
                          "signed": "the RFC 8785 (JSON Canonicalization Scheme) form of the 'certificate' member, "
                                    "UTF-8",
                          "value": base64.b64encode(sig).decode()}}


def verify_document(doc: dict, public_b64: str) -> bool:
    """Whether the signature of a signed document holds for the base64 raw Ed25519 public key."""
    try:
        sig = doc["signature"]
        if sig.get("algorithm") != ALGORITHM:
            return False
        pub = Ed25519PublicKey.from_public_bytes(base64.b64decode(public_b64, validate=True))
        pub.verify(base64.b64decode(sig["value"], validate=True), canonical(doc["certificate"]))
        return True
    except (InvalidSignature, KeyError, TypeError, ValueError, rfc8785.CanonicalizationError):
        return False
