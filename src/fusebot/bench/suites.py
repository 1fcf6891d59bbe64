"""Named, versioned benchmark suites: each a list of seeded scenarios in groups (paper
Sec. VII-A, VIII). The same (suite, seed, group, index) always gives the same scenario,
so every policy runs on exactly the same worlds."""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fusebot.sim.catalog import HIDEABLE_KINDS
from fusebot.sim.scenario import Scenario, ScenarioError, TagPlacement, load_scenario
from fusebot.validation import InputError

#: What RF contributes, paired on every world of a suite: FuseBot and expected-payoff with
#: RF on and off, FuseBot with the paper's RF kernel, with RF kept within each pile, with a
#: scan that ends with an RF-only loop, with the negative-RF ceiling (the tagged items'
#: true bodies) and informed (the targets' true voxels: the search room), and X-Ray.
RF_ROWS = ("fusebot", "fusebot-no-rf", "fusebot-paper-rf", "fusebot-pile-shares",
           "fusebot-rf-loop", "fusebot-rf-ceiling", "fusebot-informed", "expected-payoff",
           "expected-payoff-no-rf", "xray")
#: Target kinds the suites draw from: those our piles hide (left out up front, so no
#: drawn scenario is dropped after building).
TARGET_KINDS = list(HIDEABLE_KINDS)


@dataclass(frozen=True)
class Suite:
    """Attributes:
    name: as the command line names it.
    version: bumped whenever the scenarios it yields change.
    groups: the rows or bars it reports, in order.
    policies: what it runs unless told otherwise.
    make: (group, rng, name) -> the scenario.
    paired: every group's scenario ``k`` draws from one random stream, so the groups
        differ only where ``make`` reads the group (the tags: one world per index, each
        group's tags on it); otherwise each group draws its own worlds.
    """

    name: str
    version: int
    groups: tuple[str, ...]
    policies: tuple[str, ...]
    make: Callable[[str, np.random.Generator, str], Scenario]
    paired: bool = False

    def scenarios(self, episodes: int, seed: int) -> list[tuple[str, int, Scenario]]:
        """(group, index, scenario) for ``episodes`` scenarios per group."""
        return [(group, k, self.scenario(group, k, seed))
                for group in self.groups for k in range(episodes)]

    def configure(self, group: str, config):
        """The run settings (a :class:`~fusebot.bench.config.RunConfig`) for ``group``:
        ``config`` itself, unless the suite varies them by group."""
        return config

    def scenario(self, group: str, index: int, seed: int) -> Scenario:
        """Scenario ``index`` of ``group``; redraws settings the workspace cannot hold."""
        stream = 0 if self.paired else self.groups.index(group)
        key = [seed, _name_key(self.name), self.version, stream, index]
        rng = np.random.default_rng(np.random.SeedSequence(key))
        name = f"{self.name}/{group}/{index:03d}"
        for _ in range(100):
            try:
                return self.make(group, rng, name)
            except ScenarioError:
                continue
        raise ScenarioError(f"suite {self.name}: no valid scenario for group {group!r}")


def _name_key(name: str) -> int:
    """A stable integer of a suite's name, so suites that make the same kind of scenario
    (table1, policy-ablation) draw their own worlds."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:4], "big")


def _seed(rng: np.random.Generator) -> int:
    return int(rng.integers(2**31))


def _mixed(group: str, rng: np.random.Generator, name: str) -> Scenario:
    """Table I: the paper's 1-3 piles and 10-40 distractors, 0-10 tagged, any target kind
    the suites draw."""
    piles = int(rng.integers(1, 4))
    distractors = int(rng.integers(10, 41))
    return Scenario(name=name, seed=_seed(rng), piles=piles,
                    distractors=distractors,
                    tagged_distractors=int(rng.integers(0, min(10, distractors) + 1)),
                    target=_target(rng), target_tagged=group == "tagged")


def _complexity(group: str, rng: np.random.Generator, name: str) -> Scenario:
    """Fig. 6a: the paper's three settings, as the bundled scenarios."""
    bundled = load_scenario(f"paper-{group}", seed=_seed(rng))
    return bundled.model_copy(update={"name": name})


