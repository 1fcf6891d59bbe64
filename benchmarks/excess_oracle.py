"""How much of the localizer's error is the overburden model: the same reads localized with
the delay the channel really added.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/excess_oracle.py [--seed 1] [--tags 80]

Piles, scan and channel as ``fusebot rfid-bench`` (default channel). Each tag's reads are
localized three ways, the fit otherwise unchanged:

- ``surface``: the searcher's overburden, the pile's surface the scan's frames saw;
- ``true``: an oracle, the channel's own excess path, ``(n - 1)`` times the item thickness
  on the straight path from the true tag to each antenna position, held fixed as the fit
  moves the tag;
- ``true_others``: the same without the tag's own item: what a perfect model of the rest
  of the pile would give if the tag's own item stayed unmodelled.

Prints median and p90 3D error per localizer, over all tags and per mounting face, then
how wrong the surface's excess is per tag, fitted as ``true - surface = c + alpha surface +
beta_x u_x + beta_y u_y`` over the tag's antenna positions (``u`` the unit direction from
the tag; ``c`` is absorbed by the channel offsets): the spread of ``alpha`` and the RMS of
``beta`` are ``LocalizerConfig.excess_scale_std`` and ``excess_tilt_std_m``. The oracles
use the world's ground truth and exist only here: the search never sees them.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.rfid import MOUNT_FACES, bench_scenario, mount_face
from fusebot.rf import SearchVolume, localize_tag
from fusebot.search import run_scan
from fusebot.search.scan import scan_overburden
from fusebot.sim.rf_channel import ChannelConfig, RFChannel, tag_pose_m
from fusebot.sim.robot import SimRobot

MODELS = ("surface", "true", "true_others")


@dataclass(frozen=True)
class FixedExcess:
    """An :class:`~fusebot.rf.ExcessModel` that returns given excess paths whatever the tag's
    position: ``excess_m[i]`` (m) for an antenna at ``antenna_m[i]`` ((M, 3), m)."""

    antenna_m: np.ndarray
    excess_m: np.ndarray
    top_m: float
    _row: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_row", {tuple(a): i for i, a in enumerate(self.antenna_m)})

    def excess_path_m(self, tag_m, antenna_m, with_gradient=False):
        excess = self.excess_m[[self._row[tuple(a)] for a in antenna_m]]
        return (excess, np.zeros((len(excess), 3))) if with_gradient else excess


def _excess_error(truth, positions, surface, true_m) -> dict:
    """``alpha`` and ``beta`` (m, x and y) of the surface's excess error at one tag (module
    doc)."""
    modelled = surface.excess_path_m(truth, positions)
    toward = (positions - truth) / np.linalg.norm(positions - truth, axis=1, keepdims=True)
    basis = np.column_stack([np.ones(len(positions)), modelled, toward[:, :2]])
    _, alpha, *beta = np.linalg.lstsq(basis, true_m - modelled, rcond=None)[0]
    return {"alpha": float(alpha), "beta_m": [float(b) for b in beta]}


def pile_errors(seed: int, world_index: int, channel: ChannelConfig) -> list[dict]:
    """One scan of pile set ``world_index``: a row per localized tag with its mounting face
    and the 3D error of each localizer (m)."""
    scenario = bench_scenario(seed, world_index)
    rows = []
    with SimRobot(scenario) as robot:
        world = robot.generated.world
        robot.channel = RFChannel(world, channel, np.random.default_rng(scenario.seed))
        scan = run_scan(robot)
        surface = scan_overburden(scan, robot.workspace)
        volume = SearchVolume.above(robot.workspace)
        for index in robot.channel.tagged_objects():
            mine = scan.reads.select(scan.reads.epc == world.objects[index].tag.epc)
            if len(mine) == 0:
                continue
            truth, _ = tag_pose_m(world, index)
            positions = np.unique(mine.antenna_m, axis=0)
            models = {"surface": surface}
            for name, ignore in (("true", None), ("true_others", index)):
                excess = np.array([robot.channel.path_excess_m(truth, a, ignore)
                                   for a in positions])
                models[name] = FixedExcess(positions, excess, surface.top_m)
            row = {"face": mount_face(world, index),
                   **_excess_error(truth, positions, surface, models["true"].excess_m)}
            for name, model in models.items():
                est = localize_tag(mine.antenna_m, mine.frequency_hz, mine.phase_rad, volume,
                                   overburden=model)
                if est.position_m is None:
                    break
                row[name] = float(np.linalg.norm(est.position_m - truth))
            else:
                rows.append(row)
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--tags", type=int, default=80, help="tags localized, at least")
    args = p.parse_args()
    rows, world_index = [], 0
    while len(rows) < args.tags:
        rows += pile_errors(args.seed, world_index, ChannelConfig())
        world_index += 1
        print(f"{len(rows)} tags localized", flush=True)
    print(f"{'tags':>12} {'n':>4}" + "".join(f" {m:>20}" for m in MODELS))
    print(f"{'':>17}" + " median / p90 cm" * 3)
    for group in ("all", *MOUNT_FACES):
        mine = [r for r in rows if group in ("all", r["face"])]
        if not mine:
            continue
        cells = []
        for model in MODELS:
            e = np.array([r[model] for r in mine]) * 100
            cells.append(f"{np.median(e):9.2f} / {np.percentile(e, 90):6.2f}")
        print(f"{group:>12} {len(mine):4d}" + "".join(f" {c:>20}" for c in cells))
    alpha = np.array([r["alpha"] for r in rows])
    beta = np.array([r["beta_m"] for r in rows])
    print(f"surface excess error per tag: alpha std {alpha.std():.2f} (mean {alpha.mean():+.2f}),"
          f" beta RMS {np.sqrt(np.mean(beta**2)) * 100:.2f} cm")


if __name__ == "__main__":
    main()
