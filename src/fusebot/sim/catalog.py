"""The catalog of everyday items the piles are made of (paper Sec. VII-A).

Each kind is a rigid body built from MuJoCo primitives (boxes, cylinders, capsules,
ellipsoids, spheres) or a convex mesh, with a realistic size (3-25 cm), mass and friction,
and an RF material class. The soft items (gloves, socks, beanies, stuffed animals) come in
two models: rigid (:data:`CATALOG`) and articulated (:data:`SOFT_CATALOG`): segments joined
by compliant ball joints, as MuJoCo's composite cables are, so they bend and drape over what
lies beneath them while staying geoms that cameras, rays and the gripper see.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass
from enum import Enum
from functools import cached_property

import numpy as np


class RFMaterial(Enum):
    """How an item's material treats UHF signals."""

    TRANSPARENT = "transparent"  # cloth, paper, plastic, wood: small loss and delay
    METAL = "metal"  # blocks; a tag on it is detuned
    LIQUID = "liquid"  # water-based: absorbs; a tag on it is detuned


@dataclass(frozen=True)
class Part:
    """One collision/visual primitive of an item, in the item's body frame.

    Attributes:
        shape: "box", "cylinder", "capsule", "ellipsoid", "sphere" or "mesh".
        size_m: MuJoCo size: box/ellipsoid half-extents (3,); cylinder/capsule
            (radius, half-length); sphere (radius,). Unused for meshes.
        pos_m: (3,) offset of the part's center.
        axis: long axis of a cylinder or capsule: "x", "y" or "z".
        vertices_m: (N, 3) points whose convex hull is the mesh (meshes only).
        parent: index of the part this one is attached to (an earlier one; 0, the main
            part, by default).
        joint_m: (3,) item-frame point of the ball joint that hinges this part on its
            parent, in the rest shape; None: fixed to its parent.
    """

    shape: str
    size_m: tuple[float, ...] = ()
    pos_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: str = "z"
    vertices_m: tuple[tuple[float, float, float], ...] = ()
    parent: int = 0
    joint_m: tuple[float, float, float] | None = None

    @property
    def half_extents_m(self) -> np.ndarray:
        """(3,) half-extents of this part's axis-aligned bounding box."""
        if self.shape == "mesh":
            v = np.asarray(self.vertices_m)
            return np.max(np.abs(v), axis=0)
        if self.shape in ("box", "ellipsoid"):
            return np.asarray(self.size_m, dtype=float)
        if self.shape == "sphere":
            return np.full(3, self.size_m[0])
        radius, half_length = self.size_m
        along = half_length + (radius if self.shape == "capsule" else 0.0)
        ext = np.full(3, radius)
        ext["xyz".index(self.axis)] = along
        return ext

    @property
    def quat(self) -> tuple[float, float, float, float]:
        """MuJoCo (w, x, y, z) quaternion turning the primitive's z axis onto ``axis``."""
        h = float(np.sqrt(0.5))
        return {"z": (1.0, 0.0, 0.0, 0.0), "x": (h, 0.0, h, 0.0), "y": (h, -h, 0.0, 0.0)}[self.axis]


