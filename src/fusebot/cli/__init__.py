"""The ``fusebot`` command line. Thin over the library; heavy imports happen per command.

One module per group of commands (:mod:`fusebot.cli.world`, :mod:`fusebot.cli.bench`,
:mod:`fusebot.cli.rf`) over what they share (:mod:`fusebot.cli.arguments`); this module
builds the parser and runs a command."""

from __future__ import annotations

import argparse
import logging
import os
import sys
import traceback

from fusebot.cli.arguments import (
    DEFAULT_SCENARIO,
    MAX_TAGS,
    POLICY_NAMES,
    READER_NAMES,
    READER_UNIT_NAMES,
    RFID_SETTING_NAMES,
    STDOUT_CLOSED,
    SUITE_NAMES,
    Parser,
    episode_arguments,
    finite_float,
    input_file,
    names_in,
    new_folder,
    non_negative_int,
    number_in,
    one_line,
    one_of,
    output_file,
    output_folder,
    positive_float,
    positive_int,
    row_label,
    settings_arguments,
)
from fusebot.cli.bench import cmd_bench, cmd_report, cmd_rfid_bench
from fusebot.cli.rf import cmd_rf_localize
from fusebot.cli.world import cmd_demo, cmd_map, cmd_record, cmd_scenarios, cmd_scene, cmd_validate
from fusebot.validation import InputError

__all__ = ["POLICY_NAMES", "READER_NAMES", "READER_UNIT_NAMES", "RFID_SETTING_NAMES",
           "SUITE_NAMES", "main"]


def _parser() -> argparse.ArgumentParser:
    p = Parser(prog="fusebot", description="RF-Visual mechanical search.")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="log debug messages, and show an error's traceback")
    sub = p.add_subparsers(dest="command", required=True)
    _world_commands(sub)
    _bench_commands(sub)
    _rf_commands(sub)
    return p


def _world_commands(sub) -> None:
    """scenarios, validate, scene, demo, map, record (:mod:`fusebot.cli.world`)."""
    s = sub.add_parser("scenarios", help="list the bundled scenarios")
    s.set_defaults(func=cmd_scenarios)

    s = sub.add_parser("validate", help="check a scenario or a run configuration (--config) "
                       "and print it with its defaults")
    s.add_argument("file", help="a bundled scenario's name, or a scenario or configuration "
                   "TOML file")
    s.set_defaults(func=cmd_validate)

    s = sub.add_parser("scene", help="build a scenario and write pictures of the scan")
    s.add_argument("--scenario", default=DEFAULT_SCENARIO, help="bundled name or TOML file")
    s.add_argument("--seed", type=non_negative_int, default=None,
                   help="override the seed (default: the scenario's own)")
    s.add_argument("--out", type=output_folder, default="out/scene", help="output folder")
    s.add_argument("--no-noise", action="store_true", help="perfect depth")
    s.set_defaults(func=cmd_scene)

    s = sub.add_parser("demo", help="run one search episode and write a picture per step")
    episode_arguments(s)
    s.add_argument("--out", type=output_folder, default="out/demo", help="output folder")
    s.add_argument("--rrd", type=output_file, default=None, metavar="FILE.rrd",
                   help="also record the episode in 3D for Rerun")
    s.set_defaults(func=cmd_demo)

    s = sub.add_parser("map", help="scan a scenario and write its RF-Visual map (Fig. 3)")
    s.add_argument("--scenario", default=DEFAULT_SCENARIO, help="bundled name or TOML file")
    s.add_argument("--seed", type=non_negative_int, default=None,
                   help="override the seed (default: the scenario's own)")
    s.add_argument("--voxel", type=positive_float, default=0.025, help="voxel size (m)")
    s.add_argument("--out", type=output_folder, default="out/map", help="output folder")
    s.add_argument("--octomap", type=output_file, default=None, metavar="FILE.bt",
                   help="also write the visual map as a binary OctoMap")
    s.add_argument("--rrd", type=output_file, default=None, metavar="FILE.rrd",
                   help="also record the scan and the map for Rerun")
    s.add_argument("--bag", default=None, metavar="DIR",
                   help="replay a rosbag2 recording's scan instead of building a scenario")
    settings_arguments(s)
    s.set_defaults(func=cmd_map)

    s = sub.add_parser("record", help="run one search episode, recording its sensor streams "
                       "as a ROS 2 bag (MCAP)")
    episode_arguments(s)
    s.add_argument("--out", type=new_folder, required=True, metavar="DIR",
                   help="the new bag directory")
    s.set_defaults(func=cmd_record)


