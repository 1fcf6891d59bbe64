"""RF-Visual mapping: visual uncertainty, RF kernels, occupancy distribution (paper Sec. IV).

Searcher code: never imports the world.
"""
