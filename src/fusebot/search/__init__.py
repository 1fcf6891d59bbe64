"""The search episode: scan, localize, map, act, update (paper Alg. 1).

Talks only to fusebot.robot.Robot; never imports the world.
"""

from fusebot.search.scan import RFVisualMapping, Scan, map_scan, run_scan, workspace_grid

__all__ = ["RFVisualMapping", "Scan", "map_scan", "run_scan", "workspace_grid"]
