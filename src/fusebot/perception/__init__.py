"""Perception at the work area: target detection, depth segmentation, grasp quality.

Paper Sec. V. Searcher code: never imports the world.
"""
