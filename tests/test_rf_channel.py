"""The simulated UHF channel behaves like real backscatter."""

import dataclasses

import numpy as np
from conftest import build_handmade

from fusebot.bench.rfid import mount_face
from fusebot.geometry import sample_polyline
from fusebot.rf import Quality, SearchVolume, localize_tags
from fusebot.sim.rf_channel import ChannelConfig, RFChannel, tag_face_normal, tag_pose_m

VOLUME = SearchVolume((-0.3, -0.3, 0.0), (0.3, 0.3, 0.35))


def square(z=0.6, half=0.2, n=30):
    """(n, 3) antenna positions evenly spaced around a square of half-side ``half``."""
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]) * half
    return sample_polyline(np.column_stack([corners, np.full(5, z)]), 8 * half / n)


def polarization(n, axis=(1.0, 0.0, 0.0)):
    return np.tile(axis, (n, 1))


def test_reader_reports_only_what_a_reader_reports_and_is_seeded():
    world = build_handmade([("toy_block", (0.0, 0.0)), ("sponge", (0.12, 0.0))], tagged=(1,))
    a = square()
    r1 = RFChannel(world, ChannelConfig(), np.random.default_rng(0)).reads(a, polarization(len(a)))
    r2 = RFChannel(world, ChannelConfig(), np.random.default_rng(0)).reads(a, polarization(len(a)))
    assert {f.name for f in dataclasses.fields(r1)} == {
        "epc", "antenna_m", "frequency_hz", "phase_rad", "rssi_dbm"}  # fmt: skip
    assert len(r1) > 0.8 * len(a) * 16  # read rate 0.9 per channel
    assert np.all((r1.phase_rad >= 0) & (r1.phase_rad < 2 * np.pi))
    assert np.all((r1.rssi_dbm < -20) & (r1.rssi_dbm > -80))
    for field in ("epc", "antenna_m", "frequency_hz", "phase_rad", "rssi_dbm"):
        np.testing.assert_array_equal(getattr(r1, field), getattr(r2, field))


def test_tag_on_metal_never_answers():
    world = build_handmade([("toy_block", (0.0, 0.0)), ("soda_can", (0.12, 0.0))], tagged=(1,))
    a = square()
    reads = RFChannel(world, ChannelConfig(), np.random.default_rng(0)).reads(
        a, polarization(len(a))
    )
    assert len(reads) == 0


def test_crossed_linear_polarization_is_a_null():
    world = build_handmade([("toy_block", (0.0, 0.0)), ("tissue_pack", (0.1, 0.0))], tagged=(1,))
    _, dipole = tag_pose_m(world, 1)
    crossed = np.cross(dipole, [0.0, 0.0, 1.0])
    crossed /= np.linalg.norm(crossed)
    a = np.tile([0.1, 0.0, 0.6], (20, 1))  # right above the tag
    linear = ChannelConfig(polarization="linear")
    aligned = RFChannel(world, linear, np.random.default_rng(0)).reads(a, np.tile(dipole, (20, 1)))
    null = RFChannel(world, linear, np.random.default_rng(0)).reads(a, np.tile(crossed, (20, 1)))
    circular = RFChannel(world, ChannelConfig(), np.random.default_rng(0)).reads(
        a, np.tile(crossed, (20, 1))
    )
    assert len(aligned) > 200 and len(circular) > 200
    assert len(null) == 0


def test_phase_noise_grows_as_the_tag_gets_farther():
    world = build_handmade([("toy_block", (0.0, 0.0)), ("sponge", (0.12, 0.0))], tagged=(1,))
    cfg = ChannelConfig(read_rate=1.0, table_reflection=0.0, ricean_k_db_at_0m=200.0,
                        ricean_k_db_per_m=0.0, phase_noise_floor_rad=0.0)  # fmt: skip
    spreads = []
    for z in (0.5, 3.0):
        a = np.tile([0.12, 0.0, z], (300, 1))
        reads = RFChannel(world, cfg, np.random.default_rng(0)).reads(a, polarization(300))
        one = reads.select(reads.frequency_hz == reads.frequency_hz.min())
        spreads.append(np.std(np.angle(np.exp(1j * (one.phase_rad - one.phase_rad.mean())))))
    assert spreads[1] > 3 * spreads[0]


def test_scan_localizes_a_tag_in_a_small_scene():
    world = build_handmade([("toy_block", (0.0, 0.0)), ("sponge", (0.1, 0.05)),
                            ("small_box", (-0.1, -0.05))], tagged=(1, 2))  # fmt: skip
    a = square(half=0.3, n=80)  # the paper's scan: a 0.6 m square 0.6 m above the table
    channel = RFChannel(world, ChannelConfig(), np.random.default_rng(0))
    loc = localize_tags(channel.reads(a, polarization(len(a))), VOLUME)
    assert len(loc.estimates) == 2
    for i in (1, 2):
        est = loc.estimates[world.objects[i].tag.epc]
        error = np.linalg.norm(est.position_m - tag_pose_m(world, i)[0])
        # The reported uncertainty is honest: a biased estimate is flagged, not confident.
        assert error < 0.06
        assert error < 3 * est.std_m[-1] or (est.quality is Quality.OK and error < 0.02)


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
                           tagged=(0, 1))  # fmt: skip
    for i, face in ((0, "side"), (1, "bottom")):
        lo, hi = world.aabbs_m()[i]
        outward = tag_pose_m(world, i)[0] - (lo + hi) / 2
        normal = tag_face_normal(world, i)
        assert np.isclose(np.linalg.norm(normal), 1.0)
        assert normal @ outward > 0.9 * np.linalg.norm(outward)
        assert mount_face(world, i) == face
