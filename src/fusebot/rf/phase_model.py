"""The phase model the localizer fits, and its coarse search.

A read at antenna position ``a_n`` and frequency ``f_n`` has phase
``theta_n = 4 pi f_n |p - a_n| / c + o_k``, ``o_k`` the unknown offset of channel ``k``.
:func:`hologram` scores a grid of positions (coherent within each channel, incoherent
across channels); :func:`residuals` and :func:`jacobian` are the chordal phase residual
of a position (with the table's mirror image and the items' delay when known) with the
offsets projected out in closed form, which :func:`refine` minimises (soft-L1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from fusebot.validation import InputError

#: Speed of light, m/s.
C_M_S = 299_792_458.0


@dataclass(frozen=True)
class Table:
    """The table in the final fits: its height, and whether x[3] is its permittivity
    (Fresnel's TE coefficient at each read's incidence) or one reflection coefficient."""

    z_m: float
    fresnel: bool


def check_reads(antenna_m, frequency_hz, phase_rad):
    """The reads as float arrays, (N, 3) antenna positions (m), (N,) frequencies (Hz) and
    (N,) phases (rad), checked: InputError names a wrong shape, NaN or inf, no reads or a
    frequency that is not positive."""
    a = np.asarray(antenna_m, dtype=float)
    f = np.asarray(frequency_hz, dtype=float)
    th = np.asarray(phase_rad, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"antenna_m: expected shape (N, 3), got {a.shape}")
    if len(a) == 0:
        raise InputError("antenna_m: no reads")
    for name, v in (("frequency_hz", f), ("phase_rad", th)):
        if v.shape != (len(a),):
            raise InputError(f"{name}: expected shape ({len(a)},), got {v.shape}")
    for name, v in (("antenna_m", a), ("frequency_hz", f), ("phase_rad", th)):
        if not np.all(np.isfinite(v)):
            raise InputError(f"{name}: contains NaN or inf")
    if np.any(f <= 0):
        raise InputError("frequency_hz: must be positive")
    return a, f, th


def hologram(
    points_m: np.ndarray, antenna_m: np.ndarray, wavenumber: np.ndarray, phasor: np.ndarray,
    channel: np.ndarray, n_channels: int,
) -> np.ndarray:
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
                             axis=1).astype(np.float32)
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


def model_phasor(x, antenna_m, frequency_hz, table, excess=None, with_jacobian=False):
    """Unit phasors exp(j theta) the channel model predicts, offsets excluded.

    ``x`` is (3,) a position, or (4,) a position and the table's parameter when ``table``
    (a :class:`Table`) is given: two-ray channel, line of sight plus the image in the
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
    ], axis=1)
    return model, -2j * model[:, None] * (d_one_way / one_way[:, None]).imag


def _projected(x, antenna_m, frequency_hz, phasor, channel, n_channels, table,
               excess=None, harmonic=1, with_jacobian=False):
    """Complex residuals ``phasor - model * exp(j o_k)`` with the offsets ``o_k`` solved in
    closed form, o_k = angle(c_k), c_k = sum_{n in k} phasor_n conj(model_n), and, when asked,
    their (N, len(x)) derivatives (the offsets' dependence on ``x`` included). With
    ``harmonic`` h, ``phasor`` is exp(j h theta) and the model is raised to h likewise."""
    model, d_model = model_phasor(x, antenna_m, frequency_hz, table, excess, with_jacobian)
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


def residuals(x, *args):
    """Stacked real and imaginary chordal residuals (2N,) of the reads at ``x``; ``args``
    as :func:`_projected`'s after ``x``."""
    r, _ = _projected(x, *args, with_jacobian=False)
    return np.concatenate([r.real, r.imag])


def jacobian(x, *args):
    """(2N, len(x)) derivatives of :func:`residuals`."""
    _, jac = _projected(x, *args, with_jacobian=True)
    return np.concatenate([jac.real, jac.imag])


def refine(args, x0, lower, upper, cfg):
    """The robust fit from ``x0``, moved into [``lower``, ``upper``] first (grid points and
    restarts can fall a rounding outside the volume)."""
    x0 = np.clip(x0, lower, upper)
    scale = np.full(len(x0), 0.01)  # 1 cm; the table's parameter: 5 % of its range
    scale[3:] = 0.05 * (np.asarray(upper)[3:] - np.asarray(lower)[3:])
    return least_squares(residuals, x0, jac=jacobian, args=args, bounds=(lower, upper),
                         loss="soft_l1", f_scale=cfg.soft_l1_scale, x_scale=scale,
                         ftol=cfg.tolerance, xtol=cfg.tolerance, gtol=cfg.tolerance)
