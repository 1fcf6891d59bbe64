"""Extraction policies: FuseBot's RF-Visual extraction (Alg. 1) and the baselines. Searcher code: never imports the world."""