@dataclass(frozen=True)
class ItemKind:
    """A kind of everyday item.

    Attributes:
        name: catalog key.
        parts: primitives making up the body.
        mass_kg: total mass.
        friction: sliding friction coefficient against other items.
        rf_material: how the item treats UHF signals.
        can_be_target: whether a red instance of this kind may be the search target.
        bend_stiffness_nm_rad: stiffness of every ball joint (soft items), N m / rad.
        bend_damping_nms_rad: damping of every ball joint, N m s / rad (about critical for
            the segments' inertia, so a bent item comes to rest instead of ringing).
        max_bend_rad: how far a ball joint bends from the rest shape, rad.

    The body frame (the main part's) is where the item's position is read and its tag
    is mounted; a soft item's bounding box and footprint are those of its rest shape.
    """

    name: str
    parts: tuple[Part, ...]
    mass_kg: float
    friction: float
    rf_material: RFMaterial = RFMaterial.TRANSPARENT
    can_be_target: bool = False
    bend_stiffness_nm_rad: float = 0.0
    bend_damping_nms_rad: float = 0.0
    max_bend_rad: float = 0.0

    @property
    def soft(self) -> bool:
        """Whether any part hinges on a ball joint."""
        return any(p.joint_m is not None for p in self.parts)

    @cached_property
    def bbox_min_m(self) -> np.ndarray:
        """(3,) lower corner of the body-frame bounding box."""
        return np.min([np.asarray(p.pos_m) - p.half_extents_m for p in self.parts], axis=0)

    @cached_property
    def bbox_max_m(self) -> np.ndarray:
        """(3,) upper corner of the body-frame bounding box."""
        return np.max([np.asarray(p.pos_m) + p.half_extents_m for p in self.parts], axis=0)

    @property
    def dims_m(self) -> np.ndarray:
        """(3,) bounding-box edge lengths (x, y, z) in meters."""
        return self.bbox_max_m - self.bbox_min_m

    @property
    def tag_mounts_m(self) -> np.ndarray:
        """(6, 3) candidate RFID mounting points: the centers of the main part's bounding-box
        faces, which lie on the surface of every primitive used here."""
        main = self.parts[0]
        c = np.asarray(main.pos_m)
        e = main.half_extents_m
        return np.array([c + s * e[i] * np.eye(3)[i] for i in range(3) for s in (1.0, -1.0)])

    @property
    def footprint_area_m2(self) -> float:
        """Area of the largest face of the bounding box (how the item usually rests)."""
        a, b, _ = np.sort(self.dims_m)[::-1]
        return float(a * b)


def _hex_prism(radius: float, half_height: float) -> tuple[tuple[float, float, float], ...]:
    angles = np.arange(6) * np.pi / 3
    return tuple(
        (float(radius * np.cos(a)), float(radius * np.sin(a)), float(z))
        for z in (-half_height, half_height)
        for a in angles
    )


def _wedge(hx: float, hy: float, hz: float) -> tuple[tuple[float, float, float], ...]:
    return (
        (-hx, -hy, -hz), (hx, -hy, -hz), (-hx, hy, -hz), (hx, hy, -hz),
        (-hx, -hy, hz), (-hx, hy, hz),
    )


