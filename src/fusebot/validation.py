"""Messages for input that fails validation: one line naming the field."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the command line checks names without importing pydantic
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


def parse_names(text: str, field: str, known) -> list[str]:
    """Comma-separated names out of ``known``, checked (:func:`check_names`)."""
    return check_names([n.strip() for n in text.split(",")], field, known, text)


def check_names(names, field: str, known, text: str | None = None) -> list[str]:
    """``names`` (a sequence of str), each out of ``known``, as a list; ValueError names
    ``field`` and the unknown, empty or repeated one (``text``: what the user typed, for
    the message; default the names joined by commas)."""
    names = list(names)
    text = ",".join(names) if text is None else text
    if not any(names):
        raise ValueError(f"{field}: give at least one name")
    if not all(names):
        raise ValueError(f"{field}: an empty name in {text!r}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"{field}: {repeated[0]!r} given twice")
    for n in names:
        if n not in known:
            raise ValueError(f"{field}: unknown {n!r}; choose from {', '.join(known)}")
    return names
