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
- the tag is powered only if the power reaching it (transmit power, gains, path loss,
  occluder loss, polarization mismatch) exceeds its sensitivity; when and on which channel
  the reader listens, and how many powered tags a slot decodes, is the reader's
  (:mod:`fusebot.sim.reader`);
- reported phase ``theta = -angle(h) + offset + noise``: the offset is the reader's for
  the channel (and the hop, for readers that relock) plus the tag chip's, which drifts
  slowly with frequency; noise ``sqrt(floor^2 + 1/(2 SNR))`` (SNR from the backscattered
  power over the reader's noise floor); then quantized and folded to the reader's period;
  RSSI in the reader's steps.

Defaults: 20 dBm into a 6 dBi antenna, a dogbone tag (2 dBi, Impinj Monza R6 sensitivity
-20 dBm). Per-read phase noise lands at 0.01-0.07 rad, as in public Impinj logs (0.015
rad median, 0.07 on weak tags); multipath then dominates, as real fit residuals of
0.1-0.25 rad show.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from fusebot.robot import RFIDReads
from fusebot.sim.catalog import RFMaterial
from fusebot.sim.model import GROUP_DISTRACTOR, GROUP_TARGET
from fusebot.sim.reader import DEFAULT_READER, READERS, ReaderModel, ReadSlots
from fusebot.sim.world import World
from fusebot.validation import InputError, check_ranges, ranged

C_M_S = 299_792_458.0
#: The antenna path is ray cast for occluding items once per cell of this size, meters.
MATERIAL_CELL_M = 0.01
#: Refractive index at UHF of each transparent kind's material, from its permittivity
#: (n = sqrt(eps)): foam and stuffed or hollow items near air, cloth 1.1-1.2, paper and
#: cardboard 1.2-1.5, wood and solid plastics 1.4-1.6, rubber 1.6.
INDEX_BY_KIND: dict[str, float] = {
    "glove": 1.15, "beanie": 1.1, "sock": 1.15, "stuffed_animal": 1.05, "thread_skein": 1.2,
    "tissue_pack": 1.1, "sticky_notes": 1.45, "notebook": 1.5, "small_box": 1.05,
    "stapler": 1.55, "marker": 1.3, "eraser": 1.6, "door_wedge": 1.6, "tape_roll": 1.4,
    "toy_block": 1.45, "toy_ball": 1.2, "toy_car": 1.4, "rubber_duck": 1.1, "sponge": 1.05,
    "pencil_case": 1.15, "pencil_holder": 1.25,
}
#: The index of a transparent kind missing from :data:`INDEX_BY_KIND`.
DEFAULT_ITEM_INDEX = 1.2
#: Tags nearer than this couple (``ChannelConfig.tag_coupling_m``), meters.
COUPLING_RANGE_M = 0.1


@dataclass(frozen=True)
class ChannelConfig:
    """The reader, antenna, tags and environment. Powers in dBm, gains in dBi, SI units.

    Attributes:
        tx_power_dbm: conducted transmit power.
        antenna_gain_dbi, tag_gain_dbi: boresight gains.
        cable_loss_db: one-way loss between radio and antenna.
        modulation_loss_db: backscatter modulation efficiency loss.
        tag_sensitivity_dbm: power a tag needs to wake up.
        chip_phase_slope_std_rad: spread over tags of how much the chip's phase offset
            changes over 100 MHz.
        table_permittivity: relative permittivity of the table top (wood or laminate:
            2-4); its reflection then follows Fresnel's coefficient for the wave polarized
            along the table (TE) at each path's angle of incidence: -0.27 at normal
            incidence for 3, growing toward -1 at grazing. None: ``table_reflection`` at
            every angle.
        table_reflection: one-way amplitude reflection coefficient of the table top when
            ``table_permittivity`` is None.
        ricean_k_db_at_0m, ricean_k_db_per_m: K = k0 + slope * distance, dB.
        n_scatterers: fixed random scatterers making the diffuse multipath.
        occluder_index: one refractive index for every RF-transparent item (cloth, paper
            and plastic average about 1.15); None: each kind's by its material
            (:data:`INDEX_BY_KIND`, 1.05 for foam to 1.6 for rubber), a variant.
        reflected_path_delay: the path that bounces off the table is delayed by the items
            it crosses too (below the tag and on the way up), not only the direct one.
        tag_orientation_phase_rad: the tag's backscatter phase grows by this much from
            broadside to grazing (its antenna's phase center moves with the angle).
        tag_coupling_m: a tag within 10 cm of another re-radiates its field: a scatterer at
            the neighbour with this effective length (0: none).
        item_scatter_m, metal_scatter_m: every item re-radiates from its center, with these
            effective lengths for transparent and for metal or liquid items (0: none).
        occluder_loss_db_per_cm: their one-way attenuation.
        polarization: "circular" (commercial reader antennas: 3 dB loss, nulls only along
            the tag's dipole axis) or "linear" along the camera x axis (the paper's
            log-periodic antennas: nulls when the tag's dipole is crossed).
        max_range_m: no read beyond this distance.
    """

    tx_power_dbm: float = ranged(20.0, -10.0, 36.0, unit="dBm", why="conducted; 36 dBm EIRP "
                                 "is the most any region allows")
    antenna_gain_dbi: float = ranged(6.0, -10.0, 20.0, unit="dBi")
    tag_gain_dbi: float = ranged(2.0, -10.0, 10.0, unit="dBi")
    cable_loss_db: float = ranged(2.0, 0.0, 20.0, unit="dB")
    modulation_loss_db: float = ranged(8.0, 0.0, 30.0, unit="dB")
    tag_sensitivity_dbm: float = ranged(-20.0, -40.0, 0.0, unit="dBm")
    chip_phase_slope_std_rad: float = ranged(0.5, 0.0, 10.0, unit="rad")
    table_permittivity: float | None = ranged(3.0, 1.0, 100.0, why="relative: 1 is air, water "
                                              "about 80")
    table_reflection: float = ranged(-0.3, -1.0, 1.0, why="an amplitude coefficient")
    ricean_k_db_at_0m: float = ranged(30.0, -30.0, 300.0, unit="dB", why="a large K: no "
                                      "diffuse multipath")
    ricean_k_db_per_m: float = ranged(-2.4, -20.0, 20.0, unit="dB/m")
    n_scatterers: int = ranged(12, 0, 1000)
    occluder_index: float | None = ranged(1.15, 1.0, 4.0, why="a refractive index")
    occluder_loss_db_per_cm: float = ranged(0.5, 0.0, 10.0, unit="dB/cm")
    polarization: str = "circular"
    max_range_m: float = ranged(6.0, 0.0, 100.0, unit="m", low_open=True)
    reflected_path_delay: bool = False
    tag_orientation_phase_rad: float = ranged(0.0, 0.0, 2 * np.pi, unit="rad")
    tag_coupling_m: float = ranged(0.0, 0.0, 0.1, unit="m")
    item_scatter_m: float = ranged(0.0, 0.0, 0.1, unit="m")
    metal_scatter_m: float = ranged(0.0, 0.0, 0.1, unit="m")

    def __post_init__(self) -> None:
        check_ranges(self)
        if self.polarization not in ("circular", "linear"):
            raise InputError(f"polarization: 'circular' or 'linear', got {self.polarization!r}")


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

    def __init__(self, world: World, config: ChannelConfig, rng: np.random.Generator,
                 reader: ReaderModel | None = None) -> None:
        self.world = world
        self.config = config
        self.reader = reader or READERS[DEFAULT_READER]
        self._rng = rng
        self._freqs = np.asarray(self.reader.frequencies_hz, dtype=float)
        tagged = [o.index for o in world.objects if o.tag is not None]
        reader_offsets = rng.uniform(0, 2 * np.pi, len(self._freqs))
        span = (self._freqs - self._freqs.mean()) / 100e6
        self._offsets = {
            i: reader_offsets + rng.uniform(0, 2 * np.pi)
            + rng.normal(scale=config.chip_phase_slope_std_rad) * span
            for i in tagged
        }
        self._hop_offsets: dict[int, float] = {}
        center = world.workspace.center_m
        self._scatterers = center + rng.normal(size=(config.n_scatterers, 3)) * [1.5, 1.5, 0.7]
        self._scatter_phase = rng.uniform(0, 2 * np.pi, config.n_scatterers)
        self._groups = np.zeros(6, dtype=np.uint8)
        self._groups[[GROUP_DISTRACTOR, GROUP_TARGET]] = 1

    def tagged_objects(self) -> list[int]:
        """Indices of the objects with tags that are still on the table."""
        return [i for i in self._offsets if not self.world.removed[i]]

    def crossings(self, start: np.ndarray, end: np.ndarray, ignore: int | None = None,
                  ) -> dict[int, float]:
        """Object index -> length (m) of the segment from ``start`` to ``end`` inside it,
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
        inside = {}
        for obj, (from_start, from_end) in first.items():
            if from_end is None or from_start is None or obj == ignore:
                continue  # grazed by one ray only, or left out
            if from_start + from_end >= length - 1e-4:
                inside[obj] = from_start  # start is inside the item
            else:
                inside[obj] = max(length - from_end - from_start, 0.0)
        return inside

    def path_materials(
        self, start: np.ndarray, end: np.ndarray, ignore: int | None = None
    ) -> tuple[float, bool]:
        """(total RF-transparent thickness in m, blocked by metal/liquid) on the segment
        (see :meth:`crossings`)."""
        through = self.crossings(start, end, ignore)
        return float(sum(through.values())), self._blocked(through)

    def _blocked(self, through: dict[int, float]) -> bool:
        """Whether a metal or liquid item lies on a path (:meth:`crossings`'s answer)."""
        return any(t > 0 and self.world.objects[o].kind.rf_material is not RFMaterial.TRANSPARENT
                   for o, t in through.items())

    def _excess(self, through: dict[int, float]) -> float:
        """Extra electrical length, m, of a path (:meth:`crossings`'s answer): sum of
        (n - 1) x the length inside each item (:meth:`index_of`)."""
        return float(sum((self.index_of(o) - 1.0) * t for o, t in through.items()))

    def index_of(self, obj: int) -> float:
        """The refractive index of object ``obj``'s material at UHF: the config's one
        index for every item, or its kind's (:data:`INDEX_BY_KIND`)."""
        if self.config.occluder_index is not None:
            return self.config.occluder_index
        return INDEX_BY_KIND.get(self.world.objects[obj].kind.name, DEFAULT_ITEM_INDEX)

    def path_excess_m(self, start: np.ndarray, end: np.ndarray, ignore: int | None = None,
                      ) -> float:
        """Extra electrical length, m, the items on the segment add (:meth:`_excess`)."""
        return self._excess(self.crossings(start, end, ignore))

    def reads(self, slots: ReadSlots, polarization_axis: np.ndarray,
              reported_antenna_m: np.ndarray | None = None) -> RFIDReads:
        """What the reader reports over ``slots`` (:func:`~fusebot.sim.reader.slots_along`).

        Args:
            slots: when, where and on which channel the reader listens (M slots).
            polarization_axis: (M, 3) unit vectors of the antenna's linear polarization
                (used when ``config.polarization == "linear"``).
            reported_antenna_m: (M, 3) where the arm says the antenna was (the true
                positions when None).
        """
        reader, rng = self.reader, self._rng
        if len(slots.time_s) == 0:  # a move too short for a single slot
            return RFIDReads.empty()
        answers = [(index, *self._response(index, slots, polarization_axis))
                   for index in self.tagged_objects()
                   if self.world.objects[index].kind.rf_material is RFMaterial.TRANSPARENT]
        # A tag stuck on metal or liquid is detuned and never answers.
        if not answers:
            return RFIDReads.empty()
        powered = np.array([a[1] for a in answers])  # (T, M)
        decoded = rng.random(powered.shape) < reader.read_rate
        if slots.one_tag:  # one reply per slot, from a powered tag chosen at random
            pick = np.argmax(np.where(powered, rng.random(powered.shape), -1.0), axis=0)
            chosen = np.zeros_like(powered)
            chosen[pick, np.arange(powered.shape[1])] = True
            heard = chosen & powered & decoded[0]
        else:
            heard = powered & decoded
        antenna = slots.antenna_m if reported_antenna_m is None else reported_antenna_m
        batches = []
        for (index, _, phase, rssi), mine in zip(answers, heard, strict=True):
            offset = self._offsets[index][slots.channel] + self._hop_offset(slots.hop)
            theta = phase + offset
            if reader.phase_quantization_rad > 0:
                step = reader.phase_quantization_rad
                theta = np.round(theta / step) * step
            batches.append(RFIDReads(
                epc=np.full(int(mine.sum()), self.world.objects[index].tag.epc),
                antenna_m=antenna[mine].copy(),
                frequency_hz=self._freqs[slots.channel[mine]],
                phase_rad=np.mod(theta[mine], reader.phase_period_rad),
                rssi_dbm=np.round(rssi[mine] / reader.rssi_step_db) * reader.rssi_step_db,
                timestamp_s=slots.time_s[mine].copy(),
            ))
        reads = RFIDReads.concatenate(batches)
        return reads.select(np.argsort(reads.timestamp_s, kind="stable"))

    def _hop_offset(self, hop: np.ndarray) -> np.ndarray:
        """(M,) the reader's extra offset of each slot's dwell (zero unless it relocks with
        a random phase on every hop)."""
        if not self.reader.per_hop_offsets:
            return np.zeros(len(hop))
        for h in np.unique(hop):
            if int(h) not in self._hop_offsets:
                self._hop_offsets[int(h)] = float(self._rng.uniform(0, 2 * np.pi))
        return np.array([self._hop_offsets[int(h)] for h in hop])

    def _response(self, index: int, slots: ReadSlots, polarization_axis: np.ndarray,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For tag ``index`` at each of the M slots: (powered (M,) bool, the channel's
        phase -angle(h) with noise (M,) rad, RSSI (M,) dBm before the reader's step)."""
        cfg, reader, rng = self.config, self.reader, self._rng
        antenna_m = slots.antenna_m
        k1 = 2 * np.pi * self._freqs[slots.channel] / C_M_S  # one-way wavenumbers (M,)
        p, dipole = tag_pose_m(self.world, index)
        los = np.linalg.norm(antenna_m - p, axis=1)  # (M,)
        img = np.linalg.norm(antenna_m - p * [1, 1, -1], axis=1)
        thick, excess, excess_img, blocked = self._materials(index, p, antenna_m)
        # Polarization mismatch (one way) from the dipole's projection.
        u = (antenna_m - p) / los[:, None]
        dip_perp = dipole - (u @ dipole)[:, None] * u
        if cfg.polarization == "circular":
            plf = 0.5 * np.sum(dip_perp**2, axis=1)
        else:
            plf = (np.sum(dip_perp * polarization_axis, axis=1)) ** 2
        # One-way channel (M,): line of sight, table image, scatterers scaled to the
        # Ricean K (their expected power, the incoherent sum, over the line of sight's).
        k_db = cfg.ricean_k_db_at_0m + cfg.ricean_k_db_per_m * los
        to_s = np.linalg.norm(antenna_m[:, None] - self._scatterers[None], axis=2)  # (M, S)
        from_s = np.linalg.norm(self._scatterers - p, axis=1)
        amp = 1.0 / (to_s * from_s[None])
        phase_s = k1[:, None] * (to_s + from_s[None]) + self._scatter_phase[None]
        diffuse = np.sum(amp * np.exp(-1j * phase_s), axis=1)
        diffuse_power = np.sum(amp**2, axis=1)
        scale = np.sqrt(1.0 / los**2 / (10 ** (k_db / 10)) / diffuse_power)
        h1 = (np.exp(-1j * k1 * (los + excess)) / los
              + self._table_reflection(p, antenna_m, img) * np.exp(-1j * k1 * (img + excess_img))
              / img + scale * diffuse + self._reradiated(index, p, antenna_m, k1))
        occ_loss_db = cfg.occluder_loss_db_per_cm * thick * 100
        gain_db = cfg.antenna_gain_dbi + cfg.tag_gain_dbi - cfg.cable_loss_db - occ_loss_db
        lam = C_M_S / self._freqs[slots.channel]
        path_db = 20 * np.log10(np.abs(h1) * lam / (4 * np.pi))  # (M,), <= 0
        plf_db = 10 * np.log10(np.maximum(plf, 1e-12))
        p_tag = cfg.tx_power_dbm + gain_db + path_db + plf_db
        p_rx = p_tag + gain_db + path_db + plf_db - cfg.modulation_loss_db
        powered = (p_tag >= cfg.tag_sensitivity_dbm) & ~blocked & (los <= cfg.max_range_m)
        snr = 10 ** ((p_rx - reader.noise_floor_dbm) / 10)
        sigma = np.sqrt(reader.phase_noise_floor_rad**2 + 1 / (2 * snr))
        phase = -np.angle(h1**2) + rng.normal(size=len(h1)) * sigma
        if cfg.tag_orientation_phase_rad:
            facing = np.abs(u @ tag_face_normal(self.world, index))
            phase += cfg.tag_orientation_phase_rad * (1.0 - facing)
        rssi = p_rx + rng.normal(scale=0.5, size=len(h1))
        return powered, phase, rssi

    def _materials(self, index: int, tag_m: np.ndarray, antenna_m: np.ndarray,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(M,) each: the RF-transparent thickness, the direct path's excess length, the
        table-bounced path's excess length (0 unless ``reflected_path_delay``) and
        blocked, from the tag of object ``index`` at ``tag_m`` to each antenna position;
        ray cast once per distinct 1 cm cell of the antenna's path (the items along the
        path change over centimetres, not over the slots' millimetres)."""
        cells, inverse = np.unique(np.round(antenna_m / MATERIAL_CELL_M), axis=0,
                                   return_inverse=True)
        rows = []
        for cell in cells * MATERIAL_CELL_M:
            through = self.crossings(tag_m, cell)
            bounced = 0.0
            if self.config.reflected_path_delay:
                image = tag_m * [1.0, 1.0, -1.0]
                bounce = image + (cell - image) * (tag_m[2] / max(tag_m[2] + cell[2], 1e-9))
                bounced = self.path_excess_m(tag_m, bounce) + self.path_excess_m(bounce, cell)
            rows.append((sum(through.values()), self._excess(through), bounced,
                         self._blocked(through)))
        thick, excess, bounced, blocked = (np.array(col) for col in zip(*rows, strict=True))
        inverse = inverse.ravel()
        return thick[inverse], excess[inverse], bounced[inverse], blocked[inverse]

    def _table_reflection(self, tag_m: np.ndarray, antenna_m: np.ndarray, img: np.ndarray,
                          ) -> np.ndarray | float:
        """The table's one-way reflection coefficient for each (M,) image path of length
        ``img``: Fresnel's TE coefficient at its angle of incidence, or the constant."""
        eps = self.config.table_permittivity
        if eps is None:
            return self.config.table_reflection
        cos_i = (antenna_m[:, 2] + tag_m[2]) / img
        root = np.sqrt(eps - (1.0 - cos_i**2))
        return (cos_i - root) / (cos_i + root)

    def _reradiated(self, index: int, tag_m: np.ndarray, antenna_m: np.ndarray,
                    k1: np.ndarray) -> np.ndarray | float:
        """(M,) one-way field re-radiated toward the antenna by the tags near this one
        (``tag_coupling_m``) and by every other item (``item_scatter_m``,
        ``metal_scatter_m``): point scatterers with those effective lengths."""
        cfg, world = self.config, self.world
        sources: list[tuple[np.ndarray, float]] = []
        if cfg.tag_coupling_m:
            for other in self.tagged_objects():
                q = tag_pose_m(world, other)[0]
                if other != index and np.linalg.norm(q - tag_m) < COUPLING_RANGE_M:
                    sources.append((q, cfg.tag_coupling_m))
        if cfg.item_scatter_m or cfg.metal_scatter_m:
            centers = world.positions_m()
            for obj, c in enumerate(centers):
                if obj == index or world.removed[obj]:
                    continue
                metal = world.objects[obj].kind.rf_material is not RFMaterial.TRANSPARENT
                sources.append((c, cfg.metal_scatter_m if metal else cfg.item_scatter_m))
        field = np.zeros(len(antenna_m), dtype=complex)
        for q, length in sources:
            if length <= 0:
                continue
            to_q = np.linalg.norm(antenna_m - q, axis=1)
            from_q = max(float(np.linalg.norm(q - tag_m)), 0.01)
            field += length * np.exp(-1j * k1 * (to_q + from_q)) / (to_q * from_q)
        return field
