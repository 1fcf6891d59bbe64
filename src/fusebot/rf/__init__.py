"""RFID tag localization from channel measurements (paper Sec. IV-B, VI). Searcher code: never imports the world."""
