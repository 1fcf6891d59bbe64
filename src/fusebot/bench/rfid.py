"""The RFID localization benchmark: random piles, the search's scan, error against truth.

Every pile set is scanned once per *setting*: a reader model of the world
(:data:`~fusebot.sim.reader.READERS`; the default world's is ``fcc``) and a world variant
(:data:`SETTINGS`), each with a fresh channel draw.

The same reads are localized twice: with the overburden the scan's frames saw (what the
search uses) and in free space (the pile ignored), so the gain is measured, not assumed.
Every tag placed counts in ``read_fraction``; errors are over tags that gave an estimate
(quality ok or ambiguous). A tag is *occluded* when the straight path from it to the
antenna crosses an item (its own included) at every scan waypoint. Each tag's mounting
face is reported as top, side or bottom, by its outward normal in the world when scanned.
"""

from __future__ import annotations

import dataclasses
import json
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fusebot.bench.provenance import provenance
from fusebot.geometry import SCAN_HEIGHT_M, SCAN_INSET_M, pose_look_down, square_scan_poses
from fusebot.rf import EFFECTIVE_INDEX, LocalizerConfig, Quality, SearchVolume, localize_tags
from fusebot.robot import RFIDReads
from fusebot.search import run_scan
from fusebot.search.scan import scan_overburden
from fusebot.sim.reader import READERS, ReaderModel
from fusebot.sim.rf_channel import ChannelConfig, RFChannel, tag_face_normal, tag_pose_m
from fusebot.sim.robot import SimRobot
from fusebot.sim.scenario import Scenario
from fusebot.sim.world import World
from fusebot.validation import InputError, check_names

#: The settings every pile set is scanned in: name -> (what it is, reader model name,
#: changes to the world's ChannelConfig, changes to the reader). The first is the default
#: world's.
SETTINGS: dict[str, tuple[str, str, dict, dict]] = {
    "fcc": ("the default world: FCC hopping reader", "fcc", {}, {}),
    "idealized": ("all 16 channels over 860-960 MHz every 2 cm (the world before)",
                  "idealized", {}, {}),
    "etsi": ("ETSI hopping reader: 4 channels, 4 s dwell", "etsi", {}, {}),
    "fcc-pi": ("FCC reader reporting phase modulo pi (the localizer told so)", "fcc", {},
               {"phase_period_rad": np.pi}),
    "fcc-relock": ("FCC reader with a new phase offset on every hop (the localizer told so)",
                   "fcc", {}, {"per_hop_offsets": True}),
    "fcc-noise-0.1": ("FCC reader, phase noise floor 0.1 rad", "fcc", {},
                      {"phase_noise_floor_rad": 0.1}),
    "index-by-material": ("each kind's index by its material, 1.05 (foam) to 1.6 (rubber)",
                          "fcc", {"occluder_index": None}, {}),
    "index-1.5": ("every item of index 1.5 (solid plastic)", "fcc", {"occluder_index": 1.5}, {}),
    "constant-reflection": ("table reflection -0.3 at every angle (the world before; the fit "
                            "still assumes a dielectric)", "fcc", {"table_permittivity": None},
                            {}),
    "reflected-delay": ("the table-bounced path delayed by the items too", "fcc",
                        {"reflected_path_delay": True}, {}),
    "tag-orientation": ("tag phase 0.5 rad from broadside to grazing", "fcc",
                        {"tag_orientation_phase_rad": 0.5}, {}),
    "tag-coupling": ("tags within 10 cm re-radiate (1 cm effective length)", "fcc",
                     {"tag_coupling_m": 0.01}, {}),
    "item-multipath": ("every item re-radiates (3 mm; metal and liquid 3 cm)", "fcc",
                       {"item_scatter_m": 0.003, "metal_scatter_m": 0.03}, {}),
    "fcc-line": ("the default world read along one straight line over the workspace's middle "
                 "(errors and stds in the line's coordinates)", "fcc", {}, {}),
    "fcc-line-far": ("the line 0.4 m higher (1 m above the table): the curvature of the phase "
                     "profile weaker", "fcc", {}, {}),
    "fcc-line-short": ("a 0.3 m line: a short aperture", "fcc", {}, {}),
    "fcc-line-multipath": ("the line, with every item re-radiating and the tag's phase "
                           "turning with its orientation", "fcc",
                           {"item_scatter_m": 0.003, "metal_scatter_m": 0.03,
                            "tag_orientation_phase_rad": 0.5}, {}),
    "etsi-line": ("the line read by the ETSI reader: 4 channels", "etsi", {}, {}),
    "fcc-rf-loop": ("the default world, the scan ending with an RF-only loop around the "
                    "workspace's edges (about 18 s more motion)", "fcc", {}, {}),
    "fcc-edge-square": ("the default world, the camera's square 5 cm in from the edges, not "
                        "15: a wider aperture on the camera's own path", "fcc", {}, {}),
}


