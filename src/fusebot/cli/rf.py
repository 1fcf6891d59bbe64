"""RFID tools for real data: localize the tags of a reader log (`rf localize`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from fusebot.cli.arguments import make_console
from fusebot.validation import InputError


def cmd_rf_localize(args: argparse.Namespace) -> int:
    from rich.table import Table

    from fusebot.adapters import READER_UNITS, load_reads
    from fusebot.rf import LocalizerConfig, SearchVolume, localize_tags
    from fusebot.rf.localize import check_volume

    units = READER_UNITS[args.units]
    config = LocalizerConfig(table_z_m=None if args.free_space else 0.0,
                             phase_period_rad=units.phase_period_rad)
    if args.volume is not None:  # checked before the logs are read
        try:
            volume = SearchVolume(tuple(args.volume[:3]), tuple(args.volume[3:]))
            check_volume(volume, config)
        except ValueError as err:  # the volume's own words, named as the argument
            raise InputError(f"--volume: {str(err).removeprefix('volume: ')}") from None
    reads, dropped = load_reads(args.reads, args.poses, units, args.clock_offset,
                                args.antenna_offset)
    if args.volume is None:  # under the antenna's path, 0.3 m around it, from the table up
        lo, hi = reads.antenna_m.min(axis=0), reads.antenna_m.max(axis=0)
        volume = SearchVolume((lo[0] - 0.3, lo[1] - 0.3, 0.0),
                              (hi[0] + 0.3, hi[1] + 0.3, max(lo[2] - 0.05, 0.01)))
        check_volume(volume, config, "volume (0.3 m around the antenna's path in the pose log)")
    loc = localize_tags(reads, volume, config=config)
    rows = [_estimate_json(est) for est in loc.estimates.values()]
    console = make_console()
    model = "free space" if args.free_space else "a table at z = 0"
    console.print(f"{len(reads)} reads of {len(rows)} tags ({dropped} outside the pose log's "
                  f"span dropped), localized in {model}")
    table = Table()
    line = any(row["line"] for row in rows)
    columns = ["EPC", "x, y, z (cm)", "std (cm), largest last", "quality", "reads"]
    for column in columns + ["along, from line (cm) +- std"] * line:
        table.add_column(column)
    def cm(values, sep, digits):
        return "-" if values is None else sep.join(
            "unobservable" if v is None else f"{v * 100:.{digits}f}" for v in values)

    for row in rows:
        cells = [row["epc"], cm(row["position_m"], ", ", 1), cm(row["std_m"], " / ", 2),
                 row["quality"] + (f": {row['reason']}" if row["reason"] else "")
                 + (f", on the volume's {' '.join(row['at_bounds'])}" if row["at_bounds"]
                    else ""),
                 str(row["n_reads"])]
        if line:
            ring = row["line"]
            cells.append("-" if ring is None else
                         f"{cm([ring['along_m'], ring['radius_m']], ', ', 1)} +- "
                         f"{cm(ring['std_m'], ' / ', 2)}")
        table.add_row(*cells)
    console.print(table)
    if line:
        console.print("along a straight-line scan the angle around the line is unobservable: "
                      "the tag is on the ring of that radius")
    if args.out:
        result = {"tags": rows, "dropped_reads": dropped, "free_space": args.free_space,
                  "volume_m": [volume.lower_m, volume.upper_m]}
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)  # as every other --out
        Path(args.out).write_text(json.dumps(result, indent=2))
        console.print(f"wrote {args.out}")
    if args.plot:
        from fusebot.viz import save_tag_figure

        save_tag_figure(reads.antenna_m, list(loc.estimates.values()), Path(args.plot),
                        (volume.lower_m, volume.upper_m))
        console.print(f"wrote {args.plot}")
    return 0


def _estimate_json(est) -> dict:
    """A :class:`~fusebot.rf.TagEstimate` as plain JSON types (meters, radians)."""
    import numpy as np

    def plain(a):
        return None if a is None else np.asarray(a).tolist()

    def finite(std):  # an unobservable direction's std (inf) as null
        return None if not np.isfinite(std) else float(std)

    ring = est.line
    return {"epc": est.epc, "quality": est.quality.value, "reason": est.reason,
            "n_reads": est.n_reads, "residual_rad": est.residual_rad,
            "position_m": plain(est.position_m),
            "std_m": None if est.std_m is None else [finite(v) for v in est.std_m],
            "axes": [{"direction": plain(ax.direction), "std_m": finite(ax.std_m),
                      "quality": ax.quality.value} for ax in est.axes],
            "covariance_m2": plain(est.covariance_m2),
            "unobservable": plain(est.unobservable),
            "line": None if ring is None else {
                "origin_m": plain(ring.origin_m), "direction": plain(ring.direction),
                "along_m": ring.along_m, "radius_m": ring.radius_m,
                "std_m": plain(ring.std_m), "covariance_m2": plain(ring.covariance_m2)},
            "at_bounds": list(est.at_bounds)}
