"""Target detection by color (paper Sec. VII-A: the target is red, found by HSV
segmentation; any template-matching network could replace it)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.colors import rgb_to_hsv
from scipy import ndimage

from fusebot.perception.heightmap import HeightMap


@dataclass(frozen=True)
class RedDetector:
    """Red in HSV: hue within ``hue_deg`` of 0 (two bands, either side of the wrap),
    saturation and value above their minimums, blobs of at least ``min_area_m2``."""

    hue_deg: float = 12.0
    min_saturation: float = 0.55
    min_value: float = 0.25
    #: 2 cm^2 (13 cells of 4 mm): a target mostly buried still shows; at 6 cm^2 (a quarter of
    #: the smallest target's face) a partly visible one on development worlds went unseen
    #: for several grasps, and FuseBot dug around it.
    min_area_m2: float = 0.0002

    def mask(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W) bool red pixels of an (H, W, 3) uint8 image, small blobs removed."""
        hsv = rgb_to_hsv(rgb.astype(np.float32) / 255.0)
        hue = hsv[..., 0] * 360.0
        red = (hue <= self.hue_deg) | (hue >= 360.0 - self.hue_deg)
        return red & (hsv[..., 1] >= self.min_saturation) & (hsv[..., 2] >= self.min_value)

    def detect(self, heightmap: HeightMap) -> np.ndarray | None:
        """(H, W) bool mask of the largest red blob on the height map's top surface, or None
        if no blob reaches the minimum area."""
        red = ndimage.binary_opening(self.mask(heightmap.rgb)) & np.isfinite(heightmap.height_m)
        labels, n = ndimage.label(red)
        if n == 0:
            return None
        sizes = ndimage.sum_labels(red, labels, np.arange(1, n + 1))
        best = int(np.argmax(sizes))
        if sizes[best] * heightmap.cell_m**2 < self.min_area_m2:
            return None
        return labels == best + 1
