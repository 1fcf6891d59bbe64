"""RFID tag localization from channel measurements (paper Sec. IV-B and VI).

Searcher code: never imports the world.
"""
