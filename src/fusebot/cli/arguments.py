"""What the command line's commands share: the parser that refuses bad input in one
line, the argument types, the names it offers without importing the simulator, the
episode and settings arguments, and the Rich console."""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import threading
from functools import partial
from pathlib import Path

from fusebot.bench.policy_names import POLICY_NAMES
from fusebot.validation import InputError


class Parser(argparse.ArgumentParser):
    """Bad arguments in one line, naming the argument (the usage is in ``--help``); no
    abbreviated options (``--su`` is not ``--suite``)."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, allow_abbrev=False, **kwargs)

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {one_line(message)}\n")


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's default in its help, unless it has none or its help names it."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        none = any(action.default is v for v in (None, False, argparse.SUPPRESS))
        if none or "default" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


#: Set once standard output's reader has left (``| head``): the consoles go quiet, the
#: command writes its files as it would have, and :func:`fusebot.cli.main` ends with 141.
STDOUT_CLOSED = threading.Event()


def make_console():
    """A Rich console that goes quiet when the reader of standard output leaves (Rich's
    own exits with 1 there, before the command has written its files). Piped or written
    to a file, it is as wide as its tables need: Rich would cut them to 80 columns (EPCs
    and item names cut short)."""
    from rich.console import Console

    class QuietOnceClosed(Console):
        def on_broken_pipe(self) -> None:
            self.quiet = True
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            STDOUT_CLOSED.set()

    console = QuietOnceClosed()
    return console if console.is_terminal else QuietOnceClosed(width=1000)


def one_line(text: str) -> str:
    """``text`` with its line breaks shown, not taken (a message quoting user input)."""
    return text.replace("\r", "\\r").replace("\n", "\\n")


#: The scenario of ``demo``, ``record``, ``scene`` and ``map`` unless told otherwise.
DEFAULT_SCENARIO = "paper-2piles-20"
#: The most episodes per group ``fusebot bench`` takes: its jobs are drawn before it starts,
#: and 10,000 episodes of a policy are about two days of this machine.
MAX_EPISODES = 10_000
#: The most tags ``fusebot rfid-bench --tags`` localizes (about 1,000 pile sets).
MAX_TAGS = 10_000
#: Local worker processes ``fusebot bench --workers`` starts per core of the machine at
#: most (each holds a world; more only queue).
WORKERS_PER_CORE = 4
#: The world's reader models (fusebot.sim.reader.READERS, the default first), for
#: ``--reader``; kept here so that parsing imports no simulator.
READER_NAMES = ("fcc", "etsi", "idealized")
#: The benchmark's suites (fusebot.bench.suites.SUITES), for ``--help``; kept here for the
#: same reason.
SUITE_NAMES = ("table1", "table1-tagged", "complexity", "num-tags", "tag-distance",
               "policy-ablation", "multi-target", "faults", "soft-items")
#: The RF bench's settings (fusebot.bench.rfid.SETTINGS), for ``rfid-bench --settings``.
RFID_SETTING_NAMES = ("fcc", "idealized", "etsi", "fcc-pi", "fcc-relock", "fcc-noise-0.1",
                      "index-by-material", "index-1.5", "constant-reflection",
                      "reflected-delay", "tag-orientation", "tag-coupling", "item-multipath",
                      "fcc-line", "fcc-line-far", "fcc-line-short", "fcc-line-multipath",
                      "etsi-line", "fcc-rf-loop", "fcc-edge-square")
#: Reader unit conventions ``fusebot rf localize --units`` accepts (fusebot.adapters).
READER_UNIT_NAMES = ("impinj", "impinj-etsi", "thingmagic", "si")
#: The top-level keys of a run configuration (fusebot.bench.config.CONFIG_KEYS), so that
#: ``validate`` tells a configuration from a scenario before it imports the library.
CONFIG_KEYS = frozenset({"reader", "reader_model", "episode", "perception", "channel",
                         "depth_noise", "motion", "faults"})


def is_config_file(path: str) -> bool:
    """Whether the file at ``path`` reads as a run configuration (a TOML file with one of
    :data:`CONFIG_KEYS` at its top), not a scenario; False for anything else."""
    from fusebot.validation import read_toml

    try:
        return bool(CONFIG_KEYS & set(read_toml(path, "config")))
    except (OSError, ValueError):
        return False


def one_of(names: tuple[str, ...]) -> str:
    """``names`` as a help text: "a, b or c"."""
    return f"{', '.join(names[:-1])} or {names[-1]}"


def names_in(known: tuple[str, ...], field: str, *, one: bool = False):
    """An argparse type: comma-separated names out of ``known`` (``one``: a single name),
    refused while parsing, before the command imports the simulator."""
    from fusebot.validation import parse_names

    def parse(text: str) -> str:
        try:
            names = parse_names(text, field, known)
        except ValueError as err:
            raise argparse.ArgumentTypeError(str(err).removeprefix(f"{field}: ")) from None
        if one and len(names) > 1:
            raise argparse.ArgumentTypeError(f"one name, got {text!r}")
        return text

    return parse


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return value


def positive_float(text: str) -> float:
    value = finite_float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def output_folder(text: str) -> str:
    """A folder the command may write into: not a file, under a writable folder (made
    when the command writes)."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
    _check_writable_ancestor(path, path)
    return text


def new_folder(text: str) -> str:
    """A folder the command makes (a ROS 2 bag): it must not exist yet."""
    if Path(text).exists():
        raise argparse.ArgumentTypeError(f"{text} exists; the bag is a new folder")
    return output_folder(text)


