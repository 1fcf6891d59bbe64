"""How sure an estimate is: the covariance from the Jacobian at the solution (the table's
parameter marginalised out, the excess model's own error and the calibrated model error
added), the directions a scan cannot see, and a line scan's own coordinates."""

from __future__ import annotations

import numpy as np

from fusebot.rf.config import LocalizerConfig
from fusebot.rf.estimate import LineCoordinates
from fusebot.rf.overburden import ExcessModel
from fusebot.rf.phase_model import C_M_S, jacobian, residuals

#: The phase noise the covariance assumes at least (phase quantization and thermal noise of
#: real readers), radians; keeps unobservable directions visible on noise-free data.
PHASE_NOISE_FLOOR_RAD = 0.01
#: A direction along which the reads alone leave a standard deviation above this is
#: unobservable (the scan cannot see it: the ring around a line scan), meters.
UNOBSERVABLE_STD_M = 0.2
#: Antenna positions whose RMS distance from their best-fit line is below this are a line
#: scan: the estimate also comes as along-line position and distance from the line, meters.
LINE_SPREAD_M = 0.01
#: The least spread of antenna positions that gives an estimate, meters; the shortest
#: aperture the line's curvature term divides by.
MIN_APERTURE_M = 0.05


def line_coordinates(antenna_m: np.ndarray, position_m: np.ndarray, cov: np.ndarray,
                     unseen: np.ndarray, wavelength_m: float,
                     phase_error_rad: float) -> LineCoordinates | None:
    """``position_m`` (3,) with covariance ``cov`` (3, 3) in the coordinates of the line
    the (N, 3) ``antenna_m`` lie on (None when they are not on one, :data:`LINE_SPREAD_M`).
    Of the (K, 3) ``unseen`` directions, those around the line are left out of the
    covariance; one along the line or away from it keeps its volume-sized variance. The
    distance from the line also carries what a curvature error of ``phase_error_rad``
    at the aperture's ends does to it at ``wavelength_m``, meters
    (``LocalizerConfig.line_phase_error_rad``)."""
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
    aperture = float(np.ptp((antenna_m - origin) @ direction))
    curvature_std = phase_error_rad * curvature_gain_m(wavelength_m, radius, aperture)
    covariance = jac @ keep @ cov @ keep @ jac.T + np.diag([0.0, curvature_std**2])
    return LineCoordinates(origin, direction, along, radius, covariance)


def curvature_gain_m(wavelength_m: float, radius_m: float, aperture_m: float) -> float:
    """Meters the distance ``radius_m`` from a straight-line scan moves per radian of
    curvature error at the ends of its ``aperture_m`` (at least :data:`MIN_APERTURE_M`),
    at ``wavelength_m``: 2 lambda r^2 / (pi L^2), from phase ~ r + s^2 / 2r along the line."""
    return 2 * wavelength_m * radius_m**2 / (np.pi * max(aperture_m, MIN_APERTURE_M) ** 2)


def position_covariance(fit, r, args, cfg: LocalizerConfig, span_m: float,
                         ) -> tuple[np.ndarray, np.ndarray]:
    """The (3, 3) covariance, m^2, of the position of ``fit`` (a least-squares result whose
    residuals are (2N,) ``r``; ``args`` as :func:`residuals`'s), and the (K, 3) unit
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
    sigma2 *= max(len(a) / independent_reads(a, channel, C_M_S / f.max()), 1.0)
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


def independent_reads(antenna_m: np.ndarray, group: np.ndarray, wavelength_m: float) -> float:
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
                         minlength=stretch[-1] + 1)
    return float(np.maximum(length / (wavelength_m / 2), 1.0).sum())


def _excess_model_covariance(x, args, cfg: LocalizerConfig) -> np.ndarray:
    """(3, 3) covariance, m^2, of the position fitted at ``x`` (``args`` as
    :func:`residuals`'s, the seventh the excess) that comes from the excess model's error
    (``LocalizerConfig.excess_scale_std``, ``excess_tilt_std_m``), to first order: each
    error pattern ``delta`` of the (N,) excess paths moves the least-squares fit by
    ``-pinv(J) dr/d(delta)``."""
    antenna_m, excess = args[0], args[6]
    toward = antenna_m - x[:3]
    toward /= np.linalg.norm(toward, axis=1, keepdims=True)
    at_x = excess(x[:3])
    tilt = cfg.excess_tilt_std_m
    patterns = [cfg.excess_scale_std * at_x, tilt * toward[:, 0], tilt * toward[:, 1]]
    jac = jacobian(x, *args)
    step = 1e-3  # of each pattern; the residuals are smooth in the excess
    cov = np.zeros((3, 3))
    for delta in patterns:
        up, down = (residuals(x, *args[:6], _fixed(at_x + sign * step * delta), *args[7:])
                    for sign in (1, -1))
        move = np.linalg.lstsq(jac, (up - down) / (2 * step), rcond=None)[0][:3]
        cov += np.outer(move, move)
    return cov


def _fixed(values: np.ndarray):
    """An excess function (see :func:`model_phasor`) that returns ``values`` anywhere."""
    return lambda p, with_gradient=False: values


def excess_fn(overburden: ExcessModel, antenna_m: np.ndarray):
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
