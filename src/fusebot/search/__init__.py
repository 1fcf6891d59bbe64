"""The search episode: scan, localize, map, act, update (Alg. 1). Talks only to fusebot.robot.Robot."""