def input_file(text: str) -> str:
    """A file the command reads: there, and not a folder (what it holds is checked when
    it is read)."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, not a file")
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"no such file {text!r}")
    return text


def output_file(text: str) -> str:
    """A file the command may write: not a folder, under a writable folder (made when the
    command writes)."""
    path = Path(text)
    if path.is_dir() or text.endswith(("/", "\\")):
        raise argparse.ArgumentTypeError(f"{text} is a folder, not a file")
    _check_writable_ancestor(path.parent, path)
    return text


def _check_writable_ancestor(folder: Path, target: Path) -> None:
    """``folder``'s nearest existing ancestor (itself included) is a folder we may write
    in, so that ``target`` can be made there."""

    ancestor = folder
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise argparse.ArgumentTypeError(f"{ancestor} is a file: {target} cannot be made")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{ancestor} is not writable")


def _int_at_least(low: int, text: str) -> int:
    """``text`` as an integer of at least ``low`` (an argparse type, by :func:`partial`)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"must be >= {low}, got {value}")
    return value


positive_int = partial(_int_at_least, 1)
non_negative_int = partial(_int_at_least, 0)


def number_in(low: float, high: float, unit: str = "", integer: bool = False):
    """An argparse type: a finite number (an integer, with ``integer``) in [low, high]."""

    def parse(text: str) -> float:
        value = _int_at_least(low, text) if integer else finite_float(text)
        if not low <= value <= high:
            unit_text = f" {unit}" if unit else ""
            raise argparse.ArgumentTypeError(f"must be in [{low:g}, {high:g}]{unit_text}, "
                                             f"got {text}")
        return value

    return parse


#: What ``bench --label`` takes: a name that stands in a record's key and a report's row.
ROW_LABEL = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,39}")


def row_label(text: str) -> str:
    """A run's label for its rows (an argparse type): letters, digits, '.', '_', '-', at
    most 40, starting with a letter or digit."""
    if not ROW_LABEL.fullmatch(text):
        raise argparse.ArgumentTypeError(f"a name of letters, digits, '.', '_' or '-' (at most "
                                         f"40, the first a letter or digit), got {text!r}")
    return text


def target_list(text: str) -> list[dict]:
    """``KIND[:tagged],KIND...`` as the scenario's ``targets`` (an argparse type; the kinds
    are checked with the scenario)."""
    targets = []
    for part in text.split(","):
        kind, _, tag = part.strip().partition(":")
        if not kind or tag not in ("", "tagged"):
            raise argparse.ArgumentTypeError(f"expected KIND or KIND:tagged, got {part!r}")
        targets.append({"kind": kind, "tagged": tag == "tagged"})
    return targets


def episode_arguments(s: argparse.ArgumentParser) -> None:
    """The arguments of one simulated episode: scenario, seed, targets, policy, reader."""
    s.add_argument("--scenario", default=DEFAULT_SCENARIO, help="bundled name or TOML file")
    s.add_argument("--seed", type=non_negative_int, default=None,
                   help="override the seed (default: the scenario's own)")
    s.add_argument("--targets", type=target_list, default=None, metavar="KIND,KIND",
                   help="search for an order of these targets instead of the scenario's "
                        "(up to 3; KIND:tagged for a tagged one)")
    s.add_argument("--policy", type=names_in(POLICY_NAMES, "policy", one=True),
                   default="fusebot", help=one_of(POLICY_NAMES))
    s.add_argument("--rig", choices=("sim", "loopback"), default="sim",
                   help="sim: the searcher calls the world; loopback: the world behind the "
                        "real drivers (its camera through the RealSense SDK, its RF through "
                        "an LLRP reader emulator over TCP)")
    settings_arguments(s)


def settings_arguments(s: argparse.ArgumentParser) -> None:
    """The run's settings: the world's reader and a configuration file."""
    s.add_argument("--reader", choices=READER_NAMES, default=None,
                   help="the world's RFID reader (default fcc: a hopping commercial reader)")
    s.add_argument("--config", type=input_file, default=None, metavar="FILE.toml",
                   help="every other setting (fusebot.bench.config), e.g. the localizer's")


def run_config(args: argparse.Namespace, *workspaces):
    """The run's settings: ``--config``'s file (default: the benchmark's), its reader
    replaced by ``--reader`` when given; the sizes they give the search checked on every
    one of the ``workspaces`` the run will map, before any world is built
    (:func:`check_search_sizes`)."""
    import dataclasses

    config = checked_config(args.config, *workspaces)
    return config if args.reader is None else dataclasses.replace(config, reader=args.reader)


def checked_config(path: str | None, *workspaces):
    """The run settings of the configuration file at ``path`` (None: the benchmark's), the
    sizes they give the search checked on each of the ``workspaces``
    (:func:`check_search_sizes`)."""
    from fusebot.bench.config import RunConfig, load_config

    config = load_config(path) if path else RunConfig()
    for workspace in workspaces:
        check_search_sizes(workspace, config.episode.voxel_size_m, "[episode] voxel_size_m",
                           config.episode.localizer)
    return config


def check_search_sizes(workspace, voxel_size_m: float, voxel_name: str, localizer=None) -> None:
    """Refuse a search whose grids over ``workspace`` would be too large, before anything is
    built: the voxel map's at ``voxel_size_m`` (the argument or field ``voxel_name``) and,
    given ``localizer`` (a :class:`~fusebot.rf.LocalizerConfig`), its hologram search over
    the same box."""
    from fusebot.geometry import workspace_grid

    try:
        workspace_grid(workspace, voxel_size_m)
    except ValueError as err:
        raise InputError(f"{voxel_name}: {err}") from None
    if localizer is not None:
        from fusebot.rf import SearchVolume
        from fusebot.rf.localize import check_volume

        check_volume(SearchVolume.above(workspace), localizer,
                     "[episode.localizer] coarse_step_m: the workspace")