_KINDS = (
    ItemKind("glove", (Part("box", (0.05, 0.045, 0.012)),
                       Part("box", (0.045, 0.035, 0.009), pos_m=(0.09, 0.0, 0.0)),
                       Part("capsule", (0.011, 0.025), pos_m=(0.01, 0.058, 0.0), axis="x")),
             0.06, 1.0, can_be_target=True),
    ItemKind("beanie", (Part("ellipsoid", (0.1, 0.09, 0.04)),), 0.09, 1.1, can_be_target=True),
    ItemKind("tissue_pack", (Part("box", (0.055, 0.028, 0.016)),), 0.03, 0.8),
    ItemKind("travel_shampoo", (Part("cylinder", (0.021, 0.045), axis="x"),), 0.11, 0.6,
             RFMaterial.LIQUID),
    ItemKind("stuffed_animal", (Part("ellipsoid", (0.075, 0.055, 0.045)),
                                Part("sphere", (0.04,), pos_m=(0.09, 0.0, 0.01))),
             0.12, 1.1, can_be_target=True),
    ItemKind("thread_skein", (Part("capsule", (0.025, 0.04), axis="x"),), 0.05, 1.0,
             can_be_target=True),
    ItemKind("stapler", (Part("box", (0.075, 0.019, 0.015)),
                         Part("box", (0.07, 0.017, 0.01), pos_m=(0.0, 0.0, 0.025))),
             0.25, 0.5, RFMaterial.METAL),
    ItemKind("tape_roll", (Part("cylinder", (0.045, 0.013)),), 0.07, 0.7, can_be_target=True),
    ItemKind("marker", (Part("capsule", (0.009, 0.058), axis="x"),), 0.015, 0.6),
    ItemKind("eraser", (Part("box", (0.03, 0.012, 0.008)),), 0.02, 1.0, can_be_target=True),
    ItemKind("sticky_notes", (Part("box", (0.038, 0.038, 0.01)),), 0.05, 0.8),
    ItemKind("toy_block", (Part("box", (0.025, 0.025, 0.025)),), 0.04, 0.7, can_be_target=True),
    ItemKind("toy_ball", (Part("sphere", (0.035,)),), 0.05, 0.9, can_be_target=True),
    ItemKind("toy_car", (Part("box", (0.05, 0.025, 0.013)),
                         Part("box", (0.025, 0.022, 0.012), pos_m=(-0.005, 0.0, 0.025))),
             0.08, 0.7, can_be_target=True),
    ItemKind("rubber_duck", (Part("ellipsoid", (0.045, 0.035, 0.03)),
                             Part("sphere", (0.022,), pos_m=(0.03, 0.0, 0.04))),
             0.04, 0.9, can_be_target=True),
    ItemKind("small_box", (Part("box", (0.06, 0.04, 0.03)),), 0.1, 0.7, can_be_target=True),
    ItemKind("soda_can", (Part("cylinder", (0.033, 0.061)),), 0.2, 0.5, RFMaterial.METAL),
    ItemKind("notebook", (Part("box", (0.105, 0.075, 0.006)),), 0.15, 0.7),
    ItemKind("sponge", (Part("box", (0.05, 0.035, 0.015)),), 0.02, 1.2, can_be_target=True),
    ItemKind("pencil_case", (Part("capsule", (0.03, 0.07), axis="x"),), 0.12, 0.8,
             can_be_target=True),
    ItemKind("sock", (Part("capsule", (0.012, 0.08), axis="x"),
                      Part("capsule", (0.013, 0.03), pos_m=(0.08, 0.025, 0.0), axis="y")),
             0.03, 1.1),
    ItemKind("door_wedge", (Part("mesh", vertices_m=_wedge(0.06, 0.025, 0.02)),), 0.06, 0.9,
             can_be_target=True),
    ItemKind("pencil_holder", (Part("mesh", vertices_m=_hex_prism(0.035, 0.045)),), 0.09, 0.6),
    ItemKind("lotion_bottle", (Part("capsule", (0.025, 0.04), axis="y"),), 0.13, 0.6,
             RFMaterial.LIQUID),
)

#: name -> kind, for every item in the catalog.
CATALOG: dict[str, ItemKind] = {k.name: k for k in _KINDS}
#: Target kinds our piles, rigid or soft, do not reliably hide: too large or too round
#: for 3.5 layers of items (beanies, gloves, pencil cases and stuffed animals failed to
#: be hidden in up to a third of their builds, docs/world.md).
UNBURIABLE_KINDS = ("beanie", "glove", "pencil_case", "stuffed_animal")
#: The kinds an item hidden in a pile is drawn from: the target kinds our piles can hide.
HIDEABLE_KINDS = tuple(sorted(k.name for k in _KINDS
                              if k.can_be_target and k.name not in UNBURIABLE_KINDS))

