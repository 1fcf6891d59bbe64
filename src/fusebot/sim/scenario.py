"""Scenarios: what is on the table, validated at the file boundary.

A scenario is a TOML file (or the same :class:`Scenario` object). Unknown fields, wrong
types, impossible piles and values out of the paper's ranges are rejected with a
:class:`ScenarioError` whose one-line message names the field.
"""

from __future__ import annotations

import tomllib
from enum import StrEnum
from importlib import resources
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from fusebot.geometry import SCAN_HEIGHT_M, D415_640x480, Workspace, largest_scanned_m
from fusebot.sim.catalog import CATALOG
from fusebot.validation import InputError, first_error, read_toml

#: A pile of n objects is spawned in a disc of area sum(footprints) / PILE_LAYERS: about
#: how many layers deep the settled pile ends up.
PILE_LAYERS = 3.5
#: Clearance between neighbouring piles and between a pile and the workspace edge, meters.
PILE_GAP_M = 0.04


class ScenarioError(InputError):
    """A scenario that cannot be built; the message names the field to change."""


class Visibility(StrEnum):
    OCCLUDED = "occluded"  # no target pixel from any scan pose
    PARTIAL = "partial"  # some, but under half of what an unoccluded view shows
    VISIBLE = "visible"  # at least half of an unoccluded view


class TagPlacement(StrEnum):
    """Where the tagged distractors are, chosen on the settled piles (fusebot.sim.tags)."""

    TOUCHING = "touching"  # nearest the target first: the first touches it if any item does
    OPPOSITE = "opposite"  # the target's pile, farthest across its center from the target
    OTHER_PILES = "other_piles"  # only in piles without the target
    RANDOM = "random"


_TARGET_KINDS = sorted(k.name for k in CATALOG.values() if k.can_be_target)
_MEAN_FOOTPRINT_M2 = float(np.mean([k.footprint_area_m2 for k in CATALOG.values()]))
#: The most targets one order may hold: each is told from the others by its color
#: (:data:`fusebot.sim.catalog.TARGET_COLORS`).
MAX_TARGETS = 3
#: The largest workspace (x, y), meters, whose table the scan's views see whole with the
#: world's camera (:func:`~fusebot.geometry.largest_scanned_m`): beyond it the views leave
#: unseen gaps, where piles are searched blind.
SCANNED_SIZE_M = largest_scanned_m(D415_640x480)


