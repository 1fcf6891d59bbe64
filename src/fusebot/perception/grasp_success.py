"""The chance that a grasp holds: a logistic model over features of the height map around
the grasp, learned from the world's own grasp outcomes.

The analytic grasp map (:class:`~fusebot.perception.grasp.AnalyticGrasps`) says where the
fingers fit; whether the item then comes up depends on more than fit: an item with others
lying on it stays pinned, an edge cell aims the fingers off the item, fingers with little
room beside it land on a neighbour. :data:`FEATURES` describe each cell's grasp by what
the height map shows of those, and :class:`GraspSuccessModel` turns them into a
probability, calibrated (:class:`GraspSuccess`) to what the grasps policies choose do: the
best of a view's candidates looks better than it is. The weights shipped with FuseBot were
fitted by ``benchmarks/train_grasp_success.py`` to grasps executed in the simulated world
on development seeds, and calibrated on development runs of every policy: sim-to-sim, to
be refitted on a real robot's own outcomes. They are a
NumPy ``.npz`` of arrays (loaded with ``allow_pickle=False``), never code.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.special import expit

from fusebot.perception.grasp_map import GraspMap
from fusebot.perception.heightmap import HeightMap
from fusebot.perception.weights_file import model_at, read_weights
from fusebot.validation import InputError

#: What each cell's grasp is described by, in this order (heights in meters; "within" a
#: square of that half-edge).
FEATURES = (
    "quality",  # the analytic map's quality: the fingers fit, smoothed over the region
    "clearance_m",  # how far below the grasp height the higher finger footprint stays
    "height_m",  # the cell's height above the table
    "below_top_m",  # the highest cell within 12 mm, less this one's: an edge, a slope
    "rise_m",  # the highest cell within 40 mm, less this one's: something may lie on it
    "mean_rise_m",  # the mean height within 40 mm, less this one's
    "unseen_share",  # the share of cells within 20 mm the camera did not see
    "small_opening",  # 1 when the smaller opening fits
    "tilt",  # the surface's slope at the cell (rise over run): a plate on edge, a ramp
    "finger_step_m",  # the higher finger footprint's top less the lower one's: lopsided
    "crown_m",  # the cell's height less the mean 15 mm either way along the closing axis
)
#: The shipped weights.
DEFAULT_WEIGHTS = "weights/grasp_success.npz"
#: Half-edges of the square neighbourhoods of the features, meters.
EDGE_RADIUS_M, PIN_RADIUS_M, UNSEEN_RADIUS_M = 0.012, 0.04, 0.02
#: Clearances and the heights between fingers are clipped to +- this, meters (a blocked
#: finger is -inf).
CLEARANCE_CLIP_M = 0.05
#: How far either way along the closing axis the crown is measured, meters; the slope is
#: clipped to this rise over run.
CROWN_M, TILT_CLIP = 0.015, 3.0


def _span(radius_m: float, cell_m: float) -> int:
    """Cells across a square of half-edge ``radius_m`` (odd)."""
    return 2 * max(1, int(round(radius_m / cell_m))) + 1


def grasp_features(heightmap: HeightMap, grasps: GraspMap, max_opening_m: float,
                   finger_radius_m: float) -> np.ndarray:
    """(H, W, F) :data:`FEATURES` of the grasp at every cell.

    Args:
        heightmap: the view; unseen cells count as the table for the heights.
        grasps: the geometric grasp map of that view: its quality, closing angle, chosen
            opening (m) and finger clearance (m, -inf where a finger is blocked).
        max_opening_m: the widest opening; narrower chosen ones are "small".
        finger_radius_m: a finger pad's footprint as a disk; the pads sit at half the
            opening plus this either side of the cell along the closing axis.
    """
    cell = heightmap.cell_m
    seen = np.isfinite(heightmap.height_m)
    h = np.where(seen, heightmap.height_m, 0.0).astype(float)
    pin = _span(PIN_RADIUS_M, cell)
    unseen = ndimage.uniform_filter((~seen).astype(float), _span(UNSEEN_RADIUS_M, cell),
                                    mode="nearest")
    r = max(1, int(round(finger_radius_m / cell)))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    finger_top = ndimage.maximum_filter(h, footprint=xx**2 + yy**2 <= r * r, mode="nearest")
    pad = grasps.width_m / 2 + finger_radius_m
    finger_step = np.abs(_along(finger_top, grasps.angle_rad, pad, cell)
                         - _along(finger_top, grasps.angle_rad, -pad, cell))
    sides = (_along(h, grasps.angle_rad, CROWN_M, cell)
             + _along(h, grasps.angle_rad, -CROWN_M, cell)) / 2
    dy, dx = np.gradient(ndimage.gaussian_filter(h, 1.0), cell)
    clip = CLEARANCE_CLIP_M
    return np.stack([
        grasps.quality,
        np.clip(np.nan_to_num(grasps.clearance_m, nan=-clip), -clip, clip),
        h,
        ndimage.maximum_filter(h, _span(EDGE_RADIUS_M, cell), mode="nearest") - h,
        ndimage.maximum_filter(h, pin, mode="nearest") - h,
        ndimage.uniform_filter(h, pin, mode="nearest") - h,
        unseen,
        (grasps.width_m < max_opening_m - 1e-6).astype(float),
        np.minimum(np.hypot(dx, dy), TILT_CLIP),
        np.minimum(finger_step, clip),
        np.clip(h - sides, -clip, clip),
    ], axis=-1)


def _along(a: np.ndarray, angle_rad: np.ndarray, distance_m: np.ndarray | float,
           cell_m: float) -> np.ndarray:
    """(H, W) ``a`` at the cell ``distance_m`` from each cell along its closing axis
    (angle in the world xy plane: columns are x, rows y), clipped to the grid."""
    rows, cols = np.indices(a.shape)
    steps = np.asarray(distance_m) / cell_m
    r = np.clip(np.rint(rows + steps * np.sin(angle_rad)).astype(int), 0, a.shape[0] - 1)
    c = np.clip(np.rint(cols + steps * np.cos(angle_rad)).astype(int), 0, a.shape[1] - 1)
    return a[r, c]


@dataclass(frozen=True)
class GraspSuccess:
    """The chance that a grasp holds something, given its predicted quality: linear
    between knots ``quality`` (ascending, in [0, 1]) and their ``success`` (non-decreasing,
    in [0, 1]).

    The default is the identity: the default grasp predictor's quality is a calibrated
    chance already (:class:`GraspSuccessModel` carries its own calibration). For another
    grasp network, measure the knots with ``benchmarks/calibrate_grasps.py`` on its own
    runs of development seeds.
    """

    quality: tuple[float, ...] = (0.0, 1.0)
    success: tuple[float, ...] = (0.0, 1.0)

    def __post_init__(self) -> None:
        q, s = np.asarray(self.quality, float), np.asarray(self.success, float)
        if q.shape != s.shape or q.size < 2:
            raise InputError("quality, success: need two or more knots of each, as many")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(s))):
            raise InputError("quality, success: must be finite")
        if np.any(np.diff(q) <= 0) or np.any(np.diff(s) < 0):
            raise InputError("quality must increase and success must not decrease")
        if q.min() < 0 or q.max() > 1 or s.min() < 0 or s.max() > 1:
            raise InputError("quality, success: must lie in [0, 1]")

    def __call__(self, quality):
        """The chance a grasp of this predicted quality holds something (a float, or an
        array of the shape of ``quality``)."""
        return np.interp(quality, self.quality, self.success)


@dataclass(frozen=True)
class GraspSuccessModel:
    """Logistic regression over standardized :data:`FEATURES`, then a calibration.

    Attributes:
        mean, std: (F,) feature standardization.
        weights: (F,) and ``bias``: the logit's.
        calibration: the logistic chance mapped to the rate measured among the grasps
            policies chose (the best of many candidates look better than they are), fitted
            by ``benchmarks/train_grasp_success.py --calibrate`` on development runs;
            the identity until then.
    """

    mean: np.ndarray
    std: np.ndarray
    weights: np.ndarray
    bias: float
    calibration: GraspSuccess = GraspSuccess()

    def probability(self, features: np.ndarray) -> np.ndarray:
        """(...,) the chance that each grasp lifts something, of (..., F) features."""
        return self.calibration(self.logistic(features))

    def logistic(self, features: np.ndarray) -> np.ndarray:
        """(...,) the logistic regression's chance, before the calibration."""
        return expit(((features - self.mean) / self.std) @ self.weights + self.bias)

    def save(self, path: Path) -> None:
        """Write the weights as plain arrays, with the feature names they expect."""
        np.savez(path, features=np.array(FEATURES), mean=self.mean, std=self.std,
                 weights=self.weights, bias=np.array(self.bias),
                 knots_quality=np.array(self.calibration.quality),
                 knots_success=np.array(self.calibration.success))

    @classmethod
    def load(cls, path: Path) -> GraspSuccessModel:
        """Read weights written by :meth:`save`.

        Raises:
            InputError: not such a file, fitted on other features, weights of other
                shapes or not finite (:func:`~fusebot.perception.weights_file.read_weights`),
                or calibration knots that are not a calibration.
        """
        a = read_weights(path, "a grasp-success model", FEATURES,
                         {"mean": ("F",), "std": ("F",), "weights": ("F",), "bias": (),
                          "knots_quality": ("K",), "knots_success": ("K",)})
        try:
            calibration = GraspSuccess(tuple(a["knots_quality"].tolist()),
                                       tuple(a["knots_success"].tolist()))
        except ValueError as err:
            raise InputError(f"weights: {path}: calibration knots: {err}") from None
        return cls(a["mean"], a["std"], a["weights"], float(a["bias"]), calibration)


@cache
def load_grasp_success(path: str | None = None) -> GraspSuccessModel:
    """The model at ``path``, or the one shipped in the package for None (each loaded
    once)."""
    return model_at(GraspSuccessModel.load, path, DEFAULT_WEIGHTS)
