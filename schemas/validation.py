"""One wording for a pydantic validation error, wherever it is reported
(payloads, parameter files, scenario and map files): `field.path: message`."""
from __future__ import annotations

from pydantic import ValidationError
from pydantic_core import ErrorDetails


def field_error(err: ErrorDetails) -> str:
    """One error of `ValidationError.errors()` as `field.path: message`."""
    return f"{'.'.join(str(p) for p in err['loc']) or '<root>'}: {err['msg']}"


def first_error(exc: ValidationError) -> str:
    """The first problem of `exc` (the one a person fixes first)."""
    return field_error(exc.errors()[0])


def error_summary(exc: ValidationError, limit: int = 3) -> str:
    """Up to `limit` problems of `exc`, joined, with a count of the rest."""
    problems = "; ".join(field_error(err) for err in exc.errors()[:limit])
    more = f" (+{exc.error_count() - limit} more)" if exc.error_count() > limit else ""
    return problems + more
