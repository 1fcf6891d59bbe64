"""Target detection by color (paper Sec. VII-A: the target is red, found by HSV
segmentation; any template-matching network could replace it). An order of several
targets tells them apart by color: each target's detector is the same one turned to its
color's hue (:meth:`ColorDetector.for_target`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from fusebot.perception.heightmap import HeightMap
from fusebot.task import TargetDescription
from fusebot.validation import InputError, check_ranges, ranged

#: Hue of each color a target may be named by, degrees (HSV).
COLOR_HUES_DEG = {"red": 0.0, "green": 120.0, "blue": 225.0}


@dataclass(frozen=True)
class ColorDetector:
    """A color in HSV: hue within ``hue_deg`` of ``hue_center_deg`` (red by default, in two
    bands either side of the wrap), saturation and value above their minimums, blobs of at
    least ``min_area_m2``."""

    hue_deg: float = ranged(12.0, 0.0, 180.0, unit="deg", low_open=True)
    min_saturation: float = ranged(0.55, 0.0, 1.0)
    min_value: float = ranged(0.25, 0.0, 1.0)
    #: 2 cm^2 (13 cells of 4 mm): a target mostly buried still shows; at 6 cm^2 (a quarter of
    #: the smallest target's face) a partly visible one on development worlds went unseen
    #: for several grasps, and FuseBot dug around it.
    min_area_m2: float = ranged(0.0002, 0.0, 0.1, unit="m^2")
    hue_center_deg: float = ranged(0.0, 0.0, 360.0, unit="deg", high_open=True)

    def __post_init__(self) -> None:
        check_ranges(self)

    def for_target(self, target: TargetDescription) -> ColorDetector:
        """This detector turned to ``target``'s color (:meth:`for_color`)."""
        return self.for_color(target.color)

    def for_color(self, color: str) -> ColorDetector:
        """This detector turned to the hue of ``color``, a name.

        Raises:
            InputError: a color without a hue in :data:`COLOR_HUES_DEG`."""
        if color not in COLOR_HUES_DEG:
            raise InputError(f"color: {color!r} is not one of {', '.join(COLOR_HUES_DEG)}")
        return dataclasses.replace(self, hue_center_deg=COLOR_HUES_DEG[color])

    def mask(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W) bool pixels of the color in an (H, W, 3) uint8 image."""
        hue, saturation, value = hsv(rgb)
        lo, hi = self.hue_center_deg - self.hue_deg, self.hue_center_deg + self.hue_deg
        near = ((hue >= lo) & (hue <= hi)) | (hue >= lo + 360.0) | (hue <= hi - 360.0)
        return near & (saturation >= self.min_saturation) & (value >= self.min_value)

    def detect(self, heightmap: HeightMap) -> np.ndarray | None:
        """(H, W) bool mask of the largest blob of the color on the height map's top
        surface, or None if no blob reaches the minimum area."""
        hit = ndimage.binary_opening(self.mask(heightmap.rgb)) & np.isfinite(heightmap.height_m)
        labels, n = ndimage.label(hit)
        if n == 0:
            return None
        sizes = ndimage.sum_labels(hit, labels, np.arange(1, n + 1))
        best = int(np.argmax(sizes))
        if sizes[best] * heightmap.cell_m**2 < self.min_area_m2:
            return None
        return labels == best + 1


def hsv(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hue (degrees in [0, 360)), saturation and value (in [0, 1]) of an (H, W, 3) uint8
    image, each (H, W) float32: the hexcone model, as :func:`colorsys.rgb_to_hsv` has it
    per pixel (grey: hue 0)."""
    c = rgb.astype(np.float32) / 255.0
    value = c.max(axis=-1)
    spread = value - c.min(axis=-1)
    saturation = np.divide(spread, value, out=np.zeros_like(value), where=value > 0)
    r, g, b = np.moveaxis(c, -1, 0)
    safe = np.where(spread > 0, spread, 1.0)
    sixths = np.select([value == r, value == g], [(g - b) / safe, 2.0 + (b - r) / safe],
                       4.0 + (r - g) / safe)
    hue = np.where(spread > 0, (sixths / 6.0) % 1.0, 0.0) * 360.0
    return hue.astype(np.float32), saturation, value
