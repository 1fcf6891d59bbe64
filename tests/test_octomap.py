"""The visual map exported as an OctoMap reads back voxel for voxel, on a real scan."""

import numpy as np
import pytest

pytest.importorskip("pyoctomap")

from fusebot.adapters.octomap import read_octomap, write_octomap  # noqa: E402
from fusebot.geometry import VoxelGrid  # noqa: E402
from fusebot.mapping import VisualMap  # noqa: E402
from fusebot.mapping.visual import FREE, OCCUPIED, UNKNOWN  # noqa: E402
from fusebot.search import run_scan  # noqa: E402


@pytest.mark.parametrize("origin", [(-0.3, -0.3, 0.0), (-0.2913, -0.3071, 0.0042)])
def test_a_scanned_visual_map_round_trips_through_an_octomap(tmp_path, origin):
    """Occupied, free and unknown voxels of a simulated scan's map come back as they were,
    on a grid whose origin is a multiple of the voxel size or not."""
    from fusebot.sim.robot import SimRobot
    from fusebot.sim.scenario import Scenario

    scenario = Scenario(workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
                        tagged_distractors=1, target="toy_block", seed=1)
    with SimRobot(scenario) as robot:
        scan = run_scan(robot, rf_loop=False)
    grid = VoxelGrid.covering(origin, np.add(origin, (0.6, 0.6, 0.3)), 0.02)
    visual = VisualMap(grid)
    visual.integrate(scan.frames)
    counts = {s: int((visual.state == s).sum()) for s in (UNKNOWN, FREE, OCCUPIED)}
    assert min(counts.values()) > 100  # a real map: some of each
    path = write_octomap(visual, tmp_path / "map.bt")
    np.testing.assert_array_equal(read_octomap(path, grid), visual.state)


def test_a_file_that_is_not_an_octomap_is_refused_in_one_line(tmp_path):
    bad = tmp_path / "bad.bt"
    bad.write_text("not an octree")
    with pytest.raises(ValueError, match="octomap: cannot read"):
        read_octomap(bad, VoxelGrid((0.0, 0.0, 0.0), 0.1, (2, 2, 2)))
