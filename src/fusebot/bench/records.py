"""Benchmark records on disk: one JSON object per line, appended and flushed as episodes
finish, read back a line at a time and checked, so that a torn or foreign line is counted
and named, never a traceback or dropped in silence."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator
from pathlib import Path

#: Parts of the simulator whose wall time a record's ``timing`` reports.
WORLD_PARTS = ("render", "physics", "rf")
#: The keys of a record's ``timing`` that add up to its ``wall_s``.
WALL_PARTS = ("generate_s", *(f"{p}_s" for p in WORLD_PARTS), "searcher_s", "other_s")

#: What an episode record holds for a summary, by kind ("number": int or float, never a
#: bool; "name": a printable one-line string; "int?": an int or null), and what its
#: result holds when it ran.
RECORD_FIELDS = {"key": "name", "suite": "name", "seed": "int", "group": "name",
                 "index": "int", "policy": "name", "error": "str?", "result": "dict?"}
RESULT_FIELDS = {"success": "bool", "n_actions": "int", "oracle_actions": "int?",
                 "motion_time_s": "number", "planning_time_s": "number", "actions": "list"}
#: What each of a result's actions holds for a summary and the orders picture.
ACTION_FIELDS = {"index": "int", "kind": "name", "holding": "bool", "planning_time_s": "number"}


#: Between a policy and its run's label in a row's name (``fusebot#mine``, ``bench
#: --label mine``): the label never holds it, no policy's name does.
LABEL_MARK = "#"


def row_name(record: dict) -> str:
    """The row an episode record is reported in: its policy, with its run's ``label``
    when it has one (the rows of another setting, ``bench --label``)."""
    label = record.get("label")
    return f"{record['policy']}{LABEL_MARK}{label}" if label else record["policy"]


def split_row(row: str) -> tuple[str, str | None]:
    """(the policy, the label or None) of a row's name (:func:`row_name`)."""
    policy, _, label = row.partition(LABEL_MARK)
    return policy, label or None


def first_difference(a: dict, b: dict) -> tuple[str, object, object] | None:
    """(the setting, its value in ``a``, in ``b``) of the first setting, in name order, two
    configurations (a record's ``config``: nested JSON) give different values; None when
    every setting both hold agrees (one that only one holds, written by another version,
    is not a difference)."""
    flat_a, flat_b = _flat(a), _flat(b)
    differs = sorted(k for k in flat_a.keys() & flat_b.keys() if flat_a[k] != flat_b[k])
    return (differs[0], flat_a[differs[0]], flat_b[differs[0]]) if differs else None


def _flat(tree: dict, prefix: str = "") -> dict[str, object]:
    """``tree`` as {"episode.max_actions": value, ...}."""
    flat = {}
    for k, v in tree.items():
        if isinstance(v, dict):
            flat |= _flat(v, f"{prefix}{k}.")
        else:
            flat[f"{prefix}{k}"] = v
    return flat


def mixed_rows(records: list[dict]) -> list[tuple[str, str, str, tuple[str, object, object]]]:
    """(suite, group, row, the first difference) of each row whose records ran with more
    than one setting (:func:`first_difference` against the row's first record)."""
    first: dict[tuple[str, str, str], dict] = {}
    mixed = {}
    for r in records:
        if not isinstance(r.get("config"), dict):
            continue
        key = (r["suite"], r["group"], row_name(r))
        seen = first.setdefault(key, r["config"])
        if key not in mixed and (difference := first_difference(seen, r["config"])):
            mixed[key] = difference
    return [(*key, difference) for key, difference in mixed.items()]


def read_records(path: Path) -> list[dict]:
    """Every complete record of a JSONL file (a line cut short by a crash is ignored),
    read a line at a time."""
    return [value for value, _ in _lines(path) if isinstance(value, dict)]


def read_episodes(path: Path) -> tuple[list[dict], list[str]]:
    """The episode records of ``path`` a summary can use, and one note per line it cannot
    ("line 7: not JSON (cut short?)", "line 9: no 'policy'"): torn and foreign lines are
    counted and named, never dropped in silence."""
    records, rejected = [], []
    for number, (value, line) in enumerate(_lines(path), start=1):
        problem = _episode_problem(value)
        if problem is None:
            records.append(value)
        elif line.strip():
            rejected.append(f"line {number}: {problem}")
    return records, rejected


#: What :func:`_lines` gives for a line that is not JSON.
_NOT_JSON = object()


def _lines(path: Path) -> Iterator[tuple[object, str]]:
    """(the parsed JSON or ``_NOT_JSON``, the line) of every line of ``path``, streamed."""
    if not path.exists():
        return
    with path.open() as f:
        for line in f:
            try:
                yield json.loads(line), line
            except (json.JSONDecodeError, RecursionError):
                yield _NOT_JSON, line


