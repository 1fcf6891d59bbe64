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

The parts: :mod:`fusebot.rf.phase_model` (the model and the coarse search),
:mod:`fusebot.rf.uncertainty` (the covariance, unobservable directions, line
coordinates), :mod:`fusebot.rf.estimate` (what an estimate says) and
:mod:`fusebot.rf.config` (the tuning); this module runs them on a tag's reads.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from fusebot.rf.config import LocalizerConfig
from fusebot.rf.estimate import (
    AMBIGUOUS_STD_M,
    Localization,
    Quality,
    SearchVolume,
    TagEstimate,
)
from fusebot.rf.overburden import ExcessModel
from fusebot.rf.phase_model import C_M_S, check_reads, hologram, refine, residuals
from fusebot.rf.uncertainty import (
    MIN_APERTURE_M,
    excess_fn,
    line_coordinates,
    position_covariance,
)
from fusebot.robot import RFIDReads
from fusebot.task import TagDatabase
from fusebot.validation import InputError

#: Below this many reads, or antenna positions spread less than MIN_APERTURE_M, no estimate.
MIN_READS = 12
#: An estimate this close to a face of the search volume stands on it, meters.
AT_BOUNDS_M = 1e-3
#: A refined hologram peak whose fit cost is within this factor of the best one, farther
#: than PEAK_SEPARATION_M from it, makes the estimate ambiguous.
RIVAL_COST_RATIO = 1.1
PEAK_SEPARATION_M = 0.05


@dataclass(frozen=True)
class TagFit:
    """A tag's estimate with the model parameters it came from, to start a later fit.

    Attributes:
        estimate: what the reads say of the tag.
        x: (3,) the fitted position, or (4,) with the table's parameter; None when the
            reads gave no fit.
        rival: whether another hologram peak fitted nearly as well (the estimate is then
            ambiguous, whatever its covariance).
    """

    estimate: TagEstimate
    x: np.ndarray | None = None
    rival: bool = False