@dataclass(frozen=True)
class LinePass:
    """A straight pass of the antenna along x through the workspace's center.

    Attributes:
        height_m: the camera's height above the table (the antenna rides with it).
        length_m: the pass's length; None: the workspace's, less 0.1 m at each end.
    """

    height_m: float = SCAN_HEIGHT_M
    length_m: float | None = None


#: The settings whose reads come from a straight line (the frames, for the overburden,
#: still from the search's scan), and their lines.
LINE_SCANS: dict[str, LinePass] = {
    "fcc-line": LinePass(), "fcc-line-far": LinePass(height_m=SCAN_HEIGHT_M + 0.4),
    "fcc-line-short": LinePass(length_m=0.3), "fcc-line-multipath": LinePass(),
    "etsi-line": LinePass(),
}
#: The settings whose scan ends with the RF-only loop (``run_scan(rf_loop=True)``), and
#: those whose camera square lies another distance in from the edges, meters.
RF_LOOP_SETTINGS = frozenset({"fcc-rf-loop"})
SCAN_INSETS = {"fcc-edge-square": 0.05}
#: The localizers compared on the same reads: name -> effective index of the overburden
#: (None: free space, the pile ignored).
LOCALIZERS: dict[str, float | None] = {"overburden": EFFECTIVE_INDEX, "free_space": None}
MOUNT_FACES = ("top", "side", "bottom")


def bench_scenario(seed: int, world_index: int) -> Scenario:
    """Pile set ``world_index`` of the benchmark with ``seed``: 3 piles, 30 distractors of
    which 10 are tagged."""
    return Scenario(name="rfid-bench", piles=3, distractors=30, tagged_distractors=10,
                    seed=seed * 1000 + world_index)


def setting(name: str) -> tuple[ChannelConfig, ReaderModel]:
    """The world's channel and reader of setting ``name`` (a key of :data:`SETTINGS`)."""
    _, reader, channel_changes, reader_changes = SETTINGS[name]
    return (dataclasses.replace(ChannelConfig(), **channel_changes),
            dataclasses.replace(READERS[reader], **reader_changes))


def localization_rows(
    robot: SimRobot, channel: ChannelConfig, seed: int, label: dict,
    localizers: dict[str, float | None], reader: ReaderModel | None = None,
    line: LinePass | None = None, rf_loop: bool = False, inset_m: float = SCAN_INSET_M,
) -> list[dict]:
    """Run the search's scan with a fresh channel (and ``reader``, default the robot's),
    localize with each of ``localizers`` (see :data:`LOCALIZERS`) and compare with the
    truth: one row per tag placed and localizer, with the scan's motion time
    (``scan_motion_s``). The localizer is told the reader's phase period and whether it
    relocks on every hop (data-sheet facts), nothing else about the world. With
    ``line_scan`` the reads are those of :func:`read_along_line` instead; with
    ``rf_loop`` the scan ends with its RF-only loop; ``inset_m``: its square's inset."""
    robot.channel = RFChannel(robot.generated.world, channel, np.random.default_rng(seed),
                              reader or robot.channel.reader)
    config = LocalizerConfig(phase_period_rad=robot.channel.reader.phase_period_rad)
    t_motion = robot.motion_time_s
    scan = run_scan(robot, rf_loop=rf_loop, inset_m=inset_m)
    label = {**label, "scan_motion_s": robot.motion_time_s - t_motion}
    if line is not None:
        scan = dataclasses.replace(scan, reads=read_along_line(robot, line))
    overburden = scan_overburden(scan, robot.workspace)
    volume = SearchVolume.above(robot.workspace)
    world = robot.generated.world
    poses = square_scan_poses(robot.workspace)
    tags = []
    for index in robot.channel.tagged_objects():
        truth, _ = tag_pose_m(world, index)
        paths = [robot.channel.path_materials(truth, robot.antenna_position_m(T)) for T in poses]
        occluded = all(thickness > 0 or blocked for thickness, blocked in paths)
        tags.append((world.objects[index], truth, occluded, mount_face(world, index)))
    rows = []
    for name, index in localizers.items():
        ob = None if index is None else dataclasses.replace(overburden, effective_index=index)
        t0 = time.process_time()
        loc = localize_tags(scan.reads, volume, robot.tag_database(), config, ob,
                            per_visit=robot.channel.reader.per_hop_offsets)
        cpu_s = (time.process_time() - t0) / max(len(loc.estimates), 1)
        for obj, truth, occluded, face in tags:
            more = {**label, "localizer": name, "cpu_s": cpu_s, "mount_face": face}
            rows.append(tag_row(obj, truth, occluded, loc.estimates.get(obj.tag.epc), more))
    return rows


