"""The search episode: scan, localize, map, act, update (paper Alg. 1).

Talks only to fusebot.robot.Robot; never imports the world.
"""

from fusebot.perception import Perception
from fusebot.search.episode import EpisodeConfig, run_episode
from fusebot.search.records import EpisodeResult
from fusebot.search.scan import RFVisualMapping, Scan, map_scan, run_scan, workspace_grid

__all__ = ["EpisodeConfig", "EpisodeResult", "Perception", "RFVisualMapping", "Scan", "map_scan",
           "run_episode", "run_scan", "workspace_grid"]
