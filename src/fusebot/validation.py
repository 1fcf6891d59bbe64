"""Messages for files that fail validation: one line naming the field."""

from __future__ import annotations

from pydantic import ValidationError


def first_error(err: ValidationError) -> str:
    """The first error pydantic found, in one line: ``field.path: message``."""
    e = err.errors()[0]
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden":
        msg = "unknown field"
    if not e["loc"]:  # a model-level check: its message already starts with the field
        return msg
    return f"{'.'.join(str(p) for p in e['loc'])}: {msg}"