def _bench_commands(sub) -> None:
    """bench, report, rfid-bench (:mod:`fusebot.cli.bench`)."""
    s = sub.add_parser("bench", help="policies against each other on a suite of seeded worlds")
    s.add_argument("--suite", default=None, help=f"{one_of(SUITE_NAMES)} (this or --scenarios)")
    s.add_argument("--scenarios", nargs="+", default=None, metavar="FILE.toml",
                   help="your own scenario files instead of a suite: one group per file, "
                        "--episodes seeds from each file's")
    s.add_argument("--episodes", type=positive_int, default=10, help="scenarios per group")
    s.add_argument("--seed", type=non_negative_int, default=0,
                   help="the suite's seed: one seed, one set of worlds")
    s.add_argument("--policies", type=names_in(POLICY_NAMES, "policies"), default=None,
                   help=f"comma-separated, out of {one_of(POLICY_NAMES)} "
                        "(default: the suite's)")
    s.add_argument("--groups", default=None,
                   help="comma-separated: run only these of the suite's groups (each suite's "
                        "are in docs/benchmark.md; default: all)")
    s.add_argument("--workers", type=positive_int, default=1, help="episodes run in parallel")
    s.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="where episodes run: worker processes here, or a Ray cluster")
    s.add_argument("--world-cache", type=output_folder, default=None, metavar="DIR",
                   help="keep every world built in DIR and take it from there on a rerun "
                        "(one file per scenario and version of the world, safe to delete; "
                        "default: $FUSEBOT_WORLD_CACHE, else none)")
    settings_arguments(s)
    s.add_argument("--label", type=row_label, default=None, metavar="NAME",
                   help="run these settings as rows of their own, NAME beside each policy "
                        "in every table (a folder refuses other settings in a row it "
                        "holds)")
    s.add_argument("--out", type=output_folder, default=None,
                   help="output folder (default out/bench/SUITE)")
    s.set_defaults(func=cmd_bench)

    s = sub.add_parser("report", help="rewrite a bench folder's summary and report from its "
                       "records, running nothing")
    s.add_argument("folder", help="a `fusebot bench --out` folder (episodes.jsonl, runs.jsonl)")
    s.set_defaults(func=cmd_report)

    s = sub.add_parser("rfid-bench", help="RFID localization accuracy in random piles")
    s.add_argument("--tags", type=number_in(1, MAX_TAGS, integer=True), default=50,
                   help="tags to localize at least")
    s.add_argument("--seed", type=non_negative_int, default=0, help="the piles' seed")
    s.add_argument("--out", type=output_folder, default="out/rfid-bench", help="output folder")
    s.add_argument("--settings", type=names_in(RFID_SETTING_NAMES, "settings"), default=None,
                   help=f"comma-separated settings to measure, the first counted, out of "
                        f"{one_of(RFID_SETTING_NAMES)} (default: all)")
    s.set_defaults(func=cmd_rfid_bench)


def _rf_commands(sub) -> None:
    """rf localize (:mod:`fusebot.cli.rf`)."""
    rf = sub.add_parser("rf", help="RFID tools for real data").add_subparsers(
        dest="rf_command", required=True)
    s = rf.add_parser("localize", help="localize the tags of a reader log with the arm's poses")
    s.add_argument("--reads", type=input_file, required=True,
                   help="reads CSV (see fusebot.adapters.reader_log)")
    s.add_argument("--poses", type=input_file, required=True,
                   help="antenna pose CSV, on the reader's clock")
    s.add_argument("--units", choices=sorted(READER_UNIT_NAMES), default="impinj",
                   help="the reader's units (default impinj: LLRP)")
    s.add_argument("--free-space", action="store_true", help="no table under the tags")
    s.add_argument("--clock-offset", type=finite_float, default=0.0,
                   help="seconds added to the reader's timestamps")
    s.add_argument("--antenna-offset", type=number_in(-1.0, 1.0, "m"), nargs=3, default=None,
                   metavar=("X", "Y", "Z"), help="antenna in the tool frame, m (tool poses)")
    s.add_argument("--volume", type=finite_float, nargs=6, default=None,
                   metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                   help="where the tags may be, m (default: 0.3 m around the antenna's path, "
                   "from the table to below it)")
    s.add_argument("--out", type=output_file, default=None,
                   help="write the estimates as JSON here")
    s.add_argument("--plot", type=output_file, default=None, metavar="FILE.png",
                   help="draw the antenna's path and the estimates with their ellipses")
    s.set_defaults(func=cmd_rf_localize)


class _Terminated(Exception):
    """SIGTERM, raised where the program is, so it ends as Ctrl-C does."""


def _raise_terminated(signum, frame) -> None:
    raise _Terminated


def _say_error(line: str, verbose: bool) -> None:
    """An error in one line; with ``-v``, the traceback of where it was raised first."""
    if verbose:
        traceback.print_exc()
    print(f"fusebot: error: {line}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run a command; a bad input (an :class:`~fusebot.validation.InputError`, or a file
    that cannot be opened) ends it in one line with exit 2, Ctrl-C with 130 and SIGTERM
    with 143 (records already written are kept; a bench resumes from them). Any other
    error is a bug: its traceback shows."""
    import signal
    import threading

    if hasattr(sys.stdout, "reconfigure"):  # a line as it is printed, also into a pipe
        sys.stdout.reconfigure(line_buffering=True)  # (where a reader that left shows)
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    on_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if on_main_thread else None
    STDOUT_CLOSED.clear()
    try:
        code = args.func(args)
        sys.stdout.flush()  # what is left of a last line: a reader that left shows here
        return 141 if code == 0 and STDOUT_CLOSED.is_set() else code  # its files written
    except KeyboardInterrupt:
        print("fusebot: interrupted (Ctrl-C); what had finished is kept", file=sys.stderr)
        return 130
    except _Terminated:
        print("fusebot: terminated (SIGTERM); what had finished is kept", file=sys.stderr)
        return 143
    except InputError as err:  # bad arguments, settings or files found by the library
        _say_error(one_line(str(err)), args.verbose)
        return 2
    except MemoryError:  # a size no check foresaw: one line, naming what asked for it
        given = " ".join(sys.argv[1:] if argv is None else argv)
        print(f"fusebot: error: out of memory in `fusebot {one_line(given)}`: its scenario, "
              "--config settings or sizes ask for more than this machine has (each setting's "
              "limit: docs/reliability.md)", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `fusebot ... | head`: the reader left, nothing is wrong (a
        # print's; the consoles go quiet instead and the command ends its work, above)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no flush error at exit
        return 141  # what a shell reports for a pipe closed under a writer (128 + SIGPIPE)
    except OSError as err:  # the file it names, when it names one
        what = err.strerror or str(err)
        what += f": {err.filename}" if err.filename else ""
        _say_error(one_line(what), args.verbose)
        return 2
    finally:
        if on_main_thread:
            signal.signal(signal.SIGTERM, previous)