_SOFT_KINDS = (
    # Palm, two finger segments, thumb and cuff: it folds across the palm's edges.
    ItemKind("glove", (Part("box", (0.045, 0.045, 0.01)),
                       Part("box", (0.02, 0.04, 0.008), pos_m=(0.065, 0.0, 0.0),
                            joint_m=(0.045, 0.0, 0.0)),
                       Part("box", (0.02, 0.04, 0.008), pos_m=(0.105, 0.0, 0.0), parent=1,
                            joint_m=(0.085, 0.0, 0.0)),
                       Part("capsule", (0.01, 0.02), pos_m=(0.02, 0.058, 0.0), axis="x",
                            joint_m=(0.0, 0.045, 0.0)),
                       Part("box", (0.02, 0.045, 0.008), pos_m=(-0.065, 0.0, 0.0),
                            joint_m=(-0.045, 0.0, 0.0))),
             0.06, 1.0, can_be_target=True, bend_stiffness_nm_rad=0.005,
             bend_damping_nms_rad=3.5e-4, max_bend_rad=1.5),
    # A leg of four links and a foot: it lies along whatever it falls across.
    ItemKind("sock", (Part("capsule", (0.012, 0.02), pos_m=(-0.02, 0.0, 0.0), axis="x"),
                      Part("capsule", (0.012, 0.02), pos_m=(-0.06, 0.0, 0.0), axis="x",
                           joint_m=(-0.04, 0.0, 0.0)),
                      Part("capsule", (0.012, 0.02), pos_m=(0.02, 0.0, 0.0), axis="x",
                           joint_m=(0.0, 0.0, 0.0)),
                      Part("capsule", (0.012, 0.02), pos_m=(0.06, 0.0, 0.0), axis="x",
                           parent=2, joint_m=(0.04, 0.0, 0.0)),
                      Part("capsule", (0.013, 0.02), pos_m=(0.09, 0.03, 0.0), axis="y",
                           parent=3, joint_m=(0.085, 0.0, 0.0))),
             0.03, 1.1, bend_stiffness_nm_rad=0.002, bend_damping_nms_rad=2.5e-4,
             max_bend_rad=1.5),
    # A crown and four flaps of knit: it drapes on every side.
    ItemKind("beanie", (Part("ellipsoid", (0.05, 0.045, 0.03)),
                        Part("ellipsoid", (0.03, 0.045, 0.014), pos_m=(0.075, 0.0, -0.012),
                             joint_m=(0.045, 0.0, -0.01)),
                        Part("ellipsoid", (0.03, 0.045, 0.014), pos_m=(-0.075, 0.0, -0.012),
                             joint_m=(-0.045, 0.0, -0.01)),
                        Part("ellipsoid", (0.05, 0.025, 0.014), pos_m=(0.0, 0.065, -0.012),
                             joint_m=(0.0, 0.04, -0.01)),
                        Part("ellipsoid", (0.05, 0.025, 0.014), pos_m=(0.0, -0.065, -0.012),
                             joint_m=(0.0, -0.04, -0.01))),
             0.09, 1.1, can_be_target=True, bend_stiffness_nm_rad=0.0015,
             bend_damping_nms_rad=3.5e-4, max_bend_rad=1.5),
    # A torso with a floppy head and four floppy limbs.
    ItemKind("stuffed_animal", (Part("ellipsoid", (0.06, 0.045, 0.04)),
                                Part("sphere", (0.04,), pos_m=(0.095, 0.0, 0.01),
                                     joint_m=(0.06, 0.0, 0.01)),
                                *(Part("capsule", (0.012, 0.018), axis="y",
                                       pos_m=(x, s * 0.072, -0.015),
                                       joint_m=(x, s * 0.042, -0.015))
                                  for x in (-0.035, 0.035) for s in (-1.0, 1.0))),
             0.12, 1.1, can_be_target=True, bend_stiffness_nm_rad=0.01,
             bend_damping_nms_rad=1e-3, max_bend_rad=1.2),
)

#: name -> the articulated model of the catalog's soft items (same names as in CATALOG).
SOFT_CATALOG: dict[str, ItemKind] = {k.name: k for k in _SOFT_KINDS}


def item_kind(name: str, soft: bool = False) -> ItemKind:
    """The catalog's kind ``name``; its articulated model when ``soft`` and it has one."""
    return SOFT_CATALOG.get(name, CATALOG[name]) if soft else CATALOG[name]

