"""The simulated UHF channel behaves like real backscatter."""

import dataclasses

import numpy as np
import pytest
from conftest import build_handmade

from fusebot.bench.rfid import mount_face
from fusebot.geometry import sample_polyline
from fusebot.rf import SearchVolume, localize_tags
from fusebot.sim.catalog import CATALOG, RFMaterial
from fusebot.sim.reader import READERS, ReadSlots, slots_along
from fusebot.sim.rf_channel import (
    INDEX_BY_KIND,
    ChannelConfig,
    RFChannel,
    tag_face_normal,
    tag_pose_m,
)

VOLUME = SearchVolume((-0.3, -0.3, 0.0), (0.3, 0.3, 0.35))
IDEAL = READERS["idealized"]


def every_channel_at(a, reader=IDEAL):
    """The idealized reader's slots at the (n, 3) antenna positions ``a``: every channel at
    each, 0.1 s apart."""
    k = len(reader.frequencies_hz)
    return ReadSlots(np.repeat(a, k, axis=0), np.tile(np.arange(k), len(a)),
                     np.zeros(len(a) * k, int), np.repeat(np.arange(len(a)) * 0.1, k),
                     np.zeros(len(a) * k), one_tag=False)


def listen(world, a, axis=(1.0, 0.0, 0.0), cfg=None, reader=IDEAL, seed=0):
    """What ``reader`` reports with the antenna at each of the (n, 3) positions ``a``."""
    slots = every_channel_at(a, reader)
    channel = RFChannel(world, cfg or ChannelConfig(), np.random.default_rng(seed), reader)
    return channel.reads(slots, np.tile(axis, (len(slots.antenna_m), 1)))


def square(z=0.6, half=0.2, n=30):
    """(n, 3) antenna positions evenly spaced around a square of half-side ``half``."""
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]) * half
    return sample_polyline(np.column_stack([corners, np.full(5, z)]), 8 * half / n)


def test_reader_reports_only_what_a_reader_reports_and_is_seeded():
    world = build_handmade([("toy_block", (0.0, 0.0)), ("sponge", (0.12, 0.0))], tagged=(1,))
    a = square()
    r1, r2 = listen(world, a), listen(world, a)
    fields = {f.name for f in dataclasses.fields(r1)}
    assert fields == {"epc", "antenna_m", "frequency_hz", "phase_rad", "rssi_dbm",
                      "timestamp_s", "antenna_port"}
    assert len(r1) > 0.8 * len(a) * 16  # read rate 0.9 per channel
    assert np.all((r1.phase_rad >= 0) & (r1.phase_rad < 2 * np.pi))
    assert np.all((r1.rssi_dbm < -20) & (r1.rssi_dbm > -80))
    assert np.all(np.diff(r1.timestamp_s) >= 0)
    for field in fields:
        np.testing.assert_array_equal(getattr(r1, field), getattr(r2, field))


def test_tag_on_metal_never_answers():
    world = build_handmade([("toy_block", (0.0, 0.0)), ("soda_can", (0.12, 0.0))], tagged=(1,))
    assert len(listen(world, square())) == 0


def test_crossed_linear_polarization_is_a_null():
    world = build_handmade([("toy_block", (0.0, 0.0)), ("tissue_pack", (0.1, 0.0))], tagged=(1,))
    _, dipole = tag_pose_m(world, 1)
    crossed = np.cross(dipole, [0.0, 0.0, 1.0])
    crossed /= np.linalg.norm(crossed)
    a = np.tile([0.1, 0.0, 0.6], (20, 1))  # right above the tag
    linear = ChannelConfig(polarization="linear")
    aligned = listen(world, a, dipole, linear)
    null = listen(world, a, crossed, linear)
    circular = listen(world, a, crossed)
    assert len(aligned) > 200 and len(circular) > 200
    assert len(null) == 0


def test_phase_noise_grows_as_the_tag_gets_farther():
    world = build_handmade([("toy_block", (0.0, 0.0)), ("sponge", (0.12, 0.0))], tagged=(1,))
    cfg = ChannelConfig(table_permittivity=None, table_reflection=0.0, ricean_k_db_at_0m=200.0,
                        ricean_k_db_per_m=0.0)
    quiet = dataclasses.replace(IDEAL, read_rate=1.0, phase_noise_floor_rad=0.0)
    spreads = []
    for z in (0.5, 3.0):
        reads = listen(world, np.tile([0.12, 0.0, z], (300, 1)), cfg=cfg, reader=quiet)
        one = reads.select(reads.frequency_hz == reads.frequency_hz.min())
        spreads.append(np.std(np.angle(np.exp(1j * (one.phase_rad - one.phase_rad.mean())))))
    assert spreads[1] > 3 * spreads[0]