@dataclass(frozen=True)
class _Problem:
    """A tag's reads, ready for the phase model (see :func:`residuals` for ``args``)."""

    args: tuple
    k: np.ndarray
    lower_m: np.ndarray
    top_m: np.ndarray
    bounds: tuple[np.ndarray, np.ndarray]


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
        InputError: malformed input (wrong shapes, NaN or inf, no reads), naming the argument.
    """
    return fit_tag(antenna_m, frequency_hz, phase_rad, volume, epc, config, overburden,
                   offset_group).estimate


#: The most cells the coarse hologram search may have over a search volume (a 4 x 4 x 4 m
#: box at the default 4 cm step): each tag costs cells x reads of it.
MAX_HOLOGRAM_CELLS = 1_000_000


def check_volume(volume: SearchVolume, config: LocalizerConfig, name: str = "volume") -> None:
    """Refuse a search ``volume`` whose hologram grid at ``config.coarse_step_m`` would
    exceed :data:`MAX_HOLOGRAM_CELLS`, naming the argument or field ``name``, the box's
    size and the count."""
    size = np.asarray(volume.upper_m, float) - np.asarray(volume.lower_m, float)
    step = config.coarse_step_m
    cells = float(np.prod(np.floor(size / step + 1e-9) + 1.0))
    if cells > MAX_HOLOGRAM_CELLS:
        box = " x ".join(f"{v:.3g}" for v in size)
        raise InputError(f"{name}: {box} m at coarse_step_m {step:g} m is {cells:.3g} cells of "
                         f"the hologram search; at most {MAX_HOLOGRAM_CELLS:.3g} "
                         "(fusebot.rf.localize.MAX_HOLOGRAM_CELLS): a smaller volume or a "
                         "coarser step")


def fit_tag(antenna_m, frequency_hz, phase_rad, volume: SearchVolume, epc: str = "",
            config: LocalizerConfig | None = None, overburden: ExcessModel | None = None,
            offset_group: np.ndarray | None = None) -> TagFit:
    """:func:`localize_tag`, with the fit's parameters (to start :func:`refit_tag`)."""
    cfg = config or LocalizerConfig()
    problem = _problem(antenna_m, frequency_hz, phase_rad, volume, epc, cfg, overburden,
                       offset_group)
    if isinstance(problem, TagEstimate):
        return TagFit(problem)
    a, f, phasor, channel, n_groups, table, excess, m = problem.args
    lo, top = problem.lower_m, problem.top_m
    check_volume(volume, cfg)
    axes = [np.arange(lo[i], top[i] + 1e-9, cfg.coarse_step_m) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    sub = np.linspace(0, len(a) - 1, min(len(a), cfg.coarse_max_reads)).astype(int)
    k = problem.k
    holo = hologram(grid.reshape(-1, 3), a[sub], k[sub], phasor[sub], channel[sub], n_groups)
    holo = holo.reshape(grid.shape[:3])
    peaks = np.flatnonzero((holo == ndimage.maximum_filter(holo, size=3)).ravel())
    peaks = peaks[np.argsort(holo.ravel()[peaks])[::-1][: cfg.n_peaks]]

    # Free-space fits, then the final channel model, screened on the hologram's reads; the
    # two best candidates are refined on all reads.
    few = (a[sub], f[sub], phasor[sub], channel[sub], n_groups)
    hi = np.asarray(volume.upper_m)
    seeds = sorted((refine((*few, None, None, m), grid.reshape(-1, 3)[idx], lo, hi, cfg)
                    for idx in peaks), key=lambda ft: ft.cost)[:2]
    starts = [ft.x for ft in seeds]
    if table is not None:
        g0 = cfg.table_bounds()[0]
        starts = [np.append(x, g0) for x in starts]
        starts += [np.r_[starts[0][:2], max(starts[0][2] - dz, lo[2]), g0]
                   for dz in cfg.lower_restarts_m]
    few_excess = None if overburden is None else excess_fn(overburden, a[sub])
    candidates = sorted((refine((*few, table, few_excess, m), x0, *problem.bounds, cfg)
                         for x0 in starts), key=lambda ft: ft.cost)[:2]
    fits = sorted((refine(problem.args, ft.x, *problem.bounds, cfg) for ft in candidates),
                  key=lambda ft: ft.cost)
    best = fits[0]
    rival = any(
        fit.cost <= RIVAL_COST_RATIO * best.cost
        and np.linalg.norm(fit.x[:3] - best.x[:3]) > PEAK_SEPARATION_M
        for fit in fits[1:]
    )
    return _tag_fit(problem, best, rival, volume, epc, cfg)


def refit_tag(antenna_m, frequency_hz, phase_rad, volume: SearchVolume, start: TagFit,
              epc: str = "", config: LocalizerConfig | None = None,
              overburden: ExcessModel | None = None,
              offset_group: np.ndarray | None = None) -> TagFit:
    """The tag's fit on (more) reads, started from an earlier fit ``start`` of the same tag:
    one robust fit on all reads, no coarse search, and its rival peaks as ``start``'s (for
    reads that grow a little at a time; :func:`fit_tag` looks afresh). Arguments as
    :func:`localize_tag`'s."""
    cfg = config or LocalizerConfig()
    problem = _problem(antenna_m, frequency_hz, phase_rad, volume, epc, cfg, overburden,
                       offset_group)
    if isinstance(problem, TagEstimate):
        return TagFit(problem)
    if start.x is None:
        return fit_tag(antenna_m, frequency_hz, phase_rad, volume, epc, cfg, overburden,
                       offset_group)
    best = refine(problem.args, start.x, *problem.bounds, cfg)
    return _tag_fit(problem, best, start.rival, volume, epc, cfg)


def _problem(antenna_m, frequency_hz, phase_rad, volume: SearchVolume, epc: str,
             cfg: LocalizerConfig, overburden: ExcessModel | None,
             offset_group: np.ndarray | None) -> _Problem | TagEstimate:
    """The reads checked and set up for the model, or the estimate of too few of them."""
    a, f, th = check_reads(antenna_m, frequency_hz, phase_rad)
    aperture = float(np.linalg.norm(a.max(axis=0) - a.min(axis=0)))
    if len(a) < MIN_READS or aperture < MIN_APERTURE_M:
        return TagEstimate(epc, None, None, float("nan"), len(a), Quality.TOO_FEW_READS,
                           reason=f"{len(a)} reads (at least {MIN_READS}) over "
                                  f"{aperture:.3f} m (at least {MIN_APERTURE_M} m)")
    if offset_group is None:
        offset_group = f
    elif np.shape(offset_group) != (len(a),):
        raise InputError(f"offset_group: expected shape ({len(a)},), got {np.shape(offset_group)}")
    _, channel = np.unique(offset_group, return_inverse=True)
    channel = channel.ravel()
    n_groups = int(channel.max()) + 1
    m = cfg.harmonic
    lo, hi = np.asarray(volume.lower_m), np.asarray(volume.upper_m)
    top = hi.copy()
    if overburden is not None:  # the tag is in the pile: search no higher than its top
        top[2] = max(min(hi[2], overburden.top_m + cfg.coarse_step_m), lo[2])
    table = cfg.table()
    bounds = (lo, hi)
    if table is not None:  # the table's permittivity or reflection coefficient is fitted
        _, g_low, g_high = cfg.table_bounds()
        bounds = (np.append(lo, g_low), np.append(hi, g_high))
    excess = None if overburden is None else excess_fn(overburden, a)
    args = (a, f, np.exp(1j * m * th), channel, n_groups, table, excess, m)
    return _Problem(args, m * 4 * np.pi * f / C_M_S, lo, top, bounds)


def _tag_fit(problem: _Problem, best, rival: bool, volume: SearchVolume, epc: str,
             cfg: LocalizerConfig) -> TagFit:
    """The estimate of the fit ``best``: its covariance, residual, hologram score, quality."""
    args = problem.args
    a, phasor, channel, n_groups, m = args[0], args[2], args[3], args[4], args[7]
    lo, hi = np.asarray(volume.lower_m), np.asarray(volume.upper_m)
    score = float(hologram(best.x[None, :3], a, problem.k, phasor, channel, n_groups)[0])
    r = residuals(best.x, *args)
    cov, unseen = position_covariance(best, r, args, cfg, float(np.linalg.norm(hi - lo)))
    chordal = np.sqrt(r[: len(a)] ** 2 + r[len(a) :] ** 2)
    residual = float(np.sqrt(np.mean((2 * np.arcsin(np.clip(chordal / 2, 0, 1))) ** 2))) / m
    ambiguous = rival or float(np.sqrt(np.linalg.eigvalsh(cov).max())) > AMBIGUOUS_STD_M
    estimate = TagEstimate(
        epc, best.x[:3].copy(), cov, residual, len(a),
        Quality.AMBIGUOUS if ambiguous else Quality.OK, score,
        at_bounds=_faces_touched(best.x[:3], lo, hi), unobservable=unseen,
        line=line_coordinates(a, best.x[:3], cov, unseen, C_M_S / float(np.mean(args[1])),
                              cfg.line_phase_error_rad),
    )
    return TagFit(estimate, best.x.copy(), rival)


def _faces_touched(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[str, ...]:
    """The faces of the box [``lower``, ``upper``] (3,) that (3,) ``x`` stands on."""
    faces = []
    for axis, name in enumerate("xyz"):
        if x[axis] - lower[axis] < AT_BOUNDS_M:
            faces.append(f"{name}-")
        if upper[axis] - x[axis] < AT_BOUNDS_M:
            faces.append(f"{name}+")
    return tuple(faces)


def offset_groups(reads: RFIDReads, calibrated: bool = False, per_visit: bool = False,
                  ) -> np.ndarray:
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
        InputError: a read's port and frequency has no offset, or an offset is not finite.
    """
    known = {(int(p), float(f)): float(o) for (p, f), o in offsets_rad.items()}
    if not all(np.isfinite(v) for v in known.values()):
        raise InputError("offsets_rad: every offset must be finite")
    pairs = [(int(p), float(f)) for p, f in zip(reads.antenna_port, reads.frequency_hz,
                                                 strict=True)]
    missing = sorted(set(pairs) - set(known))
    if missing:
        raise InputError(f"offsets_rad: no offset for antenna port, frequency {missing[0]}")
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
    reason; the others are localized as usual. A volume too large to search is refused
    (:func:`check_volume`)."""
    check_volume(volume, config or LocalizerConfig())
    estimates = {}
    for epc in sorted(set(reads.epc.tolist())):
        mine = reads.select(reads.epc == epc)
        try:
            estimates[epc] = localize_tag(
                mine.antenna_m, mine.frequency_hz, mine.phase_rad, volume, epc, config,
                overburden, offset_groups(mine, calibrated, per_visit),
            )
        except (ValueError, FloatingPointError, np.linalg.LinAlgError) as error:
            estimates[epc] = TagEstimate(epc, None, None, float("nan"), len(mine),
                                         Quality.FAILED, reason=str(error))
    unknown = tuple(e for e in estimates if database is not None and e not in database)
    return Localization(estimates, unknown)
