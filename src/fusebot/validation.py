"""Messages for input that fails validation: one line naming the field."""

from __future__ import annotations

import tomllib
from pathlib import Path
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


def read_text(path: str | Path, field: str, error: type[ValueError] = ValueError) -> str:
    """The UTF-8 text of the file at ``path`` (newlines as they are); ``error`` naming
    ``field`` and the path for a missing file, a folder, or bytes that are not text."""
    path = Path(path)
    if path.is_dir():
        raise error(f"{field}: {str(path)!r} is a folder, not a file")
    if not path.is_file():
        raise error(f"{field}: no such file {str(path)!r}")
    data = path.read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise error(f"{field}: {str(path)!r} is not a text file (byte 0x{data[err.start]:02x} "
                    f"at {err.start} is not UTF-8)") from None


def read_toml(path: str | Path, field: str, error: type[ValueError] = ValueError) -> dict:
    """The TOML file at ``path``, parsed (:func:`read_text`; ``error`` for one that is not
    valid TOML, naming it)."""
    try:
        return tomllib.loads(read_text(path, field, error))
    except tomllib.TOMLDecodeError as err:
        raise error(f"{path}: not valid TOML ({err})") from None