def read_along_line(robot: SimRobot, line: LinePass) -> RFIDReads:
    """The reads of one straight ``line`` pass."""
    ws = robot.workspace
    half = (ws.size_m[0] / 2 - 0.1) if line.length_m is None else line.length_m / 2
    ends = [ws.center_m + [sign * half, 0.0, line.height_m] for sign in (-1, 1)]
    robot.move_camera(pose_look_down(ends[0]))
    robot.read_rfid()  # not the way there
    robot.move_camera(pose_look_down(ends[1]))
    return robot.read_rfid()


def mount_face(world: World, index: int) -> str:
    """Which way the face object ``index``'s tag is on looks: ``top`` or ``bottom`` when its
    outward normal is within 45 degrees of up or of down, else ``side``."""
    up = float(tag_face_normal(world, index)[2])
    return "top" if up > np.sqrt(0.5) else "bottom" if up < -np.sqrt(0.5) else "side"


def tag_row(obj, truth: np.ndarray, occluded: bool, est, label: dict) -> dict:
    """One tag's row: object ``obj``, its (3,) ``truth`` position, whether it was
    ``occluded``, its estimate ``est`` (None: not read) and ``label``'s fields."""
    row = {**label, "epc": obj.tag.epc, "item": obj.kind.name,
           "material": obj.kind.rf_material.value, "occluded": bool(occluded),
           "truth_m": truth.tolist(), "n_reads": 0, "quality": "not_read",
           "error_m": None, "error_xy_m": None, "error_z_m": None, "std_max_m": None,
           "axis_error_over_std": None, "n_unobservable": None, "line": False}
    if est is None:
        return row
    row.update(n_reads=est.n_reads, quality=est.quality.value)
    if est.position_m is None or est.observable_std_m is None:  # nothing seen: no estimate
        return row
    d = est.position_m - truth
    row.update(error_m=float(np.linalg.norm(d)), error_xy_m=float(np.linalg.norm(d[:2])),
               error_z_m=float(d[2]), std_max_m=est.observable_std_m,
               n_unobservable=len(est.unobservable),
               axis_error_over_std=max(abs(float(d @ ax.direction)) / ax.std_m
                                       for ax in est.axes if np.isfinite(ax.std_m)))
    if est.line is not None:  # what a line scan sees: along-line position, distance from it
        ring = np.abs(est.line.of(truth) - [est.line.along_m, est.line.radius_m])
        row.update(line=True, error_m=float(np.linalg.norm(ring)),
                   along_error_m=float(ring[0]), radius_error_m=float(ring[1]),
                   along_std_m=float(est.line.std_m[0]), radius_std_m=float(est.line.std_m[1]),
                   std_max_m=float(est.line.std_m.max()),
                   axis_error_over_std=float((ring / est.line.std_m).max()))
    return row


