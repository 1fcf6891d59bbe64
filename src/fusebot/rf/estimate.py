"""What the tag localizer says of a tag: its estimate, the quality of each direction, a
line scan's own coordinates, the volume searched (:func:`~fusebot.rf.localize.localize_tag`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from fusebot.geometry import Workspace
from fusebot.validation import InputError

#: An estimate whose largest standard deviation exceeds this is ambiguous, meters.
AMBIGUOUS_STD_M = 0.03


class Quality(StrEnum):
    OK = "ok"
    AMBIGUOUS = "ambiguous"
    TOO_FEW_READS = "too_few_reads"
    FAILED = "failed"  # the reads could not be fitted (see TagEstimate.reason)


class AxisQuality(StrEnum):
    """How well the reads fix the estimate along one direction."""

    OK = "ok"  # standard deviation at most AMBIGUOUS_STD_M
    WEAK = "weak"  # seen, but with a larger standard deviation
    UNOBSERVABLE = "unobservable"  # not seen at all (uncertainty.UNOBSERVABLE_STD_M)


@dataclass(frozen=True)
class Axis:
    """One principal direction of an estimate's uncertainty.

    Attributes:
        direction: (3,) unit vector, world frame.
        std_m: standard deviation along it, meters (inf when unobservable).
        quality: see :class:`AxisQuality`.
    """

    direction: np.ndarray
    std_m: float
    quality: AxisQuality


@dataclass(frozen=True)
class LineCoordinates:
    """An estimate from a straight-line scan in the coordinates the scan sees: the reads
    fix where along the line the tag is and how far from it, not the angle around it.

    Attributes:
        origin_m: (3,) a point of the line (the antennas' mean position), world frame.
        direction: (3,) unit vector along the line.
        along_m: the tag's position along the line from ``origin_m``, meters.
        radius_m: the tag's distance from the line, meters.
        covariance_m2: (2, 2) covariance of (along_m, radius_m).
    """

    origin_m: np.ndarray
    direction: np.ndarray
    along_m: float
    radius_m: float
    covariance_m2: np.ndarray

    @property
    def std_m(self) -> np.ndarray:
        """(2,) standard deviations of along_m and radius_m."""
        return np.sqrt(np.diag(self.covariance_m2))

    def of(self, point_m: np.ndarray) -> np.ndarray:
        """(2,) along-line position and distance from the line of (3,) ``point_m``."""
        offset = np.asarray(point_m, float) - self.origin_m
        along = float(offset @ self.direction)
        return np.array([along, float(np.linalg.norm(offset - along * self.direction))])


@dataclass(frozen=True)
class SearchVolume:
    """Axis-aligned box that must contain the tag, world frame, meters."""

    lower_m: tuple[float, float, float]
    upper_m: tuple[float, float, float]

    def __post_init__(self) -> None:
        lo, hi = np.asarray(self.lower_m, float), np.asarray(self.upper_m, float)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite([lo, hi])):
            raise InputError("volume: lower_m and upper_m must be 3 finite numbers each")
        if np.any(hi <= lo):
            raise InputError(f"volume: upper_m {tuple(hi.tolist())} must exceed lower_m "
                             f"{tuple(lo.tolist())}")

    @classmethod
    def above(cls, workspace: Workspace) -> SearchVolume:
        """The box from the table (z = 0) up to the workspace's height over its footprint."""
        return cls((workspace.x_min_m, workspace.y_min_m, 0.0),
                   (workspace.x_max_m, workspace.y_max_m, workspace.height_m))


@dataclass(frozen=True)
class TagEstimate:
    """Where one tag is.

    Attributes:
        epc: the tag.
        position_m: (3,) estimate in the world frame; None when ``quality`` is
            too_few_reads or failed.
        covariance_m2: (3, 3) covariance of ``position_m`` (None with no estimate).
        residual_rad: RMS phase residual at the estimate.
        n_reads: reads used.
        quality: ok, ambiguous (an unobservable direction or a rival peak), too_few_reads
            or failed.
        hologram_peak: normalised hologram value at the estimate, in [0, 1].
        reason: why there is no estimate (too_few_reads, failed), else None.
        at_bounds: the faces of the search volume the estimate stands on (within
            :data:`~fusebot.rf.localize.AT_BOUNDS_M`), named ``x-``, ``x+``, ``y-``,
            ``y+``, ``z-``, ``z+``: the fit was stopped there, so that coordinate says only
            "at least this far" (``z-`` is the table when the volume starts at it).
        unobservable: (K, 3) unit directions, K in 0..3, the reads do not fix (the
            covariance gives them the search volume's squared diagonal: anywhere in it).
        line: the estimate in a line scan's own coordinates (None unless the antennas
            moved along a straight line, :data:`~fusebot.rf.uncertainty.LINE_SPREAD_M`).
    """

    epc: str
    position_m: np.ndarray | None
    covariance_m2: np.ndarray | None
    residual_rad: float
    n_reads: int
    quality: Quality
    hologram_peak: float = 0.0
    reason: str | None = None
    at_bounds: tuple[str, ...] = ()
    unobservable: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3)))
    line: LineCoordinates | None = None

    @property
    def axes(self) -> tuple[Axis, ...]:
        """The covariance's principal directions, largest standard deviation last (the
        unobservable ones, std inf); empty with no estimate."""
        if self.covariance_m2 is None:
            return ()
        w, V = np.linalg.eigh(self.covariance_m2)
        axes = []
        for var, direction in zip(w, V.T, strict=True):
            if len(self.unobservable) and np.abs(self.unobservable @ direction).max() > 0.5:
                axes.append(Axis(direction, float("inf"), AxisQuality.UNOBSERVABLE))
                continue
            std = float(np.sqrt(max(var, 0.0)))
            good = AxisQuality.OK if std <= AMBIGUOUS_STD_M else AxisQuality.WEAK
            axes.append(Axis(direction, std, good))
        return tuple(sorted(axes, key=lambda ax: ax.std_m))

    @property
    def std_m(self) -> np.ndarray | None:
        """(3,) standard deviations along the covariance's principal axes, largest last
        (inf along an unobservable direction)."""
        return None if self.covariance_m2 is None else np.array([ax.std_m for ax in self.axes])

    @property
    def observable_std_m(self) -> float | None:
        """The largest standard deviation along a direction the reads see, meters."""
        seen = [ax.std_m for ax in self.axes if ax.quality != AxisQuality.UNOBSERVABLE]
        return max(seen) if seen else None


@dataclass(frozen=True)
class Localization:
    """Every tag heard in a batch of reads.

    Attributes:
        estimates: EPC -> estimate, for every EPC that answered.
        unknown_epcs: EPCs that answered but are not in the tag database (still localized).
    """

    estimates: dict[str, TagEstimate]
    unknown_epcs: tuple[str, ...]
