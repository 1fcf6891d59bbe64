"""Localizing an RFID tag from backscatter phase measured along the antenna's path.

Model (paper Sec. IV-B and VI; Tagoram, RFind): a read at antenna position ``a_n`` and
frequency ``f_n`` has phase ``theta_n = 4 pi f_n |p - a_n| / c + o_k`` where ``o_k`` is an
unknown offset of channel ``k`` (reader chain and tag chip). Two steps:

1. **Coarse search**: a synthetic-aperture hologram over a grid of the search volume,
   coherent within each channel and incoherent across channels (the offsets are unknown):
   ``H(p) = sum_k |sum_{n in k} exp(j (theta_n - 4 pi f_n |p - a_n| / c))|^2``, normalised
   to [0, 1]. The mirror image of a planar scan is excluded by the volume (tags lie below).
2. **Refinement**: robust nonlinear least squares (soft-L1) on the chordal phase residual
   ``exp(j theta_n) - exp(j (4 pi f_n d_n / c + o_k))`` with the offsets ``o_k`` projected
   out in closed form (variable projection), with an analytic Jacobian. Free-space fits
   from the best hologram peaks seed the final model: a two-ray channel (line of sight
   plus the table's mirror image, reflection coefficient estimated), since the searcher
   knows where the table is, and, given the pile's surface, the delay through the items
   over the tag (:class:`~fusebot.rf.overburden.Overburden`). The final model is fitted
   from the two best seeds and from the best moved lower
   (``LocalizerConfig.lower_restarts_m``) on the hologram's subset of reads, then its two
   best fits on all reads; the lowest cost wins.

The covariance comes from the Jacobian at the solution, the table's parameter
marginalised out. A direction the reads cannot see (the angle around a straight-line
scan) is reported as unobservable (``TagEstimate.unobservable``, ``axes``), not as a huge
or a numerically tiny variance, and the estimate is flagged ambiguous; a line scan's
estimate also comes in the coordinates it does see (``TagEstimate.line``: along the line,
distance from it). Along the directions seen, the covariance also carries, to first
order, how far the excess model's own error moves the fit
(``LocalizerConfig.excess_scale_std``, ``excess_tilt_std_m``), and the error the channel
model misses, calibrated (``model_error_std_m``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from scipy import ndimage
from scipy.optimize import least_squares

from fusebot.geometry import Workspace
from fusebot.rf.database import TagDatabase
from fusebot.rf.overburden import ExcessModel
from fusebot.robot import RFIDReads

#: Speed of light, m/s.
C_M_S = 299_792_458.0
#: Below this many reads, or antenna positions spread less than MIN_APERTURE_M, no estimate.
MIN_READS = 12
MIN_APERTURE_M = 0.05
#: The phase noise the covariance assumes at least (phase quantization and thermal noise of
#: real readers), radians; keeps unobservable directions visible on noise-free data.
PHASE_NOISE_FLOOR_RAD = 0.01
#: An estimate this close to a face of the search volume stands on it, meters.
AT_BOUNDS_M = 1e-3
#: An estimate whose largest standard deviation exceeds this is ambiguous, meters.
AMBIGUOUS_STD_M = 0.03
#: A direction along which the reads alone leave a standard deviation above this is
#: unobservable (the scan cannot see it: the ring around a line scan), meters.
UNOBSERVABLE_STD_M = 0.2
#: Antenna positions whose RMS distance from their best-fit line is below this are a line
#: scan: the estimate also comes as along-line position and distance from the line, meters.
LINE_SPREAD_M = 0.01
#: A refined hologram peak whose fit cost is within this factor of the best one, farther
#: than PEAK_SEPARATION_M from it, makes the estimate ambiguous.
RIVAL_COST_RATIO = 1.1
PEAK_SEPARATION_M = 0.05


class Quality(StrEnum):
    OK = "ok"
    AMBIGUOUS = "ambiguous"
    TOO_FEW_READS = "too_few_reads"
    FAILED = "failed"  # the reads could not be fitted (see TagEstimate.reason)


class AxisQuality(StrEnum):
    """How well the reads fix the estimate along one direction."""

    OK = "ok"  # standard deviation at most AMBIGUOUS_STD_M
    WEAK = "weak"  # seen, but with a larger standard deviation
    UNOBSERVABLE = "unobservable"  # not seen at all (UNOBSERVABLE_STD_M)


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
            raise ValueError("volume: lower_m and upper_m must be 3 finite numbers each")
        if np.any(hi <= lo):
            raise ValueError(f"volume: upper_m {tuple(hi.tolist())} must exceed lower_m "
                             f"{tuple(lo.tolist())}")  # fmt: skip

    @classmethod
    def above(cls, workspace: Workspace) -> SearchVolume:
        """The box from the table (z = 0) up to the workspace's height over its footprint."""
        return cls((workspace.x_min_m, workspace.y_min_m, 0.0),
                   (workspace.x_max_m, workspace.y_max_m, workspace.height_m))  # fmt: skip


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
            :data:`AT_BOUNDS_M`), named ``x-``, ``x+``, ``y-``, ``y+``, ``z-``, ``z+``: the fit
            was stopped there, so that coordinate says only "at least this far" (``z-`` is
            the table when the volume starts at it).
        unobservable: (K, 3) unit directions, K in 0..3, the reads do not fix (the
            covariance gives them the search volume's squared diagonal: anywhere in it).
        line: the estimate in a line scan's own coordinates (None unless the antennas
            moved along a straight line, :data:`LINE_SPREAD_M`).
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
class LocalizerConfig:
    """Tuning of :func:`localize_tag`.

    Attributes:
        coarse_step_m: hologram grid spacing (keep below a quarter wavelength, ~8 cm at UHF).
        coarse_max_reads: reads used for the hologram and the free-space fits that seed
            the final ones (evenly subsampled), for speed.
        n_peaks: hologram peaks refined.
        soft_l1_scale: residual scale where the robust loss turns linear (chordal units).
        table_z_m: height of the flat table the tags lie on; the refinement then fits a
            two-ray channel (line of sight plus the table's image) and estimates the
            table's reflection. None: free space.
        table_permittivity: with a range (low, high), the table reflects as a dielectric
            (Fresnel's coefficient for the wave polarized along it, at each read's angle of
            incidence) whose permittivity is estimated within the range (2-5: wood,
            laminate, particle board). None: one reflection coefficient for every angle,
            estimated within ``table_reflection`` +- ``table_reflection_tolerance``.
            Either way it is bounded: left free, the tag's height and the reflection trade
            off and the fit is flat over several cm of height; multipath residuals are too
            correlated for a soft prior to break the tie.
        lower_restarts_m: the best free-space fit also seeds two-ray fits this much lower.
            Near the table the line of sight and its image nearly coincide, and a fit
            started from above settles in a twin minimum several cm too high.
        tolerance: the fits stop when the cost, the position (relative to its norm: 1e-4
            is 0.03 mm here) or the gradient change by less than this.
        phase_period_rad: the reported phase is modulo this: 2 pi, or pi for readers with
            the pi ambiguity (the fits then compare doubled phases, exp(2 j theta), whose
            offsets per channel are as unknown as the phases' own).
        excess_scale_std, excess_tilt_std_m: how wrong the overburden's excess paths are
            for one tag, carried into the covariance (not fitted): a factor
            ``1 + N(0, excess_scale_std^2)`` on all of them, plus ``N(0, excess_tilt_std_m^2)``
            times each path's unit direction along x and along y (the tag's own item on one
            side of it). Measured against the world's true excess on the seed-1 piles by
            ``benchmarks/excess_oracle.py``, the search's scan: 0.75 and 0.38 cm RMS.
        model_error_std_m: (horizontal, vertical) standard deviation of what the channel
            model misses (multipath off items and the arm, the tag's pattern, the arm's
            pose error), added to the covariance of every estimate; estimated by
            ``benchmarks/calibrate_rf_uncertainty.py`` on development piles as the error
            the rest of the covariance does not explain (seed 1, pile sets 100-107, 70
            tags: 0.74 and 0.81 cm).
    """

    coarse_step_m: float = 0.04
    coarse_max_reads: int = 256
    n_peaks: int = 3
    soft_l1_scale: float = 0.3
    table_z_m: float | None = 0.0
    table_permittivity: tuple[float, float] | None = (2.0, 5.0)
    table_reflection: float = -0.3
    table_reflection_tolerance: float = 0.1
    lower_restarts_m: tuple[float, ...] = (0.04, 0.08)
    tolerance: float = 1e-4
    excess_scale_std: float = 0.75
    excess_tilt_std_m: float = 0.004
    model_error_std_m: tuple[float, float] = (0.0074, 0.0081)
    phase_period_rad: float = 2 * np.pi

    def __post_init__(self) -> None:
        if not any(np.isclose(self.phase_period_rad, p) for p in (np.pi, 2 * np.pi)):
            raise ValueError(f"phase_period_rad: pi or 2 pi, got {self.phase_period_rad}")
        eps = self.table_permittivity
        if eps is not None and not (len(eps) == 2 and 1.0 < eps[0] < eps[1] < np.inf):
            raise ValueError(f"table_permittivity: need 1 < low < high, got {eps}")
        err = np.asarray(self.model_error_std_m, dtype=float)
        if err.shape != (2,) or not np.all(np.isfinite(err)) or np.any(err < 0):
            raise ValueError("model_error_std_m: need (horizontal, vertical), two finite "
                             f"numbers >= 0, got {self.model_error_std_m}")  # fmt: skip

    @property
    def harmonic(self) -> int:
        """1 for phases over 2 pi, 2 for phases modulo pi (the fits use exp(j h theta))."""
        return int(round(2 * np.pi / self.phase_period_rad))

    def table(self) -> _Table | None:
        """The table model the final fits use (None: free space)."""
        if self.table_z_m is None:
            return None
        return _Table(self.table_z_m, self.table_permittivity is not None)

    def table_bounds(self) -> tuple[float, float, float]:
        """(start, lower, upper) of the table's fitted parameter: its permittivity (a
        Fresnel table) or its reflection coefficient."""
        if self.table_permittivity is not None:
            low, high = self.table_permittivity
            return float(np.sqrt(low * high)), low, high
        g0, dg = self.table_reflection, self.table_reflection_tolerance
        return g0, g0 - dg, g0 + dg


