"""The localizer on synthetic measurements with a known answer."""

import numpy as np
import pytest

from fusebot.geometry import Workspace, sample_polyline
from fusebot.perception import HeightMap
from fusebot.rf import (
    AxisQuality,
    LocalizerConfig,
    Overburden,
    Quality,
    SearchVolume,
    localize_tag,
    localize_tags,
    offset_groups,
    remove_offsets,
)
from fusebot.rf.phase_model import C_M_S
from fusebot.robot import RFIDReads
from fusebot.task import TagDatabase, TaggedItem

VOLUME = SearchVolume((-0.5, -0.4, 0.0), (0.5, 0.4, 0.35))
FREQS = np.linspace(860e6, 960e6, 16)
FREE_SPACE = LocalizerConfig(table_z_m=None)


def square_path(half=(0.35, 0.25), z=0.6, step=0.02):
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]) * half
    return sample_polyline(np.column_stack([corners, np.full(5, z)]), step)


def measure(path, tag, rng, noise_rad=0.0, delay=None):
    """(antenna, freq, phase) of an ideal free-space channel with random channel offsets,
    every path ``delay(antenna)`` ((N, 3) -> (N,), m) longer if given."""
    a = np.repeat(path, len(FREQS), axis=0)
    f = np.tile(FREQS, len(path))
    offsets = np.tile(rng.uniform(0, 2 * np.pi, len(FREQS)), len(path))
    d = np.linalg.norm(a - tag, axis=1) + (0.0 if delay is None else delay(a))
    phase = 4 * np.pi * f * d / C_M_S + offsets + rng.normal(scale=noise_rad, size=len(f))
    return a, f, np.mod(phase, 2 * np.pi)


@pytest.mark.parametrize("tag", [(0.1, -0.05, 0.05), (-0.4, 0.3, 0.2), (0.0, 0.0, 0.0)])
def test_noise_free_recovers_position_within_1mm(tag):
    a, f, th = measure(square_path(), np.array(tag), np.random.default_rng(0))
    est = localize_tag(a, f, th, VOLUME, "E2", FREE_SPACE)
    assert est.quality is Quality.OK
    assert np.linalg.norm(est.position_m - tag) < 1e-3
    assert est.n_reads == len(a)


def test_error_grows_smoothly_with_noise():
    rng = np.random.default_rng(1)
    tags = rng.uniform([-0.4, -0.3, 0.0], [0.4, 0.3, 0.25], size=(6, 3))
    medians = []
    for noise in (0.02, 0.1, 0.3):
        errs = []
        for tag in tags:
            a, f, th = measure(square_path(), tag, rng, noise)
            errs.append(
                np.linalg.norm(localize_tag(a, f, th, VOLUME, config=FREE_SPACE).position_m - tag)
            )
        medians.append(np.median(errs))
    assert medians[0] < medians[1] < medians[2] < 0.02
    # Sub-linear steps: no cliff between neighbouring noise levels.
    assert medians[2] / medians[1] < 6 and medians[1] / medians[0] < 8


def test_a_line_scan_reports_the_ring_it_sees_and_the_angle_it_cannot():
    """Along a straight line the phases depend only on the along-line position and the
    distance from the line: the angle around it comes back unobservable (not as a huge or
    a numerically tiny variance), the ring's two coordinates with stds that hold the error."""
    line = np.column_stack([np.linspace(-0.35, 0.35, 36), np.zeros(36), np.full(36, 0.6)])
    rng = np.random.default_rng(2)
    exact = LocalizerConfig(table_z_m=None, model_error_std_m=(0.0, 0.0),
                            line_phase_error_rad=0.0)  # the model is right
    normalized = []
    for tag in rng.uniform([-0.3, -0.3, 0.0], [0.3, 0.3, 0.25], size=(12, 3)):
        a, f, th = measure(line, tag, rng, 0.05)
        est = localize_tag(a, f, th, VOLUME, config=exact)
        assert est.quality is Quality.AMBIGUOUS
        (unseen,) = est.unobservable  # one direction: around the line, where it stands
        p = est.position_m
        radial = (p - [p[0], 0.0, 0.6]) / np.linalg.norm(p[1:] - [0.0, 0.6])
        assert abs(unseen[0]) < 0.05 and abs(unseen @ radial) < 0.1
        assert [ax.quality for ax in est.axes][-1] is AxisQuality.UNOBSERVABLE
        assert np.isinf(est.std_m[-1]) and 1e-4 < est.observable_std_m < 0.03
        ring = est.line
        assert ring is not None and abs(ring.direction[0]) > 0.999
        normalized.append((ring.of(tag) - [ring.along_m, ring.radius_m]) / ring.std_m)
    normalized = np.abs(normalized)
    assert np.mean(normalized <= 3) >= 0.9
    assert 0.4 < np.sqrt(np.mean(normalized**2)) < 2.5  # neither inflated nor overconfident