def _episode_problem(value: object) -> str | None:
    """What keeps a line's ``value`` out of a summary, or None."""
    if value is _NOT_JSON:
        return "not JSON (cut short?)"
    if not isinstance(value, dict):
        return "not an episode record"
    if isinstance(value.get("error"), str):  # a scenario that could not be built: before
        value = {"result": None} | value  # the runner wrote result: null, it had none
    missing = [k for k in RECORD_FIELDS if k not in value]
    if missing:
        return f"no {missing[0]!r} (not an episode record)"
    problem = _mistyped(value, RECORD_FIELDS, "")
    if problem is None and not _is(value.get("label"), "name?"):
        problem = "label is not name or null"
    if problem is None and value["error"] is None:
        if value["result"] is None:
            return "an episode without a result"
        missing = [k for k in RESULT_FIELDS if k not in value["result"]]
        if missing:
            return f"its result has no {missing[0]!r}"
        problem = _mistyped(value["result"], RESULT_FIELDS, "result.")
        if problem is None:
            problem = _actions_problem(value["result"]["actions"])
        parts = value["result"].get("motion_parts_s", {})
        if problem is None and not (isinstance(parts, dict)
                                    and all(_is(v, "number") for v in parts.values())):
            problem = "result.motion_parts_s is not a table of numbers"
        if problem is None:
            problem = _cost_problem(value)
    return problem


def _actions_problem(actions: list) -> str | None:
    """What is wrong with the first faulty one of a result's ``actions``, or None."""
    for number, action in enumerate(actions):
        if not isinstance(action, dict):
            return f"result.actions[{number}] is not an action"
        missing = [k for k in ACTION_FIELDS if k not in action]
        if missing:
            return f"result.actions[{number}] has no {missing[0]!r}"
        problem = _mistyped(action, ACTION_FIELDS, f"result.actions[{number}].")
        if problem is not None:
            return problem
    return None


def _cost_problem(record: dict) -> str | None:
    """What is wrong with an episode's costs (its ``wall_s`` with every part of its
    ``timing``, the build's ``generation``) when it holds them, or None."""
    if "timing" not in record and "generation" not in record:
        return None
    timing = record.get("timing")
    if not (isinstance(timing, dict) and _is(record.get("wall_s"), "number")):
        return "timing needs wall_s, and both their numbers"
    wrong = [k for k in (*WALL_PARTS, "build_s") if not _is(timing.get(k), "number")]
    if wrong:
        return f"timing.{wrong[0]} is not a number"
    generation = record.get("generation", {"attempts": 1})
    if not (isinstance(generation, dict) and _is(generation.get("attempts"), "int")):
        return "generation.attempts is not an int"
    return None


def _mistyped(value: dict, fields: dict[str, str], prefix: str) -> str | None:
    """The first of ``fields`` whose value is not of its kind, said, or None."""
    for name, kind in fields.items():
        if not _is(value[name], kind):
            return f"{prefix}{name} is not {kind.rstrip('?')}{' or null' * kind.endswith('?')}"
    return None


def _is(value: object, kind: str) -> bool:
    """Whether ``value`` is of ``kind`` ("str", "name", "int", "number", "bool", "dict",
    "list", any of them with "?": or None); a bool is never a number."""
    if kind.endswith("?"):
        return value is None or _is(value, kind[:-1])
    if kind == "name":
        return isinstance(value, str) and value.isprintable()
    if kind in ("int", "number"):
        types = int if kind == "int" else (int, float)
        return isinstance(value, types) and not isinstance(value, bool)
    return isinstance(value, {"str": str, "bool": bool, "dict": dict, "list": list}[kind])


def finite_json(value):
    """``value`` (JSON types) with every NaN and infinity as None, so that ``json.dumps``
    writes JSON (``null``) and not JavaScript's ``NaN``."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite_json(v) for v in value]
    return value


def append_record(path: Path, *records: dict) -> None:
    """Append ``records`` to a JSONL file, one line each, flushed to disk before returning."""
    with path.open("a") as fh:
        fh.writelines(json.dumps(finite_json(r), allow_nan=False) + "\n" for r in records)
        fh.flush()
        os.fsync(fh.fileno())


def drop_partial_line(path: Path) -> None:
    """Cut a last line left unfinished by a crash, so appends start on a fresh line."""
    data = path.read_bytes() if path.exists() else b""
    if data and not data.endswith(b"\n"):
        path.write_bytes(data[: data.rfind(b"\n") + 1])