@dataclass(frozen=True)
class _Table:
    """The table in the final fits: its height, and whether x[3] is its permittivity
    (Fresnel's TE coefficient at each read's incidence) or one reflection coefficient."""

    z_m: float
    fresnel: bool


def _check_reads(antenna_m, frequency_hz, phase_rad):
    a = np.asarray(antenna_m, dtype=float)
    f = np.asarray(frequency_hz, dtype=float)
    th = np.asarray(phase_rad, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"antenna_m: expected shape (N, 3), got {a.shape}")
    if len(a) == 0:
        raise ValueError("antenna_m: no reads")
    for name, v in (("frequency_hz", f), ("phase_rad", th)):
        if v.shape != (len(a),):
            raise ValueError(f"{name}: expected shape ({len(a)},), got {v.shape}")
    for name, v in (("antenna_m", a), ("frequency_hz", f), ("phase_rad", th)):
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name}: contains NaN or inf")
    if np.any(f <= 0):
        raise ValueError("frequency_hz: must be positive")
    return a, f, th


def hologram(
    points_m: np.ndarray, antenna_m: np.ndarray, wavenumber: np.ndarray, phasor: np.ndarray,
    channel: np.ndarray, n_channels: int,
) -> np.ndarray:  # fmt: skip
    """Normalised hologram ``H`` (see module doc) at (G, 3) ``points_m``.

    Args:
        antenna_m: (N, 3) antenna positions.
        wavenumber: (N,) round-trip wavenumbers 4 pi f / c, rad/m.
        phasor: (N,) measured unit phasors exp(j theta).
        channel: (N,) int channel index of each read in [0, n_channels).
    Returns:
        (G,) values in [0, 1].
    """
    counts = np.bincount(channel, minlength=n_channels).astype(float)
    onehot = np.zeros((len(channel), n_channels))
    onehot[np.arange(len(channel)), channel] = 1.0
    # Per-channel weights [Re | Im] (N, 2K); steering exp(-j phase) = cos - j sin, with the
    # phase in float32 (its sin and cos are vectorised; 1e-5 rad of rounding at 50 rad).
    weights = np.concatenate([phasor.real[:, None] * onehot, phasor.imag[:, None] * onehot],
                             axis=1).astype(np.float32)  # fmt: skip
    antenna_sq = (antenna_m**2).sum(axis=1)
    out = np.zeros(len(points_m))
    chunk = max(1, 2**21 // len(antenna_m))  # points per block: ~2M phases, ~50 MB
    for start in range(0, len(points_m), chunk):
        p = points_m[start : start + chunk]
        d2 = (p**2).sum(axis=1)[:, None] + antenna_sq[None, :] - 2 * p @ antenna_m.T
        phase = (np.sqrt(np.maximum(d2, 0.0)) * wavenumber[None, :]).astype(np.float32)
        cos_w, sin_w = np.cos(phase) @ weights, np.sin(phase) @ weights  # (G, 2K)
        real = cos_w[:, :n_channels] + sin_w[:, n_channels:]
        imag = cos_w[:, n_channels:] - sin_w[:, :n_channels]
        out[start : start + chunk] = (real**2 + imag**2).sum(axis=1)
    return out / float((counts**2).sum())


def _model_phasor(x, antenna_m, frequency_hz, table, excess=None, with_jacobian=False):
    """Unit phasors exp(j theta) the channel model predicts, offsets excluded.

    ``x`` is (3,) a position, or (4,) a position and the table's parameter when ``table``
    (a :class:`_Table`) is given: two-ray channel, line of sight plus the image in the
    plane z = table.z_m, round trip = one way squared; the image is weighted by the
    one-way reflection coefficient x[3], or by Fresnel's TE coefficient of a dielectric of
    permittivity x[3] at the image path's angle of incidence. ``excess``, if given, maps the
    position (and a flag asking for the (N, 3) gradient too) to the (N,) extra one-way
    electrical length of the line of sight through the items over the tag
    (:class:`~fusebot.rf.overburden.Overburden`); the short reflected path is kept in free
    space.

    Returns:
        (N,) complex phasors and, ``with_jacobian``, their (N, len(x)) derivatives (the
        excess's derivative is :class:`~fusebot.rf.overburden.Overburden`'s), else None.
    """
    k1 = 2 * np.pi * frequency_hz / C_M_S
    los = x[:3] - antenna_m
    d = np.linalg.norm(los, axis=1)
    grad_d = los / d[:, None] if with_jacobian else None  # (N, 3)
    if excess is not None and with_jacobian:
        e, grad_e = excess(x[:3], True)
        d, grad_d = d + e, grad_d + grad_e
    elif excess is not None:
        d = d + excess(x[:3])
    if table is None:
        model = np.exp(2j * k1 * d)
        return model, (2j * k1 * model)[:, None] * grad_d if with_jacobian else None
    image = np.array([x[0], x[1], 2 * table.z_m - x[2]]) - antenna_m
    d_img = np.linalg.norm(image, axis=1)
    direct = np.exp(-1j * k1 * d) / d
    mirrored = np.exp(-1j * k1 * d_img) / d_img
    if table.fresnel:  # TE coefficient at incidence cos_i = -image_z / d_img
        cos_i = -image[:, 2] / d_img
        root = np.sqrt(x[3] - 1.0 + cos_i**2)
        gamma = (cos_i - root) / (cos_i + root)
    else:
        gamma = np.full(len(d), x[3])
    one_way = direct + gamma * mirrored
    model = (np.conj(one_way) / np.abs(one_way)) ** 2  # the phase of one_way**2, negated
    if not with_jacobian:
        return model, None
    d_img_dp = image * [1, 1, -1] / d_img[:, None]  # (N, 3): d(d_img)/d(x[:3])
    d_mirrored = ((-1j * k1 - 1 / d_img) * mirrored)[:, None] * d_img_dp
    if table.fresnel:
        denominator = root * (cos_i + root) ** 2
        d_gamma_d_cos = 2 * (x[3] - 1.0) / denominator
        d_gamma_d_eps = -cos_i / denominator
        d_cos_dp = -cos_i[:, None] * d_img_dp / d_img[:, None]
        d_cos_dp[:, 2] += 1.0 / d_img
        d_gamma_dp = d_gamma_d_cos[:, None] * d_cos_dp
    else:
        d_gamma_dp, d_gamma_d_eps = np.zeros((len(d), 3)), np.ones(len(d))
    d_one_way = np.concatenate([
        ((-1j * k1 - 1 / d) * direct)[:, None] * grad_d + gamma[:, None] * d_mirrored
        + d_gamma_dp * mirrored[:, None],
        (d_gamma_d_eps * mirrored)[:, None],
    ], axis=1)  # fmt: skip
    return model, -2j * model[:, None] * (d_one_way / one_way[:, None]).imag


def _projected(x, antenna_m, frequency_hz, phasor, channel, n_channels, table,
               excess=None, harmonic=1, with_jacobian=False):  # fmt: skip
    """Complex residuals ``phasor - model * exp(j o_k)`` with the offsets ``o_k`` solved in
    closed form, o_k = angle(c_k), c_k = sum_{n in k} phasor_n conj(model_n), and, when asked,
    their (N, len(x)) derivatives (the offsets' dependence on ``x`` included). With
    ``harmonic`` h, ``phasor`` is exp(j h theta) and the model is raised to h likewise."""
    model, d_model = _model_phasor(x, antenna_m, frequency_hz, table, excess, with_jacobian)
    if harmonic != 1:
        if with_jacobian:
            d_model = harmonic * (model ** (harmonic - 1))[:, None] * d_model
        model = model**harmonic
    corr = _channel_sums(phasor * model.conj(), channel, n_channels)
    size = np.abs(corr)  # 0 for a channel none of these reads is on
    unit = np.divide(corr, size, out=np.ones_like(corr), where=size > 0)[channel]
    residual = phasor - model * unit
    if not with_jacobian:
        return residual, None
    d_corr = np.stack(
        [_channel_sums(phasor * np.conj(col), channel, n_channels) for col in d_model.T], axis=1
    )  # (K, P)
    d_unit = 1j * unit[:, None] * (np.conj(unit)[:, None] * d_corr[channel]).imag
    d_unit /= size[channel, None]  # > 0: every read's channel has a read
    return residual, -(d_model * unit[:, None] + model[:, None] * d_unit)


def _channel_sums(values, channel, n_channels):
    """(K,) sums of complex (N,) ``values`` per channel."""
    return np.bincount(channel, weights=values.real, minlength=n_channels) + 1j * np.bincount(
        channel, weights=values.imag, minlength=n_channels
    )


def _residuals(x, *args):
    """Stacked real and imaginary chordal residuals (2N,) of the reads at ``x``; ``args``
    as :func:`_projected`'s after ``x``."""
    r, _ = _projected(x, *args, with_jacobian=False)
    return np.concatenate([r.real, r.imag])


def _jacobian(x, *args):
    """(2N, len(x)) derivatives of :func:`_residuals`."""
    _, jac = _projected(x, *args, with_jacobian=True)
    return np.concatenate([jac.real, jac.imag])


def _refine(args, x0, lower, upper, cfg):
    """The robust fit from ``x0``, moved into [``lower``, ``upper``] first (grid points and
    restarts can fall a rounding outside the volume)."""
    x0 = np.clip(x0, lower, upper)
    scale = np.full(len(x0), 0.01)  # 1 cm; the table's parameter: 5 % of its range
    scale[3:] = 0.05 * (np.asarray(upper)[3:] - np.asarray(lower)[3:])
    return least_squares(_residuals, x0, jac=_jacobian, args=args, bounds=(lower, upper),
                         loss="soft_l1", f_scale=cfg.soft_l1_scale, x_scale=scale,
                         ftol=cfg.tolerance, xtol=cfg.tolerance, gtol=cfg.tolerance)  # fmt: skip


def localize_tag(
    antenna_m: np.ndarray,
    frequency_hz: np.ndarray,
    phase_rad: np.ndarray,
    volume: SearchVolume,
    epc: str = "",
    config: LocalizerConfig | None = None,
    overburden: ExcessModel | None = None,
    offset_group: np.ndarray | None = None,
) -> TagEstimate:
    """Localize one tag from its reads.

    Args:
        antenna_m: (N, 3) antenna positions in the world frame, meters.
        frequency_hz: (N,) carrier frequency of each read.
        phase_rad: (N,) reported phase of each read (see module doc for the convention).
        volume: where the tag may be.
        epc: carried into the result.
        overburden: the items over the tag, usually the pile's surface seen by the camera
            (:class:`~fusebot.rf.overburden.Overburden`; any
            :class:`~fusebot.rf.overburden.ExcessModel`); the final fits then charge the
            delay through them. None: nothing over any tag.
        offset_group: (N,) labels of the reads that share one unknown phase offset
            (:func:`offset_groups`); default: the reads on one frequency.

    Raises:
        ValueError: malformed input (wrong shapes, NaN or inf, no reads), naming the argument.
    """
    cfg = config or LocalizerConfig()
    a, f, th = _check_reads(antenna_m, frequency_hz, phase_rad)
    aperture = float(np.linalg.norm(a.max(axis=0) - a.min(axis=0)))
    if len(a) < MIN_READS or aperture < MIN_APERTURE_M:
        return TagEstimate(epc, None, None, float("nan"), len(a), Quality.TOO_FEW_READS,
                           reason=f"{len(a)} reads (at least {MIN_READS}) over "
                                  f"{aperture:.3f} m (at least {MIN_APERTURE_M} m)")  # fmt: skip
    if offset_group is None:
        offset_group = f
    elif np.shape(offset_group) != (len(a),):
        raise ValueError(f"offset_group: expected shape ({len(a)},), got {np.shape(offset_group)}")
    _, channel = np.unique(offset_group, return_inverse=True)
    channel = channel.ravel()
    n_groups = int(channel.max()) + 1
    m = cfg.harmonic
    k = m * 4 * np.pi * f / C_M_S
    phasor = np.exp(1j * m * th)

    lo, hi = np.asarray(volume.lower_m), np.asarray(volume.upper_m)
    top = hi.copy()
    if overburden is not None:  # the tag is in the pile: search no higher than its top
        top[2] = max(min(hi[2], overburden.top_m + cfg.coarse_step_m), lo[2])
    axes = [np.arange(lo[i], top[i] + 1e-9, cfg.coarse_step_m) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    sub = np.linspace(0, len(a) - 1, min(len(a), cfg.coarse_max_reads)).astype(int)
    holo = hologram(grid.reshape(-1, 3), a[sub], k[sub], phasor[sub], channel[sub], n_groups)
    holo = holo.reshape(grid.shape[:3])
    peaks = np.flatnonzero((holo == ndimage.maximum_filter(holo, size=3)).ravel())
    peaks = peaks[np.argsort(holo.ravel()[peaks])[::-1][: cfg.n_peaks]]

    # Free-space fits, then the final channel model, screened on the hologram's reads; the
    # two best candidates are refined on all reads.
    few = (a[sub], f[sub], phasor[sub], channel[sub], n_groups)
    seeds = sorted((_refine((*few, None, None, m), grid.reshape(-1, 3)[idx], lo, hi, cfg)
                    for idx in peaks), key=lambda ft: ft.cost)[:2]  # fmt: skip
    starts, bounds = [ft.x for ft in seeds], (lo, hi)
    table = cfg.table()
    if table is not None:
        # The table's permittivity or reflection coefficient is fitted within its range.
        g0, g_low, g_high = cfg.table_bounds()
        starts = [np.append(x, g0) for x in starts]
        starts += [np.r_[starts[0][:2], max(starts[0][2] - dz, lo[2]), g0]
                   for dz in cfg.lower_restarts_m]  # fmt: skip
        bounds = (np.append(lo, g_low), np.append(hi, g_high))
    excess = few_excess = None
    if overburden is not None:
        excess = _excess_fn(overburden, a)
        few_excess = _excess_fn(overburden, a[sub])
    candidates = sorted((_refine((*few, table, few_excess, m), x0, *bounds, cfg)
                         for x0 in starts), key=lambda ft: ft.cost)[:2]  # fmt: skip
    args = (a, f, phasor, channel, n_groups, table, excess, m)
    fits = [_refine(args, ft.x, *bounds, cfg) for ft in candidates]
    fits.sort(key=lambda ft: ft.cost)
    best = fits[0]
    rival = any(
        fit.cost <= RIVAL_COST_RATIO * best.cost
        and np.linalg.norm(fit.x[:3] - best.x[:3]) > PEAK_SEPARATION_M
        for fit in fits[1:]
    )
    score = float(hologram(best.x[None, :3], a, k, phasor, channel, n_groups)[0])
    r = _residuals(best.x, *args)
    cov, unseen = _position_covariance(best, r, args, cfg, float(np.linalg.norm(hi - lo)))
    chordal = np.sqrt(r[: len(a)] ** 2 + r[len(a) :] ** 2)
    residual = float(np.sqrt(np.mean((2 * np.arcsin(np.clip(chordal / 2, 0, 1))) ** 2))) / m
    ambiguous = rival or float(np.sqrt(np.linalg.eigvalsh(cov).max())) > AMBIGUOUS_STD_M
    return TagEstimate(
        epc, best.x[:3].copy(), cov, residual, len(a),
        Quality.AMBIGUOUS if ambiguous else Quality.OK, score,
        at_bounds=_faces_touched(best.x[:3], lo, hi), unobservable=unseen,
        line=_line_coordinates(a, best.x[:3], cov, unseen),
    )  # fmt: skip


def _line_coordinates(antenna_m: np.ndarray, position_m: np.ndarray, cov: np.ndarray,
                      unseen: np.ndarray) -> LineCoordinates | None:  # fmt: skip
    """``position_m`` (3,) with covariance ``cov`` (3, 3) in the coordinates of the line
    the (N, 3) ``antenna_m`` lie on (None when they are not on one, :data:`LINE_SPREAD_M`).
    Of the (K, 3) ``unseen`` directions, those around the line are left out of the
    covariance; one along the line or away from it keeps its volume-sized variance."""
    origin = antenna_m.mean(axis=0)
    _, spread, Vt = np.linalg.svd(antenna_m - origin, full_matrices=False)
    if spread[1] / np.sqrt(len(antenna_m)) >= LINE_SPREAD_M:
        return None
    direction = Vt[0]
    offset = position_m - origin
    along = float(offset @ direction)
    radial = offset - along * direction
    radius = float(np.linalg.norm(radial))
    jac = np.stack([direction, radial / max(radius, 1e-9)])  # d(along, radius)/d(position)
    around = unseen[np.abs(unseen @ jac.T).max(axis=1) < 0.3] if len(unseen) else unseen
    keep = np.eye(3) - around.T @ around
    return LineCoordinates(origin, direction, along, radius, jac @ keep @ cov @ keep @ jac.T)


def _position_covariance(fit, r, args, cfg: LocalizerConfig, span_m: float,
                         ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The (3, 3) covariance, m^2, of the position of ``fit`` (a least-squares result whose
    residuals are (2N,) ``r``; ``args`` as :func:`_residuals`'s), and the (K, 3) unit
    directions the reads cannot see (:data:`UNOBSERVABLE_STD_M`).

    Along the directions seen: the Jacobian's covariance (the table's parameter
    marginalised out), plus what the excess model's own error moves the estimate by, plus
    the model's error (``LocalizerConfig.model_error_std_m``). Along an unseen direction
    the variance is ``span_m`` squared: anywhere in the search volume."""
    a, f, channel, n_groups, excess, m = args[0], args[1], args[3], args[4], args[6], args[7]
    dof = max(len(r) - len(fit.x) - n_groups, 1)
    sigma2 = max(float(r @ r) / dof, (m * PHASE_NOISE_FLOOR_RAD) ** 2)
    # Multipath residuals are correlated over about half a wavelength of antenna motion:
    # count independent reads as the half wavelengths each offset group's reads cover.
    sigma2 *= max(len(a) / _independent_reads(a, channel, C_M_S / f.max()), 1.0)
    info = fit.jac.T @ fit.jac
    position = info[:3, :3]
    if len(info) > 3 and info[3, 3] > 0:  # the table's parameter, marginalised out
        position = position - np.outer(info[:3, 3], info[3, :3]) / info[3, 3]
    w, V = np.linalg.eigh(position)
    seen = w * UNOBSERVABLE_STD_M**2 > sigma2
    basis = V[:, seen]
    cov = (basis / w[seen]) @ basis.T * sigma2
    xy, z = cfg.model_error_std_m
    extra = np.diag([xy**2, xy**2, z**2])
    if excess is not None:
        extra = extra + _excess_model_covariance(fit.x, args, cfg)
    project = basis @ basis.T
    cov += project @ extra @ project
    unseen = V[:, ~seen]
    return cov + unseen @ unseen.T * span_m**2, unseen.T


def _faces_touched(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[str, ...]:
    """The faces of the box [``lower``, ``upper``] (3,) that (3,) ``x`` stands on."""
    faces = []
    for axis, name in enumerate("xyz"):
        if x[axis] - lower[axis] < AT_BOUNDS_M:
            faces.append(f"{name}-")
        if upper[axis] - x[axis] < AT_BOUNDS_M:
            faces.append(f"{name}+")
    return tuple(faces)


def _independent_reads(antenna_m: np.ndarray, group: np.ndarray, wavelength_m: float) -> float:
    """How many independent reads (N, 3) ``antenna_m`` in offset groups ``group`` (N,) are
    worth when their residuals are correlated over half a wavelength of antenna motion:
    per group, each continuous stretch of path (reads in order less than a quarter
    wavelength apart) counts its length over half a wavelength, and at least one. A reader
    that reads every channel along the whole path gets channels x path / (lambda / 2); a
    hopping one, whose channels each cover a few short stays, far fewer."""
    order = np.argsort(group, kind="stable")
    steps = np.linalg.norm(np.diff(antenna_m[order], axis=0), axis=1)
    joined = (group[order][1:] == group[order][:-1]) & (steps < wavelength_m / 4)
    stretch = np.concatenate([[0], np.cumsum(~joined)])
    length = np.bincount(stretch[1:], weights=np.where(joined, steps, 0.0),
                         minlength=stretch[-1] + 1)  # fmt: skip
    return float(np.maximum(length / (wavelength_m / 2), 1.0).sum())


def _excess_model_covariance(x, args, cfg: LocalizerConfig) -> np.ndarray:
    """(3, 3) covariance, m^2, of the position fitted at ``x`` (``args`` as
    :func:`_residuals`'s, the seventh the excess) that comes from the excess model's error
    (``LocalizerConfig.excess_scale_std``, ``excess_tilt_std_m``), to first order: each
    error pattern ``delta`` of the (N,) excess paths moves the least-squares fit by
    ``-pinv(J) dr/d(delta)``."""
    antenna_m, excess = args[0], args[6]
    toward = antenna_m - x[:3]
    toward /= np.linalg.norm(toward, axis=1, keepdims=True)
    at_x = excess(x[:3])
    tilt = cfg.excess_tilt_std_m
    patterns = [cfg.excess_scale_std * at_x, tilt * toward[:, 0], tilt * toward[:, 1]]
    jac = _jacobian(x, *args)
    step = 1e-3  # of each pattern; the residuals are smooth in the excess
    cov = np.zeros((3, 3))
    for delta in patterns:
        up, down = (_residuals(x, *args[:6], _fixed(at_x + sign * step * delta), *args[7:])
                    for sign in (1, -1))  # fmt: skip
        move = np.linalg.lstsq(jac, (up - down) / (2 * step), rcond=None)[0][:3]
        cov += np.outer(move, move)
    return cov


def _fixed(values: np.ndarray):
    """An excess function (see :func:`_model_phasor`) that returns ``values`` anywhere."""
    return lambda p, with_gradient=False: values


def _excess_fn(overburden: ExcessModel, antenna_m: np.ndarray):
    """(position, with_gradient) -> the (N,) excess path of each read (and its (N, 3)
    gradient), computed once per distinct antenna position (reads on all channels share
    one)."""
    positions, inverse = np.unique(antenna_m, axis=0, return_inverse=True)
    inverse = inverse.ravel()

    def excess(p, with_gradient=False):
        if not with_gradient:
            return overburden.excess_path_m(p, positions)[inverse]
        e, grad = overburden.excess_path_m(p, positions, with_gradient=True)
        return e[inverse], grad[inverse]

    return excess


@dataclass(frozen=True)
class Localization:
    """Every tag heard in a batch of reads.

    Attributes:
        estimates: EPC -> estimate, for every EPC that answered.
        unknown_epcs: EPCs that answered but are not in the tag database (still localized).
    """

    estimates: dict[str, TagEstimate]
    unknown_epcs: tuple[str, ...]


def offset_groups(reads: RFIDReads, calibrated: bool = False, per_visit: bool = False,
                  ) -> np.ndarray:  # fmt: skip
    """(N,) int labels of the reads that share one unknown phase offset: one per antenna
    port and channel (the reader's chain and the tag's chip at that frequency); with the
    reader's offsets already removed (:func:`remove_offsets`), one per antenna port (the
    tag's chip, taken as flat over the band); ``per_visit``, for a reader that relocks
    with a new phase on every hop: one per stay on a channel (in time order, a new stay
    wherever the channel changes), and per port."""
    port = np.asarray(reads.antenna_port, dtype=int)
    if per_visit:
        order = np.argsort(reads.timestamp_s, kind="stable")
        f = reads.frequency_hz[order]
        visit = np.empty(len(f), dtype=int)
        visit[order] = np.cumsum(np.r_[True, np.diff(f) != 0])
        keys = np.column_stack([port, visit])
    elif calibrated:
        keys = port[:, None]
    else:
        keys = np.column_stack([port, reads.frequency_hz])
    return np.unique(keys, axis=0, return_inverse=True)[1].ravel()


def remove_offsets(reads: RFIDReads, offsets_rad: dict[tuple[int, float], float]) -> RFIDReads:
    """``reads`` with a known phase offset per (antenna port, frequency in Hz) subtracted
    (a calibration of the reader: measured once with a tag at a known place).

    Raises:
        ValueError: a read's port and frequency has no offset, or an offset is not finite.
    """
    known = {(int(p), float(f)): float(o) for (p, f), o in offsets_rad.items()}
    if not all(np.isfinite(v) for v in known.values()):
        raise ValueError("offsets_rad: every offset must be finite")
    pairs = [(int(p), float(f)) for p, f in zip(reads.antenna_port, reads.frequency_hz,
                                                 strict=True)]  # fmt: skip
    missing = sorted(set(pairs) - set(known))
    if missing:
        raise ValueError(f"offsets_rad: no offset for antenna port, frequency {missing[0]}")
    offset = np.array([known[pair] for pair in pairs])
    return dataclasses.replace(reads, phase_rad=np.mod(reads.phase_rad - offset, 2 * np.pi))


def localize_tags(
    reads: RFIDReads,
    volume: SearchVolume,
    database: TagDatabase | None = None,
    config: LocalizerConfig | None = None,
    overburden: ExcessModel | None = None,
    calibrated: bool = False,
    per_visit: bool = False,
) -> Localization:
    """Localize every tag in ``reads`` (see :func:`localize_tag`), one unknown phase
    offset per antenna port and channel (per port only when ``calibrated``: the reads'
    reader offsets were removed, :func:`remove_offsets`; per stay on a channel with
    ``per_visit``: see :func:`offset_groups`). A tag whose reads cannot be
    fitted (malformed, say NaN phases, or a numerical failure) comes back failed with the
    reason; the others are localized as usual."""
    estimates = {}
    for epc in sorted(set(reads.epc.tolist())):
        mine = reads.select(reads.epc == epc)
        try:
            estimates[epc] = localize_tag(
                mine.antenna_m, mine.frequency_hz, mine.phase_rad, volume, epc, config,
                overburden, offset_groups(mine, calibrated, per_visit),
            )  # fmt: skip
        except (ValueError, FloatingPointError, np.linalg.LinAlgError) as error:
            estimates[epc] = TagEstimate(epc, None, None, float("nan"), len(mine),
                                         Quality.FAILED, reason=str(error))  # fmt: skip
    unknown = tuple(e for e in estimates if database is not None and e not in database)
    return Localization(estimates, unknown)