def test_scan_localizes_a_tag_in_a_small_scene():
    """The paper's square alone (one height) over six channel draws: every estimate within
    8 cm, and at most 2 of the 12 off by more than 3 reported std (2 today; issue 15 asks
    the localizer for 5 %: a square at one height leaves the tag's height poorly fixed,
    and the covariance does not always say so)."""
    world = build_handmade([("toy_block", (0.0, 0.0)), ("sponge", (0.1, 0.05)),
                            ("small_box", (-0.1, -0.05))], tagged=(1, 2))
    a = square(half=0.3, n=80)  # the paper's scan: a 0.6 m square 0.6 m above the table
    overconfident = 0
    for seed in range(6):
        loc = localize_tags(listen(world, a, seed=seed), VOLUME)
        assert len(loc.estimates) == 2
        for i in (1, 2):
            est = loc.estimates[world.objects[i].tag.epc]
            error = np.linalg.norm(est.position_m - tag_pose_m(world, i)[0])
            assert error < 0.08
            overconfident += error > 3 * est.std_m[-1] and error > 0.02
    assert overconfident <= 2


def test_path_through_the_tags_own_item_counts():
    """A tag under its own item is read through the item; one on top is not."""
    world = build_handmade([("toy_block", (0.0, 0.0))], tagged=(0,))
    channel = RFChannel(world, ChannelConfig(), np.random.default_rng(0))
    lo, hi = world.aabbs_m()[0]
    center = (lo + hi) / 2
    antenna = np.array([center[0], center[1], 0.6])
    under = np.array([center[0], center[1], lo[2] + 0.002])
    thickness, blocked = channel.path_materials(under, antenna)
    assert abs(thickness - (hi[2] - under[2])) < 0.003 and not blocked
    on_top = np.array([center[0], center[1], hi[2]])
    assert channel.path_materials(on_top, antenna)[0] < 0.002
    assert channel.path_materials(under, antenna, ignore=0) == (0.0, False)


def test_the_tags_face_normal_points_out_of_its_item():
    """The box's tag is on a vertical face, the block's under it: the normal points from
    the item's center through the tag, and the bench names the face."""
    world = build_handmade([("small_box", (0.0, 0.0)), ("toy_block", (0.2, 0.0))],
                           tagged=(0, 1))
    for i, face in ((0, "side"), (1, "bottom")):
        lo, hi = world.aabbs_m()[i]
        outward = tag_pose_m(world, i)[0] - (lo + hi) / 2
        normal = tag_face_normal(world, i)
        assert np.isclose(np.linalg.norm(normal), 1.0)
        assert normal @ outward > 0.9 * np.linalg.norm(outward)
        assert mount_face(world, i) == face


def _move(reader, start, end, t0=0.0, speed=0.25, pause=0.5):
    travel = np.linalg.norm(np.subtract(end, start)) / speed
    return slots_along(reader, np.array(start), np.array(end), t0, travel, pause)


def test_a_hopping_reader_reads_one_tag_per_slot_on_its_hop_schedule():
    world = build_handmade([("toy_block", (0.0, 0.0)), ("sponge", (0.12, 0.0)),
                            ("small_box", (-0.12, 0.0))], tagged=(1, 2))
    fcc = READERS["fcc"]
    slots = _move(fcc, (-0.3, -0.2, 0.6), (0.3, 0.2, 0.6), t0=1.3)
    assert slots.one_tag and np.allclose(np.diff(slots.time_s), 1 / fcc.reads_per_s)
    channel = RFChannel(world, ChannelConfig(), np.random.default_rng(0), fcc)
    reads = channel.reads(slots, np.tile([1.0, 0.0, 0.0], (len(slots.time_s), 1)))
    assert len(np.unique(reads.timestamp_s)) == len(reads)  # one reply per slot
    assert 0.8 * len(slots.time_s) < len(reads) <= len(slots.time_s)  # read rate 0.9
    hop = np.floor(reads.timestamp_s / fcc.dwell_s).astype(int)
    expected = np.asarray(fcc.frequencies_hz)[fcc.hop_order()[hop % 50]]
    np.testing.assert_array_equal(reads.frequency_hz, expected)
    counts = [np.sum(reads.epc == world.objects[i].tag.epc) for i in (1, 2)]
    assert min(counts) > 0.35 * len(reads)  # the slots are shared by the two tags
    steps = reads.phase_rad / (2 * np.pi / 4096)
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)  # Impinj's 4096 steps