def accuracy(rows: list[dict], localizer: str = "overburden") -> dict:
    """Accuracy of one localizer over the rows of one setting."""
    rows = [r for r in rows if r["localizer"] == localizer]
    errs = np.array([r["error_m"] for r in rows if r["error_m"] is not None])
    stds = np.array([r["std_max_m"] for r in rows if r["error_m"] is not None])
    per_axis = np.array([r["axis_error_over_std"] for r in rows if r["error_m"] is not None])
    occ = np.array([r["error_m"] for r in rows if r["error_m"] is not None and r["occluded"]])

    def pct(a, q):
        return float(np.percentile(a, q)) if len(a) else None

    return {
        "n_tags": len(rows),
        "n_localized": len(errs),
        "median_error_m": pct(errs, 50),
        "p90_error_m": pct(errs, 90),
        "median_error_occluded_m": pct(occ, 50),
        "p90_error_occluded_m": pct(occ, 90),
        "n_occluded": len(occ),
        "read_fraction": float(np.mean([r["n_reads"] > 0 for r in rows])) if rows else None,
        # How honest the reported uncertainty is: the fraction of tags whose error is
        # within 1, 2, 3 times the largest standard deviation of their covariance (along
        # the directions the scan sees), and whose error along every principal direction
        # seen is within 3 times its own standard deviation.
        "within_k_std": {
            str(k): float(np.mean(errs <= k * stds)) if len(errs) else None for k in (1, 2, 3)
        },
        "within_3_std_every_axis": float(np.mean(per_axis <= 3)) if len(errs) else None,
        "n_unobservable": sum(r["n_unobservable"] or 0 for r in rows),
        "line": _line_accuracy([r for r in rows if r["error_m"] is not None and r.get("line")]),
        "quality_counts": {
            q: sum(r["quality"] == q for r in rows)
            for q in [*(x.value for x in Quality), "not_read"]
        },
    }


def _line_accuracy(rows: list[dict]) -> dict | None:
    """A line scan's errors in its own coordinates, and how often the distance from the
    line is within 3 of its reported standard deviations (None without line rows)."""
    if not rows:
        return None
    along = np.array([r["along_error_m"] for r in rows])
    radius = np.array([r["radius_error_m"] for r in rows])
    std = np.array([r["radius_std_m"] for r in rows])
    return {"n": len(rows), "along_error_median_m": float(np.median(along)),
            "radius_error_median_m": float(np.median(radius)),
            "radius_error_max_m": float(radius.max()),
            "radius_std_median_m": float(np.median(std)),
            "radius_within_3_std": float(np.mean(radius <= 3 * std))}


def _both(rows: list[dict]) -> dict:
    """The overburden localizer's stats, with the free-space one's under ``free_space``."""
    return {**accuracy(rows), "free_space": accuracy(rows, "free_space")}


