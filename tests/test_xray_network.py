"""X-Ray's learned network: its weights file, and its distribution on real simulated scans
against the label it was trained to give (the perfect network's)."""

import numpy as np
import pytest

from fusebot.bench.segmentation import labelled_views
from fusebot.perception.xray_network import (
    FEATURES,
    XRayNetwork,
    coarse,
    load_xray_network,
)
from fusebot.policy.xray import XRayPolicy, xray_distribution
from fusebot.sim.catalog import CATALOG


def test_the_shipped_network_reads_back_exactly_and_strange_files_are_refused(tmp_path):
    net = load_xray_network()
    assert net.w1.shape == (len(FEATURES), net.b1.size)
    net.save(tmp_path / "copy.npz")
    copy = XRayNetwork.load(tmp_path / "copy.npz")
    x = np.random.default_rng(0).random((50, len(FEATURES)))
    np.testing.assert_array_equal(copy.probability(x), net.probability(x))
    np.savez(tmp_path / "other.npz", features=np.array(FEATURES[:-1]), mean=net.mean[:-1],
             std=net.std[:-1], w1=net.w1[:-1], b1=net.b1, w2=net.w2, b2=np.array(net.b2))
    with pytest.raises(ValueError, match="weights: .* expects features"):
        XRayNetwork.load(tmp_path / "other.npz")
    (tmp_path / "text.npz").write_text("not weights")
    with pytest.raises(ValueError, match="weights: .* is not an X-Ray network"):
        XRayNetwork.load(tmp_path / "text.npz")
    with pytest.raises(ValueError, match="cell_m"):
        coarse(np.zeros((4, 4)), 0.02)  # cells coarser than the network's


@pytest.fixture(scope="module")
def views():
    """Scan views (8) of a scene the network was not trained on (it saw table1's worlds)."""
    return list(labelled_views(range(903, 904)))  # paper-2piles-20


@pytest.mark.parametrize("target", ["toy_block", "small_box", "door_wedge"])  # suite targets
def test_on_real_scans_the_network_finds_where_the_label_says_the_target_can_hide(views, target):
    net = load_xray_network()
    dims = CATALOG[target].dims_m
    truth, guess, inside = [], [], []
    for hm, _ in views:
        label = xray_distribution(hm, dims)
        truth.append(coarse((label > 0).astype(float), hm.cell_m).ravel() > 0.5)
        guess.append(net.coarse_probability(hm, dims).ravel() > 0.5)
        learned = net.distribution(hm, dims)
        if learned.any():
            assert learned.sum() == pytest.approx(1.0)
            inside.append(learned[label > 0].sum())
    t, g = np.concatenate(truth), np.concatenate(guess)
    assert t.any() and (~t).any() and len(inside) >= len(views) / 2
    assert (np.mean(g[t]) + np.mean(~g[~t])) / 2 >= 0.8  # balanced accuracy
    assert np.mean(inside) >= 0.7  # the distribution lies mostly where the label does


def test_xray_learned_scores_masks_by_its_own_distribution(views):
    hm, _ = views[0]
    dims = CATALOG["toy_block"].dims_m
    learned = XRayPolicy(tuple(dims), network=load_xray_network()).distribution(hm)
    perfect = XRayPolicy(tuple(dims)).distribution(hm)
    np.testing.assert_allclose(perfect, xray_distribution(hm, dims))
    assert learned.shape == perfect.shape
    assert not np.array_equal(learned, perfect)  # a network, not the label


def test_xray_learned_searches_a_simulated_world_through_both_of_its_maps():
    """Its looks read the scan's 1 cm surface, its choices the 4 mm work-area views."""
    from fusebot.bench.episode import run_sim_episode
    from fusebot.sim.scenario import Scenario

    scenario = Scenario(workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
                        tagged_distractors=0, target="toy_block", seed=2)
    result = run_sim_episode(scenario, "xray-learned")
    assert result.policy == "xray-learned" and result.actions
    assert result.actions[0].fallback is None  # it found where the target can hide
