"""The streaming localizer on a real simulated scan: it keeps up, and ends where the batch
localizer does."""

from __future__ import annotations

import numpy as np


def test_streamed_reads_end_where_the_batch_fit_does_and_updates_are_mostly_refits():
    from fusebot.rf import SearchVolume, localize_tags
    from fusebot.rf.streaming import StreamingLocalizer
    from fusebot.search import run_scan
    from fusebot.search.scan import scan_overburden
    from fusebot.sim.rf_channel import tag_pose_m
    from fusebot.sim.robot import SimRobot
    from fusebot.sim.scenario import Scenario

    scenario = Scenario(workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
                        tagged_distractors=6, seed=8)
    with SimRobot(scenario) as robot:
        scan = run_scan(robot)
        overburden = scan_overburden(scan, robot.workspace)
        volume, reads = SearchVolume.above(robot.workspace), scan.reads
        batch = localize_tags(reads, volume, overburden=overburden)
        stream = StreamingLocalizer(volume, overburden=overburden)
        window = np.floor(reads.timestamp_s / 0.5)
        for w in np.unique(window):
            stream.add(reads.select(window == w))
        world = robot.generated.world
        truth = {world.objects[i].tag.epc: tag_pose_m(world, i)[0]
                 for i in robot.channel.tagged_objects()}
    streamed = stream.localization.estimates
    assert set(streamed) == set(batch.estimates) and len(streamed) >= 3
    for epc, est in batch.estimates.items():
        assert streamed[epc].n_reads == est.n_reads
        if est.position_m is None:
            continue
        error = np.linalg.norm(streamed[epc].position_m - truth[epc])
        assert error <= np.linalg.norm(est.position_m - truth[epc]) + 0.01, epc
        assert streamed[epc].quality == est.quality
    assert stream.fresh_fits <= 0.25 * len(stream.update_cpu_s)  # the rest were refits
