"""Gymnasium environments on the simulated world (optional extra ``[gym]``).

Importing this package registers ``fusebot/MechanicalSearch-v0``::

    import gymnasium as gym
    import fusebot.envs  # noqa: F401  (registers the environment)

    env = gym.make("fusebot/MechanicalSearch-v0", scenario="paper-1pile")

Above the searcher: the searcher never imports it (import contract).
"""

from gymnasium import register

from fusebot.envs.mechanical_search import MechanicalSearchEnv

ENV_ID = "fusebot/MechanicalSearch-v0"

register(id=ENV_ID, entry_point="fusebot.envs.mechanical_search:MechanicalSearchEnv")

__all__ = ["ENV_ID", "MechanicalSearchEnv"]
