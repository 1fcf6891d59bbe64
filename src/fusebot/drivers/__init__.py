"""Drivers of a real rig, above the searcher (nothing in the searcher imports them):
a live LLRP reader (:mod:`fusebot.drivers.llrp`, through sllurp), an LLRP reader
emulator for testing without hardware (:mod:`fusebot.drivers.llrp_emulator`, through
pyllrp), a RealSense camera (:mod:`fusebot.drivers.realsense`, through pyrealsense2), and
the robot they make with an arm (:mod:`fusebot.drivers.parts`), tied by a rig file
(:mod:`fusebot.drivers.rig_file`). Each needs its extra:
``pip install 'fusebot[llrp]'``, ``'fusebot[realsense]'``."""