#: RGBA of the target: a saturated red, as in the paper (HSV hue ~0).
TARGET_RGBA = (0.85, 0.06, 0.05, 1.0)
#: The colors of an order's targets, in order (name, RGBA): red as in the paper, then a
#: saturated green (hue 120 deg) and blue (hue 225 deg). The searcher is told each
#: target's color by name, as a person placing the order would say it.
TARGET_COLORS = (("red", TARGET_RGBA), ("green", (0.1, 0.75, 0.1, 1.0)),
                 ("blue", (0.1, 0.3, 0.9, 1.0)))

#: Hues (degrees) a distractor may take: everything at least 40 degrees from red.
DISTRACTOR_HUE_RANGE_DEG = (40.0, 320.0)
#: How far a distractor's hue stays from every other target color of an order, degrees.
TARGET_HUE_CLEARANCE_DEG = 40.0


def distractor_hue_bands(n_targets: int) -> list[tuple[float, float]]:
    """The hue ranges (degrees, ascending) a distractor may take beside an order of
    ``n_targets``: :data:`DISTRACTOR_HUE_RANGE_DEG` less
    :data:`TARGET_HUE_CLEARANCE_DEG` either side of each target color after the first."""
    bands = [DISTRACTOR_HUE_RANGE_DEG]
    for _, rgba in TARGET_COLORS[1:n_targets]:
        hue = colorsys.rgb_to_hsv(*rgba[:3])[0] * 360.0
        lo, hi = hue - TARGET_HUE_CLEARANCE_DEG, hue + TARGET_HUE_CLEARANCE_DEG
        bands = [part for a, b in bands for part in ((a, min(b, lo)), (max(a, hi), b))
                 if part[1] > part[0]]
    return bands


def distractor_rgba(rng: np.random.Generator, n_targets: int = 1,
                    ) -> tuple[float, float, float, float]:
    """A random color (muted to vivid) for a distractor, of a hue no target of an order of
    ``n_targets`` has (:func:`distractor_hue_bands`; hue 40-320 deg for one target)."""
    bands = distractor_hue_bands(n_targets)
    if len(bands) == 1:
        hue = rng.uniform(*bands[0])
    else:
        widths = np.array([b - a for a, b in bands])
        u = rng.uniform(0.0, widths.sum())
        k = min(int(np.searchsorted(np.cumsum(widths), u, side="right")), len(bands) - 1)
        hue = bands[k][0] + u - (np.cumsum(widths)[k] - widths[k])
    r, g, b = colorsys.hsv_to_rgb(hue / 360.0, rng.uniform(0.25, 0.85), rng.uniform(0.35, 0.9))
    return (r, g, b, 1.0)


def catalog_table() -> str:
    """Every kind of :data:`CATALOG` as the Markdown table ``docs/world.md`` shows: its
    bounding box (cm, largest face down), mass (g), RF material, whether it may be the
    target (and whether the suites draw it), and whether it has a soft model."""
    rows = ["| kind | size (cm, largest side first) | mass (g) | RF | target | soft model |",
            "|---|---|---|---|---|---|"]
    for kind in CATALOG.values():
        size = " x ".join(f"{d * 100:.1f}".removesuffix(".0") for d in sorted(kind.dims_m)[::-1])
        target = ("yes" + ", never drawn by the suites" * (kind.name in UNBURIABLE_KINDS)
                  if kind.can_be_target else "no")
        soft = "yes" if kind.name in SOFT_CATALOG else "no"
        rows.append(f"| `{kind.name}` | {size} | {kind.mass_kg * 1000:.0f} | "
                    f"{kind.rf_material.value} | {target} | {soft} |")
    return "\n".join(rows)


if __name__ == "__main__":  # python -m fusebot.sim.catalog: the table docs/world.md shows
    print(catalog_table())  # noqa: T201  (this module run as a script prints the table)
