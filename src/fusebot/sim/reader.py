"""The RFID reader in the world: when it listens, on which channel, and what it reports.

Three models:

- ``idealized``: the software radio of the paper's prototype, as the world first had it:
  every one of 16 channels over 860-960 MHz at every 2 cm of antenna motion,
  each tag answering independently.
- ``fcc``: a commercial reader in the US band (FCC part 15.247): 50 channels 500 kHz apart
  over 902.75-927.25 MHz, visited in a fixed pseudo-random order, 0.4 s on each; one
  reply decoded per inventory slot, the slots shared by every tag in the field; phase in
  4096 steps over 2 pi (Impinj's 0-4095), RSSI in 0.5 dB steps.
- ``etsi``: the same reader in the EU band (ETSI EN 302 208): the 4 high-power channels
  865.7-867.5 MHz, 4 s on each (the standard's longest dwell).

A reader's phase offset is fixed per channel (its synthesizer and cables); the tag's chip
adds its own, which drifts slowly with frequency. ``per_hop_offsets`` draws a new offset
every time the reader comes back to a channel (a synthesizer that relocks with a random
phase); ``phase_period_rad`` = pi models readers that report phase modulo pi. The
antenna's position comes from the arm's kinematics: its reported position is off by
about ``antenna_position_error_m`` and ``antenna_rotation_error_rad`` at each pose the arm
stops at, the error drifting linearly along each move.

Read rates and receiver figures are typical data-sheet values (assumptions, not
measurements): a dense-reader-mode inventory decodes a few hundred replies per second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusebot.validation import REQUIRED, InputError, check_ranges, ranged


@dataclass(frozen=True)
class ReaderModel:
    """A reader's schedule and its reports. SI units.

    Attributes:
        name: the preset's name (see :data:`READERS`).
        frequencies_hz: its channels.
        dwell_s: time on one channel before it hops; None: every channel at every sample
            (the idealized reader).
        reads_per_s: decoded replies per second, shared by every tag in the field (a
            hopping reader's inventory; one tag per slot).
        read_rate: chance a slot decodes a reply (a hopping reader), or that a powered tag
            answers on one channel at one sample (the idealized reader).
        sample_spacing_m: the idealized reader's spacing of samples along a move.
        noise_floor_dbm: the receiver's effective noise floor (self-interference limited).
        phase_noise_floor_rad: phase noise that remains at high SNR.
        phase_quantization_rad: the reported phase's step (0: none).
        phase_period_rad: the reported phase is modulo this (2 pi, or pi for readers with
            the pi ambiguity).
        per_hop_offsets: the channel's phase offset is redrawn on every visit.
        rssi_step_db: the reported RSSI's step.
        antenna_position_error_m, antenna_rotation_error_rad: standard deviation of the
            kinematic error of the reported antenna pose at each stop (per axis).
    """

    name: str
    frequencies_hz: tuple[float, ...] = ranged(REQUIRED, 3e8, 3e9, unit="Hz", why="UHF")
    dwell_s: float | None = ranged(REQUIRED, 0.001, 10.0, unit="s", why="FCC allows 0.4 s")
    reads_per_s: float = ranged(REQUIRED, 0.0, 2000.0, unit="/s", low_open=True,
                                why="decoded replies; a commercial reader's most is about "
                                "1000")
    read_rate: float = ranged(REQUIRED, 0.0, 1.0, low_open=True, why="a chance")
    sample_spacing_m: float = ranged(0.02, 0.001, 0.08, unit="m", why="finer makes millions "
                                     "of samples a scan; coarser than a quarter wavelength "
                                     "aliases the phase")
    noise_floor_dbm: float = ranged(-70.0, -120.0, 0.0, unit="dBm")
    phase_noise_floor_rad: float = ranged(0.01, 0.0, np.pi, unit="rad")
    phase_quantization_rad: float = ranged(0.0, 0.0, np.pi, unit="rad")
    phase_period_rad: float = 2 * np.pi
    per_hop_offsets: bool = False
    rssi_step_db: float = ranged(0.5, 0.0, 10.0, unit="dB")
    antenna_position_error_m: float = ranged(0.0, 0.0, 0.1, unit="m")
    antenna_rotation_error_rad: float = ranged(0.0, 0.0, 0.5, unit="rad")

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.frequencies_hz:
            raise InputError("frequencies_hz: need at least one frequency")
        if not np.isclose(self.phase_period_rad, np.pi) and not np.isclose(
            self.phase_period_rad, 2 * np.pi
        ):
            raise InputError(f"reader.phase_period_rad: pi or 2 pi, got {self.phase_period_rad}")

    @property
    def hopping(self) -> bool:
        return self.dwell_s is not None

    def hop_order(self) -> np.ndarray:
        """(K,) channel indices in the order the reader visits them (a fixed pseudo-random
        permutation, as FCC hopping requires; the same for every reader of this model)."""
        k = len(self.frequencies_hz)
        return np.random.default_rng(k).permutation(k)


def _commercial(name: str, first_hz: float, step_hz: float, n: int, dwell_s: float,
                ) -> ReaderModel:
    """An Impinj-class reader hopping ``n`` channels from ``first_hz``, ``step_hz`` apart:
    300 decoded replies a second (dense reader mode), -80 dBm effective noise floor (its
    data sheet's sensitivity is -84 dBm), 0.015 rad phase noise at high SNR (public logs),
    4096 phase steps, and a UR5e's kinematic error at the antenna (about 1 mm, 0.1 deg)."""
    return ReaderModel(name, tuple(float(f) for f in first_hz + step_hz * np.arange(n)),
                       dwell_s=dwell_s, reads_per_s=300.0, read_rate=0.9,
                       noise_floor_dbm=-80.0, phase_noise_floor_rad=0.015,
                       phase_quantization_rad=2 * np.pi / 4096, antenna_position_error_m=0.001,
                       antenna_rotation_error_rad=float(np.deg2rad(0.1)))


#: The world's reader unless a run says otherwise.
DEFAULT_READER = "fcc"
#: The reader models by name; the world's default is :data:`DEFAULT_READER`.
READERS: dict[str, ReaderModel] = {
    "idealized": ReaderModel("idealized", tuple(float(f) for f in np.linspace(860e6, 960e6, 16)),
                             dwell_s=None, reads_per_s=1.0, read_rate=0.9),
    "fcc": _commercial("fcc", 902.75e6, 0.5e6, 50, dwell_s=0.4),
    "etsi": _commercial("etsi", 865.7e6, 0.6e6, 4, dwell_s=4.0),
}


@dataclass(frozen=True)
class ReadSlots:
    """When and where the reader listens during one move: one row per slot.

    Attributes:
        antenna_m: (M, 3) true antenna positions, world.
        channel: (M,) int index into the reader's ``frequencies_hz``.
        hop: (M,) int visit count of the dwell the slot falls in (0 for the idealized
            reader).
        time_s: (M,) reader clock (the robot's motion clock), seconds.
        step: (M,) float in [0, 1], how far along the move (for drifting pose errors).
        one_tag: each slot decodes at most one tag, chosen among those powered (a hopping
            reader's inventory), rather than every powered tag.
    """

    antenna_m: np.ndarray
    channel: np.ndarray
    hop: np.ndarray
    time_s: np.ndarray
    step: np.ndarray
    one_tag: bool


def slots_along(reader: ReaderModel, start_m: np.ndarray, end_m: np.ndarray, t0_s: float,
                travel_s: float, pause_s: float) -> ReadSlots:
    """The slots of a straight antenna move from ``start_m`` to ``end_m`` (3,) that starts
    at ``t0_s`` and takes ``pause_s`` / 2 still at each end and ``travel_s`` in between.

    The idealized reader samples every ``sample_spacing_m`` of the path on every channel;
    a hopping reader listens ``reads_per_s`` times a second over the whole move, on the
    channel its hop schedule is on."""
    start_m, end_m = np.asarray(start_m, float), np.asarray(end_m, float)
    duration = pause_s + travel_s
    if not reader.hopping:  # every sample_spacing_m of the path, its start left out
        n = max(1, int(np.ceil(np.linalg.norm(end_m - start_m) / reader.sample_spacing_m)))
        step = np.linspace(1.0 / n, 1.0, n)
        along = start_m + step[:, None] * (end_m - start_m)
        k = len(reader.frequencies_hz)
        time = t0_s + pause_s / 2 + step * travel_s
        return ReadSlots(np.repeat(along, k, axis=0), np.tile(np.arange(k), len(along)),
                         np.zeros(len(along) * k, int), np.repeat(time, k),
                         np.repeat(step, k), one_tag=False)
    first = np.ceil(t0_s * reader.reads_per_s)
    time = np.arange(first, (t0_s + duration) * reader.reads_per_s) / reader.reads_per_s
    moving = np.clip((time - t0_s - pause_s / 2) / travel_s, 0.0, 1.0) if travel_s > 0 else (
        np.zeros(len(time)))
    hop = np.floor(time / reader.dwell_s).astype(int)
    channel = reader.hop_order()[hop % len(reader.frequencies_hz)]
    antenna = start_m + moving[:, None] * (end_m - start_m)
    return ReadSlots(antenna, channel, hop, time, moving, one_tag=True)
