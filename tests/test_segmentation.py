"""Segmentation: the learned edge model's file format, and both edge rules on real
simulated scans scored against the world's ground truth."""

import dataclasses

import numpy as np
import pytest

from fusebot.bench.segmentation import evaluate, labelled_views
from fusebot.perception import DepthSegmenter
from fusebot.perception.edge_model import FEATURES, EdgeModel, load_edge_model


def test_the_shipped_model_reads_back_exactly_and_strange_files_are_refused(tmp_path):
    model = load_edge_model()
    assert model.w1.shape == (len(FEATURES), model.b1.size)
    model.save(tmp_path / "copy.npz")
    copy = EdgeModel.load(tmp_path / "copy.npz")
    x = np.random.default_rng(0).random((50, len(FEATURES)))
    np.testing.assert_array_equal(copy.probability(x), model.probability(x))
    np.savez(tmp_path / "other.npz", features=np.array(["height_step_m"]), mean=model.mean,
             std=model.std, w1=model.w1, b1=model.b1, w2=model.w2, b2=np.array(model.b2))
    with pytest.raises(ValueError, match="weights: .* expects features"):
        EdgeModel.load(tmp_path / "other.npz")
    np.save(tmp_path / "code.npy", np.array([print], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match="weights: .* is not an edge model"):
        EdgeModel.load(tmp_path / "code.npy")
    with pytest.raises(ValueError, match="edges: 'magic'"):
        DepthSegmenter(edges="magic")
    with pytest.raises(ValueError, match="edge_probability"):
        DepthSegmenter(edge_probability=float("nan"))


@pytest.fixture(scope="module")
def views():
    """The labelled scan views of one scene no segmenter was designed or trained on."""
    return list(labelled_views(range(900, 901)))


def test_both_edge_rules_find_most_items_of_a_real_scan(views):
    learned, thresholds = DepthSegmenter(), DepthSegmenter(edges="thresholds")
    scores = evaluate({"learned": learned, "thresholds": thresholds}, views)
    for recall, precision, iou, _, objects, masks in scores.values():
        assert objects >= 30 and masks > 0.7 * objects  # a dense scene, most items masked
        assert recall > 0.7 and precision > 0.8 and iou > 0.6
    # Cutting almost no edge merges touching items: the cuts are what finds them.
    blind = dataclasses.replace(learned, edge_probability=0.999)
    assert evaluate({"blind": blind}, views)["blind"][0] < scores["learned"][0] - 0.2
