"""The UHF RFID backscatter channel between the wrist antenna and the tags in the pile.

Per tag and antenna position, for every channel of the reader:

- round trip ``h = h1^2`` (reciprocal forward and backward links), where the one-way
  channel ``h1`` sums the line-of-sight path, its reflection off the table plane (image
  source, coefficient ``table_reflection``) and fixed random scatterers around the cell
  whose total power is the line of sight's over a Ricean K that falls from 30 dB at the
  antenna to 6 dB at 10 m (a public RFID channel simulator's model);
- items on the straight path: RF-transparent ones add delay ``(n - 1) * thickness`` and a
  loss per cm; metal or liquid ones block the read; a tag stuck on metal or liquid is
  detuned and never answers;
- the tag answers only if the power reaching it (transmit power, gains, path loss,
  occluder loss, polarization mismatch) exceeds its sensitivity, and then with
  probability ``read_rate`` per channel (inventory collisions);
- reported phase ``theta = -angle(h) + offset_k + noise`` with an unknown offset per
  channel and tag, noise ``sqrt(floor^2 + 1/(2 SNR))`` (SNR from the backscattered power
  over the reader's noise floor), optionally quantized; RSSI in 0.5 dB steps.

Defaults: a software-radio reader hopping 16 channels over 860-960 MHz (the worldwide UHF
RFID band; the paper's BladeRF front end, RFind-style), 20 dBm into a 6 dBi antenna, a
dogbone tag (2 dBi, Impinj Monza R6 sensitivity -20 dBm). Per-read phase noise lands at
0.01-0.07 rad, as in public Impinj logs (0.015 rad median, 0.07 on weak tags); multipath
then dominates, as real fit residuals of 0.1-0.25 rad show.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from fusebot.robot import RFIDReads
from fusebot.sim.catalog import RFMaterial
from fusebot.sim.model import GROUP_DISTRACTOR, GROUP_TARGET
from fusebot.sim.world import World

C_M_S = 299_792_458.0


@dataclass(frozen=True)
class ChannelConfig:
    """The reader, antenna, tags and environment. Powers in dBm, gains in dBi, SI units.

    Attributes:
        frequencies_hz: reader channels.
        tx_power_dbm: conducted transmit power.
        antenna_gain_dbi, tag_gain_dbi: boresight gains.
        cable_loss_db: one-way loss between radio and antenna.
        modulation_loss_db: backscatter modulation efficiency loss.
        tag_sensitivity_dbm: power a tag needs to wake up.
        noise_floor_dbm: the reader's effective noise floor (self-interference limited).
        phase_noise_floor_rad: phase noise that remains at high SNR.
        phase_quantization_rad: reported phase step (0: none; Impinj: 2 pi / 4096).
        table_reflection: one-way amplitude reflection coefficient of the table top: a
            dielectric seen near normal incidence, (1 - sqrt(eps)) / (1 + sqrt(eps)), about
            -0.2 to -0.4 for wood or laminate (eps 2-4).
        ricean_k_db_at_0m, ricean_k_db_per_m: K = k0 + slope * distance, dB.
        n_scatterers: fixed random scatterers making the diffuse multipath.
        occluder_index: refractive index of RF-transparent items (cloth, paper, plastic).
        occluder_loss_db_per_cm: their one-way attenuation.
        polarization: "circular" (commercial reader antennas: 3 dB loss, nulls only along
            the tag's dipole axis) or "linear" along the camera x axis (the paper's
            log-periodic antennas: nulls when the tag's dipole is crossed).
        read_rate: chance that a powered tag's reply is decoded on one channel.
        max_range_m: no read beyond this distance.
    """

    frequencies_hz: tuple[float, ...] = tuple(np.linspace(860e6, 960e6, 16))
    tx_power_dbm: float = 20.0
    antenna_gain_dbi: float = 6.0
    tag_gain_dbi: float = 2.0
    cable_loss_db: float = 2.0
    modulation_loss_db: float = 8.0
    tag_sensitivity_dbm: float = -20.0
    noise_floor_dbm: float = -70.0
    phase_noise_floor_rad: float = 0.01
    phase_quantization_rad: float = 0.0
    table_reflection: float = -0.3
    ricean_k_db_at_0m: float = 30.0
    ricean_k_db_per_m: float = -2.4
    n_scatterers: int = 12
    occluder_index: float = 1.15
    occluder_loss_db_per_cm: float = 0.5
    polarization: str = "circular"
    read_rate: float = 0.9
    max_range_m: float = 6.0

    def __post_init__(self) -> None:
        if self.polarization not in ("circular", "linear"):
            raise ValueError(f"polarization: 'circular' or 'linear', got {self.polarization!r}")
        if not self.frequencies_hz or min(self.frequencies_hz) <= 0:
            raise ValueError("frequencies_hz: need at least one positive frequency")


@dataclass(frozen=True)
class _TagState:
    epc: str
    index: int  # object index
    position_m: np.ndarray  # (3,) world
    dipole: np.ndarray  # (3,) unit dipole axis, world
    offsets_rad: np.ndarray  # (K,) unknown per-channel phase offsets
    scatterers_m: np.ndarray  # (S, 3)
    scatter_amp: np.ndarray  # (S,) complex, one way


def _mount_axes(world: World, index: int) -> tuple[np.ndarray, int, int, np.ndarray]:
    """Object ``index``'s tag mount in its body frame, the body axis normal to the mounting
    face, the dipole's body axis, and the body's world rotation (3, 3)."""
    obj = world.objects[index]
    mount = np.asarray(obj.tag.mount_m)
    main = obj.kind.parts[0]
    rel = (mount - np.asarray(main.pos_m)) / main.half_extents_m
    normal_axis = int(np.argmax(np.abs(rel)))
    in_face = [i for i in range(3) if i != normal_axis]
    dipole_axis = max(in_face, key=lambda i: main.half_extents_m[i])
    return mount, normal_axis, dipole_axis, world.data.xmat[world.body_ids[index]].reshape(3, 3)


def tag_pose_m(world: World, index: int) -> tuple[np.ndarray, np.ndarray]:
    """World position of object ``index``'s tag and its unit dipole axis (the longer in-face
    axis of the mounting face)."""
    mount, _, dipole_axis, R = _mount_axes(world, index)
    return world.data.xpos[world.body_ids[index]] + R @ mount, R[:, dipole_axis].copy()


def tag_face_normal(world: World, index: int) -> np.ndarray:
    """(3,) outward unit normal, world frame, of the face object ``index``'s tag is on."""
    mount, normal_axis, _, R = _mount_axes(world, index)
    main = world.objects[index].kind.parts[0]
    return R[:, normal_axis] * np.sign(mount[normal_axis] - main.pos_m[normal_axis])