def test_a_planar_scan_sees_every_direction():
    a, f, th = measure(square_path(), np.array([0.1, 0.1, 0.1]), np.random.default_rng(2), 0.02)
    est = localize_tag(a, f, th, VOLUME, config=FREE_SPACE)
    assert est.unobservable.shape == (0, 3) and est.line is None
    assert all(ax.quality is AxisQuality.OK for ax in est.axes)


def test_an_estimate_stopped_at_the_volumes_face_says_so():
    """A tag beyond the volume's +x face is fitted against it and flagged ``x+``; one inside
    is not flagged."""
    inside, beyond = np.array([0.1, 0.0, 0.05]), np.array([0.6, 0.0, 0.05])
    for tag, faces in ((inside, ()), (beyond, ("x+",))):
        a, f, th = measure(square_path(), tag, np.random.default_rng(2))
        est = localize_tag(a, f, th, VOLUME, "E2", FREE_SPACE)
        assert est.at_bounds == faces


def test_too_few_reads_is_flagged_not_a_number():
    a, f, th = measure(square_path()[:2], np.array([0.0, 0.0, 0.1]), np.random.default_rng(3))
    est = localize_tag(a[:6], f[:6], th[:6], VOLUME)
    assert est.quality is Quality.TOO_FEW_READS
    assert est.position_m is None and est.covariance_m2 is None


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"antenna_m": np.zeros((0, 3)), "frequency_hz": np.zeros(0), "phase_rad": np.zeros(0)},
         "antenna_m"),
        ({"antenna_m": np.full((20, 3), np.nan)}, "antenna_m"),
        ({"frequency_hz": np.full(20, np.inf)}, "frequency_hz"),
        ({"phase_rad": np.zeros(19)}, "phase_rad"),
        ({"antenna_m": np.zeros((20, 2))}, "antenna_m"),
    ],
)
def test_bad_input_names_the_argument(kwargs, name):
    args = {"antenna_m": np.random.default_rng(0).uniform(size=(20, 3)),
            "frequency_hz": np.full(20, 915e6), "phase_rad": np.zeros(20)} | kwargs
    with pytest.raises(ValueError, match=name):
        localize_tag(volume=VOLUME, **args)


def test_bad_volume_is_rejected():
    with pytest.raises(ValueError, match="volume"):
        SearchVolume((0, 0, 0), (1, 1, 0))


def test_several_tags_and_an_unknown_epc():
    rng = np.random.default_rng(4)
    batches = []
    truth = {"E2A": np.array([0.1, 0.1, 0.05]), "E2B": np.array([-0.2, 0.05, 0.1])}
    for epc, tag in truth.items():
        a, f, th = measure(square_path(), tag, rng)
        batches.append(RFIDReads(np.full(len(a), epc), a, f, th, np.full(len(a), -50.0)))
    db = TagDatabase([TaggedItem("E2A", "toy_block", (0.05, 0.05, 0.05))])
    loc = localize_tags(RFIDReads.concatenate(batches), VOLUME, db, FREE_SPACE)
    assert loc.unknown_epcs == ("E2B",)
    for epc, tag in truth.items():
        assert np.linalg.norm(loc.estimates[epc].position_m - tag) < 1e-3


def test_a_tag_that_cannot_be_fitted_fails_alone_with_its_reason():
    rng = np.random.default_rng(5)
    batches = []
    for epc, tag in {"E2A": (0.1, 0.1, 0.05), "E2B": (-0.2, 0.05, 0.1)}.items():
        a, f, th = measure(square_path(), np.array(tag), rng)
        if epc == "E2B":
            th[7] = np.nan  # a reader that lost one phase
        batches.append(RFIDReads(np.full(len(a), epc), a, f, th, np.full(len(a), -50.0)))
    loc = localize_tags(RFIDReads.concatenate(batches), VOLUME, config=FREE_SPACE)
    assert loc.estimates["E2A"].quality is Quality.OK
    failed = loc.estimates["E2B"]
    assert failed.quality is Quality.FAILED and failed.position_m is None
    assert "phase_rad" in failed.reason and failed.n_reads == len(batches[1])


