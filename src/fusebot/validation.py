"""Input that fails validation, in one line naming the field: pydantic's errors, names
out of a list, input files, and every setting's range (:func:`ranged`,
:func:`check_ranges`)."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the command line checks names without importing pydantic
    from pydantic import ValidationError


class InputError(ValueError):
    """Input that cannot be used: an argument, a setting, a file or a device's message.
    Its one-line message names the field; the command line prints it and exits 2, where
    any other error is a bug and shows its traceback. The project's own input errors
    (:class:`~fusebot.sim.scenario.ScenarioError`, :class:`~fusebot.bench.config.ConfigError`,
    ...) are kinds of it; a ValueError, so ``except ValueError`` still catches them."""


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
    """``names`` (a sequence of str), each out of ``known``, as a list; InputError names
    ``field`` and the unknown, empty or repeated one (``text``: what the user typed, for
    the message; default the names joined by commas)."""
    names = list(names)
    text = ",".join(names) if text is None else text
    if not any(names):
        raise InputError(f"{field}: give at least one name")
    if not all(names):
        raise InputError(f"{field}: an empty name in {text!r}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise InputError(f"{field}: {repeated[0]!r} given twice")
    for n in names:
        if n not in known:
            raise InputError(f"{field}: unknown {n!r}; choose from {', '.join(known)}")
    return names


def read_text(path: str | Path, field: str, error: type[InputError] = InputError) -> str:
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


def read_toml(path: str | Path, field: str, error: type[InputError] = InputError) -> dict:
    """The TOML file at ``path``, parsed (:func:`read_text`; ``error`` for one that is not
    valid TOML, naming it)."""
    try:
        return tomllib.loads(read_text(path, field, error))
    except tomllib.TOMLDecodeError as err:
        raise error(f"{path}: not valid TOML ({err})") from None


@dataclass(frozen=True)
class Range:
    """Where a setting's values may lie: from ``low`` to ``high`` (None: no bound that
    side; ``*_open``: the bound itself refused), in ``unit``; ``why``, a few words for a
    bound that is not the quantity's own (the hardware's, what the search needs)."""

    low: float | None = None
    high: float | None = None
    unit: str = ""
    low_open: bool = False
    high_open: bool = False
    why: str = ""

    def holds(self, value: float) -> bool:
        above = self.low is None or (value > self.low if self.low_open else value >= self.low)
        below = self.high is None or (value < self.high if self.high_open else value <= self.high)
        return math.isfinite(value) and above and below

    def text(self) -> str:
        """The range as a message says it: "in [0.01, 2] m/s (why)", "> 0 m", ">= 1"."""
        unit = f" {self.unit}" if self.unit else ""
        if self.low is not None and self.high is not None:
            span = (f"in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}"
                    f"{')' if self.high_open else ']'}{unit}")
        elif self.low is not None:
            span = f"{'>' if self.low_open else '>='} {self.low:g}{unit}"
        else:
            span = f"{'<' if self.high_open else '<='} {self.high:g}{unit}"
        return span + (f" ({self.why})" if self.why else "")


#: The key of a dataclass field's metadata that holds its :class:`Range`.
RANGE = "range"
#: :func:`ranged`'s default for a field without one (it must be given).
REQUIRED = dataclasses.MISSING


def ranged(default, low: float | None = None, high: float | None = None, *, unit: str = "",
           low_open: bool = False, high_open: bool = False, why: str = ""):
    """A dataclass field of ``default`` (:data:`REQUIRED`: none) whose values (each value,
    for a tuple; None is let through for an optional setting) must lie in the
    :class:`Range` the other arguments give; :func:`check_ranges` checks them."""
    bound = Range(low, high, unit, low_open, high_open, why)
    return dataclasses.field(default=default, metadata={RANGE: bound})


def check_ranges(settings) -> None:
    """Refuse a field of the dataclass instance ``settings`` outside its :func:`ranged`
    range: InputError "name: must be in [low, high] unit (why), got value" (a NaN, an
    infinity or a boolean is never in range)."""
    for f in dataclasses.fields(settings):
        bound = f.metadata.get(RANGE)
        value = getattr(settings, f.name)
        if bound is None or value is None:
            continue
        values = value if isinstance(value, tuple) else (value,)
        if not all(isinstance(v, int | float) and not isinstance(v, bool) and bound.holds(v)
                   for v in values):
            each = "each " if isinstance(value, tuple) else ""
            raise InputError(f"{f.name}: {each}must be {bound.text()}, got {value}")
