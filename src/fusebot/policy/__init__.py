"""Extraction policies: RF-Visual extraction (paper Alg. 1) and the baselines.

Searcher code: never imports the world.
"""