def test_a_move_too_short_for_one_slot_reads_nothing():
    """A hopping reader over a move of no length and no pause has no slot: no reads (it
    stopped the grasp benchmark with a traceback)."""
    world = build_handmade([("sponge", (0.0, 0.0))], tagged=(0,))
    fcc = READERS["fcc"]
    slots = slots_along(fcc, np.zeros(3) + 0.5, np.zeros(3) + 0.5, 0.0, 0.0, 0.0)
    assert len(slots.time_s) == 0
    channel = RFChannel(world, ChannelConfig(), np.random.default_rng(0), fcc)
    assert len(channel.reads(slots, np.zeros((0, 3)))) == 0


def test_a_reader_with_the_pi_ambiguity_reports_the_same_phase_modulo_pi():
    world = build_handmade([("toy_block", (0.0, 0.0)), ("sponge", (0.12, 0.0))], tagged=(1,))
    fcc = READERS["fcc"]
    folded = dataclasses.replace(fcc, phase_period_rad=np.pi)
    slots = _move(fcc, (-0.2, 0.0, 0.6), (0.2, 0.0, 0.6))
    pol = np.tile([1.0, 0.0, 0.0], (len(slots.time_s), 1))
    full, half = (RFChannel(world, ChannelConfig(), np.random.default_rng(3), r).reads(slots, pol)
                  for r in (fcc, folded))
    assert len(full) == len(half) > 100
    assert np.all(half.phase_rad < np.pi) and np.any(full.phase_rad > np.pi)
    np.testing.assert_allclose(np.mod(full.phase_rad, np.pi), half.phase_rad, atol=1e-9)


def test_the_table_reflects_as_a_dielectric_and_every_transparent_kind_has_an_index():
    world = build_handmade([("toy_block", (0.0, 0.0))], tagged=(0,))
    channel = RFChannel(world, ChannelConfig(table_permittivity=4.0), np.random.default_rng(0))
    tag = np.array([0.0, 0.0, 0.0])
    above = np.array([[0.0, 0.0, 0.6], [50.0, 0.0, 0.01]])  # normal and near-grazing
    gamma = channel._table_reflection(tag, above, np.linalg.norm(above - tag * [1, 1, -1], axis=1))
    assert gamma[0] == pytest.approx((1 - 2.0) / (1 + 2.0)) and gamma[1] < -0.99
    transparent = {k.name for k in CATALOG.values() if k.rf_material is RFMaterial.TRANSPARENT}
    assert transparent <= set(INDEX_BY_KIND)
    assert all(1.0 < n <= 1.6 for n in INDEX_BY_KIND.values())


@pytest.mark.parametrize("variant", [{"tag_orientation_phase_rad": 0.5},
                                     {"tag_coupling_m": 0.01},
                                     {"item_scatter_m": 0.003, "metal_scatter_m": 0.03},
                                     {"reflected_path_delay": True},
                                     {"occluder_index": None}])
def test_each_world_variant_changes_what_the_reader_hears(variant):
    """Two tags 9 cm apart, one under a notebook, a soda can beside them: each variant
    moves the phases the reader reports (same draws otherwise)."""
    world = build_handmade([("toy_block", (0.0, 0.0)), ("sponge", (0.0, 0.07)),
                            ("soda_can", (-0.12, 0.0)), ("notebook", (0.0, 0.0))],
                           tagged=(0, 1))
    a = square(half=0.25, n=20)
    base = listen(world, a)
    changed = listen(world, a, cfg=ChannelConfig(**variant))
    assert len(base) == len(changed) > 100
    moved = np.abs(np.angle(np.exp(1j * (changed.phase_rad - base.phase_rad))))
    assert np.median(moved) > 0.005


def test_every_rfid_bench_setting_is_a_valid_world():
    from fusebot.bench.rfid import SETTINGS, setting

    assert next(iter(SETTINGS)) == "fcc"  # the default world's row comes first
    for name in SETTINGS:
        channel, reader = setting(name)
        assert isinstance(channel, ChannelConfig) and reader.name == SETTINGS[name][1]
