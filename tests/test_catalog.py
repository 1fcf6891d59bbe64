import colorsys

import numpy as np

from fusebot.sim.catalog import CATALOG, TARGET_RGBA, RFMaterial, distractor_rgba


def test_catalog_has_twenty_realistic_kinds():
    assert len(CATALOG) >= 20
    for kind in CATALOG.values():
        assert 0.03 <= kind.dims_m.max() <= 0.25, kind.name
        assert kind.dims_m.min() > 0.005, kind.name
        assert 0.005 <= kind.mass_kg <= 0.5, kind.name
        assert 0.3 <= kind.friction <= 1.5, kind.name


def test_catalog_shapes_are_varied():
    shapes = {p.shape for k in CATALOG.values() for p in k.parts}
    assert {"box", "cylinder", "capsule", "ellipsoid", "sphere", "mesh"} <= shapes
    assert sum(len(k.parts) > 1 for k in CATALOG.values()) >= 4  # compound items
    assert any(k.dims_m.min() <= 0.015 for k in CATALOG.values())  # flat, thin items


def test_rf_materials_and_targets_present():
    materials = {k.rf_material for k in CATALOG.values()}
    assert materials == set(RFMaterial)
    assert sum(k.can_be_target for k in CATALOG.values()) >= 8


def test_tag_mounts_lie_on_the_bounding_box_surface():
    for kind in CATALOG.values():
        mounts = kind.tag_mounts_m
        assert mounts.shape == (6, 3)
        on_face = np.isclose(mounts, kind.bbox_min_m) | np.isclose(mounts, kind.bbox_max_m)
        # Each mount touches the main part's box on one face; the main part is the item's
        # extent along at least that axis for single-part items.
        if len(kind.parts) == 1:
            assert on_face.any(axis=1).all(), kind.name


def _hue_deg(rgba):
    return colorsys.rgb_to_hsv(*rgba[:3])[0] * 360


def test_target_is_red_and_distractors_never_are():
    assert _hue_deg(TARGET_RGBA) < 5 or _hue_deg(TARGET_RGBA) > 355
    rng = np.random.default_rng(0)
    hues = np.array([_hue_deg(distractor_rgba(rng)) for _ in range(2000)])
    red_distance = np.minimum(hues, 360 - hues)
    assert red_distance.min() >= 40