class TargetSpec(BaseModel):
    """One target of an order: its catalog ``kind``, whether it carries a tag, and how
    much of it the scan shows once the piles are built."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    kind: str
    tagged: bool = False
    visibility: Visibility = Visibility.OCCLUDED

    @field_validator("kind")
    @classmethod
    def _check_kind(cls, kind: str) -> str:
        if kind not in _TARGET_KINDS:
            raise ValueError(f"{kind!r} is not one of {', '.join(_TARGET_KINDS)}")
        return kind


class Scenario(BaseModel):
    """One seeded mechanical-search scenario (paper Sec. VII-A).

    Sizes in meters. ``distractors`` counts every non-target item; ``tagged_distractors``
    of them carry an RFID tag. The target is ``target`` (tagged if ``target_tagged``,
    shown as ``target_visibility`` asks); an order of several is ``targets`` instead, a
    list of :class:`TargetSpec` (at most :data:`MAX_TARGETS`), the tag placements
    relative to the first. Which pile holds a target is not a setting: the world hides
    items in every pile alike and draws the targets among them
    (:mod:`fusebot.sim.layout`). ``soft_items`` (the default) builds gloves, socks,
    beanies and stuffed animals as articulated soft bodies, as they are; ``False`` builds
    them as rigid shapes (a world variant; the same items as the soft world draws for a
    seed).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, use_enum_values=False,
                              allow_inf_nan=False)

    name: str = "custom"
    seed: Annotated[int, Field(ge=0, strict=True)] = 0
    workspace_size_m: tuple[Annotated[float, Field(gt=0)], Annotated[float, Field(gt=0)]] = (
        1.0,
        0.8,
    )
    piles: Annotated[int, Field(ge=1, le=3, strict=True)] = 2
    distractors: Annotated[int, Field(ge=10, le=45, strict=True)] = 20
    tagged_distractors: Annotated[int, Field(ge=0, le=10, strict=True)] = 3
    target: str = "toy_car"
    target_tagged: bool = False
    target_visibility: Visibility = Visibility.OCCLUDED
    targets: Annotated[list[TargetSpec], Field(min_length=1, max_length=MAX_TARGETS)] | None = (
        None
    )
    tag_placement: TagPlacement = TagPlacement.RANDOM
    soft_items: bool = True

    @model_validator(mode="after")
    def _check_consistency(self) -> Scenario:
        if not self.name.isprintable():
            raise ValueError(f"name: must be printable on one line, got {self.name!r}")
        if self.target not in _TARGET_KINDS:
            raise ValueError(f"target: {self.target!r} is not one of {', '.join(_TARGET_KINDS)}")
        single = {"target", "target_tagged", "target_visibility"} & self.model_fields_set
        if self.targets is not None and single:
            raise ValueError(f"targets: give either targets or {', '.join(sorted(single))}")
        if self.tagged_distractors > self.distractors:
            raise ValueError("tagged_distractors: more than distractors")
        needs_tag = self.tag_placement in (TagPlacement.TOUCHING, TagPlacement.OPPOSITE)
        if needs_tag and self.tagged_distractors == 0:
            raise ValueError(
                f"tag_placement: {self.tag_placement.value!r} needs tagged_distractors >= 1"
            )
        if self.tag_placement is TagPlacement.OTHER_PILES and self.piles < 2:
            raise ValueError("tag_placement: 'other_piles' needs piles >= 2")
        widths = [
            2 * pile_radius_m(n * _MEAN_FOOTPRINT_M2) + 2 * PILE_GAP_M for n in self.pile_sizes()
        ]
        sx, sy = self.workspace_size_m
        if sum(widths) > max(sx, sy) or max(widths) > min(sx, sy):
            raise ValueError(
                f"workspace_size_m: {self.distractors} distractors in {self.piles} pile(s) need "
                f"{sum(widths):.2f} x {max(widths):.2f} m, more than {sx:.2f} x {sy:.2f} m; "
                "enlarge workspace_size_m or lower distractors"
            )
        (mx, my) = SCANNED_SIZE_M
        if sx > mx + 1e-9 or sy > my + 1e-9:
            raise ValueError(
                f"workspace_size_m: the scan covers at most {mx:.2f} x {my:.2f} m (x by y: its "
                f"views from {SCAN_HEIGHT_M} m leave gaps in a larger table), got {sx:.3g} x "
                f"{sy:.3g} m"
            )
        return self

    def order(self) -> list[TargetSpec]:
        """The targets to retrieve, in order: ``targets``, or the one ``target``."""
        if self.targets is not None:
            return list(self.targets)
        return [TargetSpec(kind=self.target, tagged=self.target_tagged,
                           visibility=self.target_visibility)]

    def pile_sizes(self) -> list[int]:
        """Items per pile, the order's targets included, largest first: every item dealt
        to the piles in turn, whatever they hold (the layout shuffles which pile takes
        which size), so no pile's size says where a target lies."""
        items = self.distractors + len(self.order())
        return [items // self.piles + (k < items % self.piles) for k in range(self.piles)]

    @property
    def workspace(self) -> Workspace:
        return Workspace.centered(*self.workspace_size_m)


def pile_radius_m(total_footprint_m2: float) -> float:
    """Radius of the disc a pile of items with this total footprint is spawned over."""
    return max(0.07, float(np.sqrt(total_footprint_m2 / (np.pi * PILE_LAYERS))))


def scenario_from_dict(data: dict, source: str = "scenario") -> Scenario:
    """Validate ``data``; raise :class:`ScenarioError` with a one-line message on failure."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(f"{source}: {first_error(err)}") from None


def bundled_scenario_names() -> list[str]:
    """Names of the scenarios shipped with FuseBot (the paper's settings)."""
    folder = resources.files("fusebot.sim") / "scenarios"
    return sorted(
        p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml")
    )


def load_scenario(name_or_path: str | Path, seed: int | None = None,
                  targets: list[dict] | None = None) -> Scenario:
    """Load a bundled scenario by name or a TOML file by path; ``seed`` overrides its seed
    and ``targets`` (a list of :class:`TargetSpec` fields) its target or targets."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        data, source = read_toml(path, "scenario", ScenarioError), str(path)
    elif str(name_or_path) in bundled_scenario_names():
        res = resources.files("fusebot.sim") / "scenarios" / f"{name_or_path}.toml"
        data, source = tomllib.loads(res.read_text()), str(name_or_path)
    else:
        names = ", ".join(bundled_scenario_names())
        raise ScenarioError(f"scenario: {str(name_or_path)!r} is neither a file nor one of {names}")
    if seed is not None:
        data["seed"] = seed
    if targets is not None:
        for name in ("target", "target_tagged", "target_visibility"):
            data.pop(name, None)
        data["targets"] = targets
    return scenario_from_dict(data, source)
