"""The single encode/decode path for every message: JSON text, validated by
the pydantic model. JSON because it is readable on the wire, has a schema
language any other language can generate code from, and is what Foxglove
reads in MCAP recordings ("json" message encoding, "jsonschema" schemas)."""
from __future__ import annotations

from typing import TypeVar

from pydantic import BaseModel, ValidationError

from schemas.validation import error_summary

M = TypeVar("M", bound=BaseModel)


class WireError(ValueError):
    """A payload that is not a valid message of the expected type."""


def encode(message: BaseModel) -> bytes:
    return message.model_dump_json().encode()


def decode(model: type[M], payload: bytes) -> M:
    try:
        return model.model_validate_json(payload)
    except ValidationError as exc:
        raise WireError(f"invalid {model.__name__}: {error_summary(exc)}") from None
