"""FuseBot: RF-Visual mechanical search (Boroushaki et al., RSS 2022).

The searcher (``geometry``, ``rf``, ``mapping``, ``perception``, ``policy``, ``search``)
sees only what a real robot sees and talks to a :class:`fusebot.robot.Robot`. The world
(``sim``) is a MuJoCo workspace that implements that protocol; ``bench`` scores searchers
against it with ground truth.
"""

__version__ = "0.2.0"
