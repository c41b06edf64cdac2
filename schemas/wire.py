"""The single encode/decode path for every message: JSON text, validated by
the pydantic model. JSON because it is readable on the wire, has a schema
language any other language can generate code from, and is what Foxglove
reads in MCAP recordings ("json" message encoding, "jsonschema" schemas)."""
from __future__ import annotations

from typing import TypeVar

from pydantic import BaseModel, ValidationError

from schemas.validation import error_summary

M = TypeVar("M", bound=BaseModel)


# A message's JSON is a few hundred bytes (a scan: about 9 KB); 64 KiB leaves room for growth.
DEFAULT_MAX_PAYLOAD_BYTES = 64 * 1024


class WireError(ValueError):
    """A payload that is not a valid message of the expected type."""


def encode(message: BaseModel) -> bytes:
    return message.model_dump_json().encode()


def decode(model: type[M], payload: bytes) -> M:
    """The message in `payload`; WireError if it is not a valid `model`. A payload
    larger than the type's `max_payload_bytes` is refused unread: parsing a
    megabyte of JSON would stall the receiver and bloat its memory."""
    limit = getattr(model, "max_payload_bytes", DEFAULT_MAX_PAYLOAD_BYTES)
    if len(payload) > limit:
        raise WireError(f"invalid {model.__name__}: {len(payload)} bytes, more than its limit of {limit}")
    try:
        return model.model_validate_json(payload)
    except ValidationError as exc:
        raise WireError(f"invalid {model.__name__}: {error_summary(exc)}") from None