#: Fig. 6b's bins of tagged items, inclusive.
TAG_BINS = {"0": (0, 0), "1-2": (1, 2), "3-5": (3, 5), "6-9": (6, 9)}


def _num_tags(group: str, rng: np.random.Generator, name: str) -> Scenario:
    """Fig. 6b, paired: 3 piles, 25 objects, one world per index; the number of tagged
    items in the group's bin at one quantile per index (so 0, 2, 4, 8 or 0, 1, 3, 6), the
    tagged sets nested (:mod:`fusebot.sim.tags`)."""
    low, high = TAG_BINS[group]
    seed, target, quantile = _seed(rng), _target(rng), rng.random()
    return Scenario(name=name, seed=seed, piles=3, distractors=24,
                    tagged_distractors=low + int(quantile * (high - low + 1)),
                    target=target)


def _tag_distance(group: str, rng: np.random.Generator, name: str) -> Scenario:
    """Fig. 6c, paired: one world per index (3 piles, 25 objects) and 2-5 tagged items,
    touching the target, across its pile from it, or in other piles."""
    seed, target, tags = _seed(rng), _target(rng), int(rng.integers(2, 6))
    return Scenario(name=name, seed=seed, piles=3, distractors=24, tagged_distractors=tags,
                    target=target, tag_placement=TagPlacement(group))


def _target(rng: np.random.Generator) -> str:
    """A target kind the suites draw."""
    return TARGET_KINDS[int(rng.integers(len(TARGET_KINDS)))]


#: The multi-target suite's groups: name -> targets per order.
ORDER_SIZES = {"k2": 2, "k3": 3}
#: How an order's targets carry tags, each drawn with equal chance: none, some (at least
#: one and not all), all.
ORDER_TAGGING = ("untagged", "mixed", "tagged")


def _order(group: str, rng: np.random.Generator, name: str) -> Scenario:
    """An order of ``ORDER_SIZES[group]`` targets of different kinds, all hidden: 1-3
    piles, 10 distractors per target and up to 15 more (several targets need more items
    to hide them than table1's one; 45 at most), 0-10 of them tagged; the targets
    untagged, mixed or tagged (:data:`ORDER_TAGGING`)."""
    k = ORDER_SIZES[group]
    piles = int(rng.integers(1, 4))
    distractors = int(rng.integers(10 * k + 5, min(10 * k + 15, 45) + 1))
    kinds = rng.choice(TARGET_KINDS, size=k, replace=False)
    tagging = ORDER_TAGGING[int(rng.integers(len(ORDER_TAGGING)))]
    tagged = {"untagged": np.zeros(k, bool), "tagged": np.ones(k, bool),
              "mixed": rng.permutation(np.arange(k) < rng.integers(1, k))}[tagging]
    return Scenario(name=name, seed=_seed(rng), piles=piles, distractors=distractors,
                    tagged_distractors=int(rng.integers(0, 11)),
                    targets=[{"kind": str(kind), "tagged": bool(t)}
                             for kind, t in zip(kinds, tagged, strict=True)])


#: The faults suite's groups: name -> the faults (fields of fusebot.sim.faults.Faults).
FAULT_GROUPS: dict[str, dict] = {
    "none": {},
    "rf-drop-30": {"rf_drop": 0.3},
    "silent-tag": {"silent_tags": 1},
    "ghost-tag": {"ghost_tag": True},
    "depth-holes-20": {"depth_holes": 0.2},
    "lost-frames-10": {"lost_frames": 0.1},
    "grasp-slip-20": {"grasp_slip": 0.2},
    "drop-on-pile-20": {"drop_on_pile": 0.2},
    "timeouts-5": {"timeouts": 0.05},
    "metal-beside-target": {"metal_beside_target": True},
}


#: The soft-items suite's groups: name -> the change to table1's scenario.
SOFT_GROUPS: dict[str, dict] = {"rigid": {"soft_items": False}, "soft": {"soft_items": True}}