def run_rfid_bench(
    n_tags: int, seed: int, out: Path, progress: Callable[[int, int], None] | None = None,
    settings: tuple[str, ...] | None = None,
) -> dict:
    """Localize at least ``n_tags`` tags (10 per pile set) in each of ``settings`` (names of
    :data:`SETTINGS`, all by default; the first one's tags are counted and its statistics
    head the summary) and write ``out/summary.json``, ``out/tags.jsonl`` (one row per tag
    and setting, appended as it is measured) and ``out/error_cdf.png`` and
    ``out/error_vs_std.png``. Returns the summary."""
    if n_tags < 1:
        raise InputError(f"tags: must be >= 1, got {n_tags}")
    settings = tuple(SETTINGS if settings is None else check_names(settings, "settings",
                                                                   SETTINGS))
    out.mkdir(parents=True, exist_ok=True)
    rows_path = out / "tags.jsonl"
    rows_path.write_text("")
    run = provenance()  # before the first scan: what ran, from what
    rows: dict[str, list[dict]] = {name: [] for name in settings}
    default = settings[0]
    t_start = time.perf_counter()
    world_index = 0
    while len(rows[default]) // len(LOCALIZERS) < n_tags:
        scenario = bench_scenario(seed, world_index)
        with SimRobot(scenario) as robot:
            for name in settings:
                label = {"setting": name, "world_seed": scenario.seed}
                channel, reader = setting(name)
                new = localization_rows(robot, channel, scenario.seed, label, LOCALIZERS,
                                        reader, LINE_SCANS.get(name), name in RF_LOOP_SETTINGS,
                                        SCAN_INSETS.get(name, SCAN_INSET_M))
                rows[name].extend(new)
                with rows_path.open("a") as fh:
                    fh.writelines(json.dumps(r) + "\n" for r in new)
        world_index += 1
        if progress is not None:
            progress(min(len(rows[default]) // len(LOCALIZERS), n_tags), n_tags)
    channel, reader = setting(default)
    summary = {
        **_both(rows[default]),
        "by_mount_face": {
            face: accuracy([r for r in rows[default] if r["mount_face"] == face])
            for face in MOUNT_FACES
        },
        "effective_index": EFFECTIVE_INDEX,
        "mean_time_per_tag_s": _time_per_tag(rows[default]),
        "settings": [{"setting": name, "about": SETTINGS[name][0], "reader": SETTINGS[name][1],
                      **_both(rows[name]), "mean_time_per_tag_s": _time_per_tag(rows[name]),
                      "scan_motion_s_median": float(np.median(
                          [r["scan_motion_s"] for r in rows[name]]))}
                     for name in settings],
        "channel": dataclasses.asdict(channel),
        "reader": {k: v for k, v in dataclasses.asdict(reader).items() if k != "frequencies_hz"}
        | {"frequencies_hz": [min(reader.frequencies_hz), max(reader.frequencies_hz),
                              len(reader.frequencies_hz)]},
        "worlds": world_index,
        "seed": seed,
        "provenance": run,
        "wall_time_s": time.perf_counter() - t_start,
        "machine": f"{platform.machine()} {platform.system()}, {platform.python_version()}",
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    _plot_cdf(rows, out / "error_cdf.png")
    _plot_error_vs_std(rows[default], out / "error_vs_std.png")
    return summary


def _time_per_tag(rows: list[dict]) -> float | None:
    """Mean CPU seconds per localized tag of the overburden localizer's rows."""
    cpu = [r["cpu_s"] for r in rows if r["n_reads"] > 0 and r["localizer"] == "overburden"]
    return float(np.mean(cpu)) if cpu else None


def _plot_cdf(rows: dict[str, list[dict]], path: Path) -> None:
    import matplotlib

    from fusebot.viz import subplots

    fig, ax = subplots(figsize=(6, 4))
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for (name, rs), color in zip(rows.items(), colors, strict=False):
        for localizer, style in (("overburden", "-"), ("free_space", ":")):
            e = [r["error_m"] for r in rs if r["localizer"] == localizer]
            e = np.sort([x for x in e if x is not None]) * 100
            if len(e):
                ax.plot(e, np.arange(1, len(e) + 1) / len(e), style, color=color,
                        label=f"{name}, {localizer}",
                        lw=2 if name == next(iter(rows)) else 1)
    for target in (1.5, 3.0):
        ax.axvline(target, color="gray", lw=0.8)
    ax.set_xlabel("3D localization error (cm); gray: the 1.5 and 3 cm targets")
    ax.set_ylabel("fraction of tags")
    ax.set_xlim(0, 10)
    ax.legend(fontsize=7)
    ax.set_title("RFID localization error; solid: overburden, dotted: free space")
    fig.savefig(path, dpi=110, bbox_inches="tight")


def _plot_error_vs_std(rows: list[dict], path: Path) -> None:
    """Each localized tag's error against its reported largest std (overburden localizer),
    coloured by the face its tag is on: how far the covariance can be trusted."""
    from fusebot.viz import subplots

    fig, ax = subplots(figsize=(5, 4.5))
    rows = [r for r in rows if r["localizer"] == "overburden" and r["error_m"] is not None]
    for face in MOUNT_FACES:
        mine = [r for r in rows if r["mount_face"] == face]
        ax.scatter([r["std_max_m"] * 100 for r in mine], [r["error_m"] * 100 for r in mine],
                   s=14, label=f"tag on the {face} ({len(mine)})")
    line = np.array([0.05, 50.0])
    for k, style in ((1, "-"), (2, "--"), (3, ":")):
        ax.plot(line, k * line, style, color="gray", lw=0.8, label=f"error = {k} std")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(0.1, 20)
    ax.set_ylim(0.05, 30)
    ax.set_xlabel("reported largest std (cm)")
    ax.set_ylabel("3D error (cm)")
    ax.legend(fontsize=7)
    ax.set_title("RFID localization: error against reported uncertainty")
    fig.savefig(path, dpi=110, bbox_inches="tight")