def test_a_tag_at_the_edge_of_a_large_workspace_is_localized():
    """The coarse grid's last row fell a rounding outside a 1.2 m workspace's volume and
    the fit refused its seed (``Initial guess is outside of provided bounds``)."""
    volume = SearchVolume.above(Workspace.centered(1.2, 1.2))
    tag = np.array([0.1, 0.595, 0.03])
    a, f, th = measure(square_path(half=(0.55, 0.55)), tag, np.random.default_rng(0))
    est = localize_tag(a, f, th, volume, "E2", FREE_SPACE)
    assert est.quality is Quality.OK and np.linalg.norm(est.position_m - tag) < 1e-3


def test_a_channel_left_out_of_the_coarse_subsample_is_no_division_by_zero():
    """A read alone on its channel, skipped by the hologram's subsample: that channel's
    offset sum is zero there (warnings are errors in the tests)."""
    tag = np.array([0.1, 0.0, 0.05])
    a, f, th = measure(square_path(), tag, np.random.default_rng(0))
    a, f, th = np.insert(a, 1, a[0], axis=0), np.insert(f, 1, 901e6), np.insert(th, 1, 0.3)
    assert len(a) > LocalizerConfig().coarse_max_reads
    est = localize_tag(a, f, th, VOLUME, "E2", FREE_SPACE)
    assert est.quality is Quality.OK and np.linalg.norm(est.position_m - tag) < 0.005


def test_phases_reported_modulo_pi_are_localized_with_the_pi_period():
    """Some readers report phase modulo pi: told so, the localizer fits doubled phases and
    finds the tag; fitting them as phases over 2 pi does not."""
    tag = np.array([0.1, -0.05, 0.05])
    a, f, th = measure(square_path(), tag, np.random.default_rng(0), noise_rad=0.02)
    folded = np.mod(th, np.pi)
    pi_period = LocalizerConfig(table_z_m=None, phase_period_rad=np.pi)
    est = localize_tag(a, f, folded, VOLUME, "E2", pi_period)
    assert est.quality is Quality.OK and np.linalg.norm(est.position_m - tag) < 0.003
    assert est.residual_rad < 0.05  # in the phase's own units
    wrong = localize_tag(a, f, folded, VOLUME, "E2", FREE_SPACE)
    assert wrong.position_m is None or np.linalg.norm(wrong.position_m - tag) > 0.01
    with pytest.raises(ValueError, match="phase_period_rad"):
        LocalizerConfig(phase_period_rad=1.0)


