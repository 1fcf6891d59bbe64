"""The search episode: scan, localize, map, act, update (paper Alg. 1).

Talks only to fusebot.robot.Robot; never imports the world.
"""