class RFChannel:
    """Simulates what the reader reports for every tag in a world."""

    def __init__(self, world: World, config: ChannelConfig, rng: np.random.Generator) -> None:
        self.world = world
        self.config = config
        self._rng = rng
        self._freqs = np.asarray(config.frequencies_hz, dtype=float)
        self._offsets = {
            o.index: rng.uniform(0, 2 * np.pi, len(self._freqs))
            for o in world.objects
            if o.tag is not None
        }
        center = world.workspace.center_m
        self._scatterers = center + rng.normal(size=(config.n_scatterers, 3)) * [1.5, 1.5, 0.7]
        self._scatter_phase = rng.uniform(0, 2 * np.pi, config.n_scatterers)
        self._groups = np.zeros(6, dtype=np.uint8)
        self._groups[[GROUP_DISTRACTOR, GROUP_TARGET]] = 1

    def tagged_objects(self) -> list[int]:
        """Indices of the objects with tags that are still on the table."""
        return [i for i in self._offsets if not self.world.removed[i]]

    def path_materials(
        self, start: np.ndarray, end: np.ndarray, ignore: int | None = None
    ) -> tuple[float, bool]:
        """(total RF-transparent thickness in m, blocked by metal/liquid) on the segment,
        object ``ignore`` (an index) left out.

        Rays are cast from both ends; an item's thickness is the segment length minus the
        distances to where each ray first meets it. When both rays meet it at the same point,
        ``start`` lies inside it (the item a tag is stuck on, seen through its own body):
        the ray from ``start`` met its way out, and that distance is the thickness."""
        w, m, d = self.world, self.world.model, self.world.data
        seg = end - start
        length = float(np.linalg.norm(seg))
        first: dict[int, list[float | None]] = {}  # object -> [from start, from end]
        for side, (origin, direction) in enumerate(((start, seg / length), (end, -seg / length))):
            geom = np.zeros(1, dtype=np.int32)
            exclude, travelled, p = -1, 0.0, origin.copy()
            for _ in range(16):
                dist = mujoco.mj_ray(m, d, p, direction, self._groups, 0, exclude, geom)
                if dist < 0 or travelled + dist >= length:
                    break
                travelled += dist
                obj = int(w.object_of_geom[geom[0]])
                hits = first.setdefault(obj, [None, None])
                if hits[side] is None:
                    hits[side] = travelled
                exclude = int(m.geom_bodyid[geom[0]])
                p = origin + (travelled + 1e-6) * direction
        thickness, blocked = 0.0, False
        for obj, (from_start, from_end) in first.items():
            if from_end is None or from_start is None or obj == ignore:
                continue  # grazed by one ray only, or left out
            if from_start + from_end >= length - 1e-4:
                through = from_start  # start is inside the item
            else:
                through = length - from_end - from_start
            if through > 0 and w.objects[obj].kind.rf_material is not RFMaterial.TRANSPARENT:
                blocked = True
            thickness += through
        return thickness, blocked

    def reads(self, antenna_m: np.ndarray, polarization_axis: np.ndarray) -> RFIDReads:
        """Reads of every tag at each of the (M, 3) antenna positions on all channels.

        Args:
            antenna_m: (M, 3) antenna positions, world.
            polarization_axis: (M, 3) unit vectors of the antenna's linear polarization
                (used when ``config.polarization == "linear"``).
        """
        cfg, rng = self.config, self._rng
        k1 = 2 * np.pi * self._freqs / C_M_S  # one-way wavenumbers (K,)
        batches = []
        for index in self.tagged_objects():
            obj = self.world.objects[index]
            if obj.kind.rf_material is not RFMaterial.TRANSPARENT:
                continue  # detuned by the metal or liquid it is stuck on
            p, dipole = tag_pose_m(self.world, index)
            los = np.linalg.norm(antenna_m - p, axis=1)  # (M,)
            img = np.linalg.norm(antenna_m - p * [1, 1, -1], axis=1)
            occ = [self.path_materials(p, a) for a in antenna_m]
            thick = np.array([t for t, _ in occ])
            blocked = np.array([b for _, b in occ])
            # Polarization mismatch (one way) from the dipole's projection.
            u = (antenna_m - p) / los[:, None]
            dip_perp = dipole - (u @ dipole)[:, None] * u
            if cfg.polarization == "circular":
                plf = 0.5 * np.sum(dip_perp**2, axis=1)
            else:
                plf = (np.sum(dip_perp * polarization_axis, axis=1)) ** 2
            # One-way channel (M, K): line of sight, table image, scatterers.
            k_db = cfg.ricean_k_db_at_0m + cfg.ricean_k_db_per_m * los
            diffuse = np.zeros((len(antenna_m), len(self._freqs)), dtype=complex)
            to_s = np.linalg.norm(antenna_m[:, None] - self._scatterers[None], axis=2)
            from_s = np.linalg.norm(self._scatterers - p, axis=1)
            lengths = to_s + from_s[None]  # (M, S)
            amp = 1.0 / (to_s * from_s[None])
            for s in range(cfg.n_scatterers):
                phase = k1[None] * lengths[:, s, None] + self._scatter_phase[s]
                diffuse += amp[:, s, None] * np.exp(-1j * phase)
            diffuse_power = np.mean(np.abs(diffuse) ** 2, axis=1, keepdims=True)
            los_power = 1.0 / los[:, None] ** 2
            scale = np.sqrt(los_power / (10 ** (k_db[:, None] / 10)) / diffuse_power)
            excess = (cfg.occluder_index - 1.0) * thick
            h1 = (
                np.exp(-1j * k1[None] * (los + excess)[:, None]) / los[:, None]
                + cfg.table_reflection * np.exp(-1j * k1[None] * img[:, None]) / img[:, None]
                + scale * diffuse
            )
            occ_loss_db = cfg.occluder_loss_db_per_cm * thick * 100
            gain_db = cfg.antenna_gain_dbi + cfg.tag_gain_dbi - cfg.cable_loss_db - occ_loss_db
            lam = C_M_S / self._freqs
            path_db = 20 * np.log10(np.abs(h1) * lam[None] / (4 * np.pi))  # (M, K), <= 0
            plf_db = 10 * np.log10(np.maximum(plf, 1e-12))[:, None]
            p_tag = cfg.tx_power_dbm + gain_db[:, None] + path_db + plf_db
            p_rx = p_tag + gain_db[:, None] + path_db + plf_db - cfg.modulation_loss_db
            ok = (
                (p_tag >= cfg.tag_sensitivity_dbm)
                & ~blocked[:, None]
                & (los[:, None] <= cfg.max_range_m)
                & (rng.random(p_tag.shape) < cfg.read_rate)
            )
            snr = 10 ** ((p_rx - cfg.noise_floor_dbm) / 10)
            sigma = np.sqrt(cfg.phase_noise_floor_rad**2 + 1 / (2 * snr))
            h = h1**2
            phase = -np.angle(h) + self._offsets[index][None] + rng.normal(size=h.shape) * sigma
            if cfg.phase_quantization_rad > 0:
                phase = np.round(phase / cfg.phase_quantization_rad) * cfg.phase_quantization_rad
            rssi = np.round((p_rx + rng.normal(scale=0.5, size=h.shape)) * 2) / 2
            mi, ki = np.nonzero(ok)
            batches.append(
                RFIDReads(
                    epc=np.full(len(mi), obj.tag.epc),
                    antenna_m=antenna_m[mi].copy(),
                    frequency_hz=self._freqs[ki],
                    phase_rad=np.mod(phase[mi, ki], 2 * np.pi),
                    rssi_dbm=rssi[mi, ki],
                )
            )
        return RFIDReads.concatenate(batches)