def test_known_reader_offsets_are_removed_and_two_antenna_ports_fit_apart():
    """Two antenna ports with their own channel offsets: a calibration removes them, and
    the fit then needs one offset per port; a read with no calibration is refused."""
    tag = np.array([0.05, 0.1, 0.08])
    rng = np.random.default_rng(6)
    batches, offsets = [], {}
    for port in (0, 1):
        a = np.repeat(square_path(z=0.5 + 0.1 * port), len(FREQS), axis=0)
        f = np.tile(FREQS, len(a) // len(FREQS))
        reader = rng.uniform(0, 2 * np.pi, len(FREQS))
        offsets |= {(port, float(fk)): float(o) for fk, o in zip(FREQS, reader, strict=True)}
        chip = rng.uniform(0, 2 * np.pi)  # the tag's own offset, unknown
        th = 4 * np.pi * f * np.linalg.norm(a - tag, axis=1) / C_M_S + chip
        th = np.mod(th + np.tile(reader, len(a) // len(FREQS)), 2 * np.pi)
        batches.append(RFIDReads(np.full(len(a), "E2"), a, f, th, np.full(len(a), -50.0),
                                 np.arange(len(a)) * 0.01, np.full(len(a), port)))
    reads = RFIDReads.concatenate(batches)
    assert len(np.unique(offset_groups(reads))) == 2 * len(FREQS)
    clean = remove_offsets(reads, offsets)
    assert len(np.unique(offset_groups(clean, calibrated=True))) == 2
    for r, calibrated in ((reads, False), (clean, True)):
        est = localize_tags(r, VOLUME, config=FREE_SPACE, calibrated=calibrated).estimates["E2"]
        assert est.quality is Quality.OK and np.linalg.norm(est.position_m - tag) < 1e-3
    with pytest.raises(ValueError, match="offsets_rad"):
        remove_offsets(reads, {k: v for k, v in offsets.items() if k[0] == 0})


@pytest.mark.parametrize("fresnel, value", [(True, 3.3), (False, -0.3)])
def test_two_ray_model_removes_the_table_bias(fresnel, value):
    """A table reflection (a dielectric of permittivity 3.3, or one coefficient at every
    angle) biases a free-space fit; the two-ray refinement of the same kind removes it."""
    from fusebot.rf.phase_model import Table, model_phasor

    rng = np.random.default_rng(5)
    path = square_path()
    a = np.repeat(path, len(FREQS), axis=0)
    f = np.tile(FREQS, len(path))
    tag = np.array([0.12, -0.08, 0.10])
    offsets = np.tile(rng.uniform(0, 2 * np.pi, len(FREQS)), len(path))
    model = model_phasor(np.append(tag, value), a, f, Table(0.0, fresnel))[0]
    th = np.mod(np.angle(model) + offsets, 2 * np.pi)
    free = localize_tag(a, f, th, VOLUME, config=FREE_SPACE)
    config = LocalizerConfig() if fresnel else LocalizerConfig(table_permittivity=None)
    two_ray = localize_tag(a, f, th, VOLUME, config=config)
    assert np.linalg.norm(free.position_m - tag) > 0.01
    assert np.linalg.norm(two_ray.position_m - tag) < 1e-3


def flat_layer(top_m: float, cell_m: float = 0.01) -> HeightMap:
    """A pile surface at ``top_m`` everywhere over the test volume."""
    shape = (int(0.8 / cell_m), int(1.0 / cell_m))
    return HeightMap((-0.5, -0.4), cell_m, np.full(shape, top_m, np.float32),
                     np.zeros((*shape, 3), np.uint8))


def test_excess_path_of_a_flat_layer_is_its_slant_thickness():
    over = Overburden(flat_layer(0.10), effective_index=1.2, samples=64, softness_m=1e-4)
    tag = np.array([0.0, 0.0, 0.04])
    antennas = np.array([[0.0, 0.0, 0.6], [0.3, 0.0, 0.6], [0.0, -0.25, 0.6]])
    slant = np.linalg.norm(antennas - tag, axis=1) / (0.6 - 0.04)
    np.testing.assert_allclose(over.excess_path_m(tag, antennas), 0.2 * 0.06 * slant, rtol=0.02)
    assert np.all(over.excess_path_m(np.array([0.0, 0.0, 0.12]), antennas) == 0)


def test_overburden_removes_the_delay_bias_under_a_layer():
    """Reads delayed by a 12 cm layer of index 1.2 bias a free-space fit by over a
    centimetre; charging the delay through the surface recovers the tag."""
    rng = np.random.default_rng(6)
    over = Overburden(flat_layer(0.15), effective_index=1.2)
    tag = np.array([0.1, -0.05, 0.03])
    a, f, th = measure(square_path(), tag, rng, delay=lambda a: over.excess_path_m(tag, a))
    free = localize_tag(a, f, th, VOLUME, config=FREE_SPACE)
    charged = localize_tag(a, f, th, VOLUME, config=FREE_SPACE, overburden=over)
    assert np.linalg.norm(free.position_m - tag) > 0.01
    assert np.linalg.norm(charged.position_m - tag) < 2e-3


@pytest.mark.parametrize("error", ["scale", "tilt"])
def test_covariance_predicts_the_move_an_excess_model_error_causes(error):
    """Reads delayed by 30 % more than the overburden says, or by 7 mm times the paths' x
    direction, move the fit; the covariance, told of that error, spans the move."""
    rng = np.random.default_rng(6)
    over = Overburden(flat_layer(0.15), effective_index=1.2)
    tag = np.array([0.1, -0.05, 0.03])

    def delay(a):
        excess = over.excess_path_m(tag, a)
        if error == "scale":
            return 1.3 * excess
        return excess + 0.007 * (a[:, 0] - tag[0]) / np.linalg.norm(a - tag, axis=1)

    a, f, th = measure(square_path(), tag, rng, delay=delay)
    told = LocalizerConfig(table_z_m=None, excess_scale_std=0.3 if error == "scale" else 0.0,
                           excess_tilt_std_m=0.007 if error == "tilt" else 0.0,
                           model_error_std_m=(0.0, 0.0))
    est = localize_tag(a, f, th, VOLUME, config=told, overburden=over)
    move = est.position_m - tag
    size = np.linalg.norm(move)
    along = move / size
    assert size > 0.004
    assert np.sqrt(along @ est.covariance_m2 @ along) == pytest.approx(size, rel=0.15)
    untold = LocalizerConfig(table_z_m=None, excess_scale_std=0.0, excess_tilt_std_m=0.0,
                             model_error_std_m=(0.0, 0.0))
    untold = localize_tag(a, f, th, VOLUME, config=untold, overburden=over)
    assert np.sqrt(along @ untold.covariance_m2 @ along) < 0.5 * size


def test_overburden_rejects_bad_input():
    with pytest.raises(ValueError, match="effective_index"):
        Overburden(flat_layer(0.1), effective_index=0.9)
    with pytest.raises(ValueError, match="surface"):
        Overburden(flat_layer(np.nan))


def bumpy_surface(rng, cell_m=0.01) -> HeightMap:
    """A random pile surface 2-14 cm high over the test volume."""
    shape = (int(0.8 / cell_m), int(1.0 / cell_m))
    heights = rng.uniform(0.02, 0.14, shape).astype(np.float32)
    return HeightMap((-0.5, -0.4), cell_m, heights, np.zeros((*shape, 3), np.uint8))


def test_excess_gradient_matches_finite_differences():
    rng = np.random.default_rng(8)
    over = Overburden(bumpy_surface(rng))
    antennas = square_path()[::7]
    for tag in rng.uniform([-0.3, -0.2, 0.0], [0.3, 0.2, 0.1], (5, 3)):
        _, grad = over.excess_path_m(tag, antennas, with_gradient=True)
        h = 1e-7
        numeric = np.stack([(over.excess_path_m(tag + h * e, antennas)
                             - over.excess_path_m(tag - h * e, antennas)) / (2 * h)
                            for e in np.eye(3)], axis=1)
        np.testing.assert_allclose(grad, numeric, atol=1e-3 * np.abs(numeric).max())


@pytest.mark.parametrize("model", ["free_space", "two_ray", "two_ray_overburden", "two_ray_pi",
                                   "fresnel", "fresnel_overburden"])
def test_fit_jacobian_matches_finite_differences(model):
    """The refinement's analytic Jacobian, offsets projected out, is the residuals'
    derivative."""
    from fusebot.rf.phase_model import Table, jacobian, residuals
    from fusebot.rf.uncertainty import excess_fn

    rng = np.random.default_rng(9)
    tag = np.array([0.1, -0.05, 0.04])
    a, f, th = measure(square_path(), tag, rng, noise_rad=0.2)
    _, channel = np.unique(f, return_inverse=True)
    excess = excess_fn(Overburden(bumpy_surface(rng)), a) if "overburden" in model else None
    fresnel = model.startswith("fresnel")
    x = tag + 0.01 if model == "free_space" else np.append(tag + 0.01, 3.2 if fresnel else -0.25)
    harmonic = 2 if model.endswith("_pi") else 1
    table = None if model == "free_space" else Table(0.0, fresnel)
    args = (a, f, np.exp(1j * harmonic * th), channel, len(FREQS), table, excess, harmonic)
    h = 1e-7
    numeric = np.stack([(residuals(x + h * e, *args) - residuals(x - h * e, *args)) / (2 * h)
                        for e in np.eye(len(x))], axis=1)
    analytic = jacobian(x, *args)
    assert np.linalg.norm(analytic - numeric) < 1e-4 * np.linalg.norm(numeric)


def test_hologram_is_the_formula():
    """The vectorised hologram equals its definition (module doc) computed directly."""
    from fusebot.rf.phase_model import hologram

    rng = np.random.default_rng(10)
    a, f, th = measure(square_path(step=0.05), np.array([0.0, 0.1, 0.05]), rng, 0.1)
    _, channel = np.unique(f, return_inverse=True)
    k = 4 * np.pi * f / C_M_S
    points = rng.uniform([-0.4, -0.3, 0.0], [0.4, 0.3, 0.3], (50, 3))
    direct = [sum(abs(np.exp(1j * (th - k * np.linalg.norm(a - p, axis=1)))[channel == c].sum())
                  ** 2 for c in range(len(FREQS))) for p in points]
    direct = np.array(direct) / (np.bincount(channel) ** 2).sum()
    got = hologram(points, a, k, np.exp(1j * th), channel, len(FREQS))
    np.testing.assert_allclose(got, direct, atol=1e-5)


def test_a_reader_that_relocks_on_every_hop_gets_an_offset_per_stay():
    """Each stay on a channel has its own random offset: one offset per channel cannot fit
    it, one per stay does."""
    rng = np.random.default_rng(8)
    tag = np.array([0.1, 0.05, 0.06])
    path = square_path()
    a = np.repeat(path, 4, axis=0)  # a stay of 10 positions (20 cm) on one channel
    stay = np.arange(len(a)) // 40
    f = FREQS[stay % 4]  # 12 stays on 4 channels: each channel visited three times
    th = 4 * np.pi * f * np.linalg.norm(a - tag, axis=1) / C_M_S
    th = np.mod(th + rng.uniform(0, 2 * np.pi, stay.max() + 1)[stay], 2 * np.pi)
    reads = RFIDReads(np.full(len(a), "E2"), a, f, th, np.full(len(a), -50.0),
                      np.arange(len(a)) * 0.01)
    groups = offset_groups(reads, per_visit=True)
    assert len(np.unique(groups)) == stay.max() + 1
    relocked = localize_tags(reads, VOLUME, config=FREE_SPACE, per_visit=True).estimates["E2"]
    assert np.linalg.norm(relocked.position_m - tag) < 2e-3
    fixed = localize_tags(reads, VOLUME, config=FREE_SPACE).estimates["E2"]
    assert np.linalg.norm(fixed.position_m - tag) > 5 * np.linalg.norm(relocked.position_m - tag)


def test_reads_count_as_independent_by_the_stretches_of_path_each_channel_covers():
    """Residuals correlate over half a wavelength of motion: a reader on every channel
    along 1 m counts channels x 1 m / (lambda / 2); one whose channels each cover two
    10 cm stays counts a few per channel."""
    from fusebot.rf.uncertainty import independent_reads

    wavelength = 0.33
    line = np.column_stack([np.linspace(0, 1, 101), np.zeros(101), np.full(101, 0.6)])
    every = np.repeat(line, 4, axis=0), np.tile(np.arange(4), 101)
    assert independent_reads(*every, wavelength) == pytest.approx(4 * 1.0 / (wavelength / 2))
    hops = np.arange(101) // 10 % 5  # stays of 10 positions (9 cm) on 5 channels, in turn
    counted = independent_reads(line, hops, wavelength)
    assert counted == pytest.approx(11, abs=0.5)  # 11 stays, each under half a wavelength


def test_a_short_line_scan_of_the_world_says_its_distance_is_weak():
    """Real simulated line scans: the distance from a short line rests on a weak phase
    curvature, so its reported std is larger than a long line's for every tag heard on
    both; the distance errors stay within 3 of those stds."""

    from fusebot.bench.rfid import LinePass, read_along_line
    from fusebot.rf import localize_tags
    from fusebot.search import run_scan
    from fusebot.search.scan import scan_overburden
    from fusebot.sim.rf_channel import tag_pose_m
    from fusebot.sim.robot import SimRobot
    from fusebot.sim.scenario import Scenario

    scenario = Scenario(workspace_size_m=(0.8, 0.6), piles=1, distractors=10,
                        tagged_distractors=6, seed=11)
    with SimRobot(scenario) as robot:
        scan = run_scan(robot)
        overburden = scan_overburden(scan, robot.workspace)
        volume, world = SearchVolume.above(robot.workspace), robot.generated.world
        truth = {world.objects[i].tag.epc: tag_pose_m(world, i)[0]
                 for i in robot.channel.tagged_objects()}
        lines = {}
        for name, line in (("long", LinePass()), ("short", LinePass(length_m=0.25))):
            reads = read_along_line(robot, line)
            lines[name] = localize_tags(reads, volume, overburden=overburden).estimates
    both = [e for e in lines["long"] if e in lines["short"] and lines["long"][e].line
            and lines["short"][e].line]
    assert len(both) >= 3
    for epc in both:
        long, short = lines["long"][epc].line, lines["short"][epc].line
        assert short.std_m[1] > long.std_m[1], epc
        for ring in (long, short):
            assert abs(ring.of(truth[epc])[1] - ring.radius_m) <= 3 * ring.std_m[1], epc