@dataclass(frozen=True)
class VariantSuite(Suite):
    """Every group searches table1's worlds (tagged items around an untagged target), each
    with its own change to the scenario (``scenario_changes``) or to the run settings'
    faults (``fault_changes``, fields of fusebot.sim.faults.Faults), so each group is paired
    with the others world for world."""

    scenario_changes: Mapping[str, Mapping] = field(default_factory=dict)
    fault_changes: Mapping[str, Mapping] = field(default_factory=dict)

    def scenario(self, group: str, index: int, seed: int) -> Scenario:
        base = SUITES["table1"].scenario("untagged", index, seed)
        # Groups that change the world are named apart (bench_generation reports by name).
        name = f"{self.name}/{group}" if self.scenario_changes else self.name
        update = {"name": f"{name}/{index:03d}", **self.scenario_changes.get(group, {})}
        return base.model_copy(update=update)

    def configure(self, group: str, config):
        """``config`` (a RunConfig) with ``group``'s faults."""
        import dataclasses

        faults = dataclasses.replace(config.faults, **self.fault_changes.get(group, {}))
        return dataclasses.replace(config, faults=faults)


#: The suite name of a user's scenario files (``fusebot bench --scenarios FILE...``).
FILES_SUITE = "scenarios"


@dataclass(frozen=True)
class ScenarioFiles(Suite):
    """A suite of a user's own scenario files: one group per file, named by its stem;
    scenario ``k`` of a group is the file's with seed ``file seed + 1000 * seed + k``."""

    files: tuple[tuple[str, Scenario], ...] = ()

    def scenario(self, group: str, index: int, seed: int) -> Scenario:
        base = dict(self.files)[group]
        return base.model_copy(update={"seed": base.seed + 1000 * seed + index,
                                       "name": f"{group}/{index:03d}"})


def scenario_files_suite(paths, policies: tuple[str, ...] = ("fusebot", "xray"),
                         ) -> ScenarioFiles:
    """The suite of the scenario files at ``paths`` (validated on loading).

    Raises:
        ScenarioError: a file that is not a valid scenario, two files of one stem, or a
            stem that is not printable on one line.
    """
    files = []
    for path in paths:
        stem = Path(path).stem
        if not stem.isprintable():
            raise ScenarioError(f"scenarios: {stem!r}: a file's name names its group in the "
                                "report, so it must be printable on one line")
        if stem in dict(files):
            raise ScenarioError(f"scenarios: two files named {stem!r}; stems name the groups")
        files.append((stem, load_scenario(path)))
    return ScenarioFiles(FILES_SUITE, 1, tuple(s for s, _ in files), policies, _no_draw,
                         files=tuple(files))


def _no_draw(group: str, rng: np.random.Generator, name: str) -> Scenario:
    raise AssertionError("this suite's scenario() gives its scenarios")  # pragma: no cover


SUITES = {
    s.name: s
    for s in [
        Suite("table1", 5, ("untagged",), (*RF_ROWS, "xray-learned", "xray-gq", "oracle"),
              _mixed),
        Suite("table1-tagged", 5, ("tagged",), ("fusebot", "oracle"), _mixed),
        Suite("complexity", 3, ("2piles-20", "3piles-25", "3piles-42"), RF_ROWS, _complexity),
        Suite("num-tags", 4, tuple(TAG_BINS), RF_ROWS, _num_tags, paired=True),
        Suite("tag-distance", 4, ("touching", "opposite", "other_piles"), RF_ROWS,
              _tag_distance, paired=True),
        Suite("policy-ablation", 5, ("untagged",), ("fusebot", "naive", "oracle"), _mixed),
        Suite("multi-target", 1, tuple(ORDER_SIZES), ("fusebot", "fusebot-in-turn", "oracle"),
              _order),
        VariantSuite("faults", 1, tuple(FAULT_GROUPS), ("fusebot",), _no_draw,
                     fault_changes=FAULT_GROUPS),
        VariantSuite("soft-items", 1, tuple(SOFT_GROUPS), ("fusebot", "xray", "oracle"),
                     _no_draw, scenario_changes=SOFT_GROUPS),
    ]
}


def get_suite(name: str) -> Suite:
    """The suite called ``name``; InputError lists the known ones."""
    if name not in SUITES:
        raise InputError(f"suite: unknown {name!r}; choose from {', '.join(SUITES)}")
    return SUITES[name]
