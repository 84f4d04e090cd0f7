"""Codecs: one per notation. Each has a reader and one canonical writer."""
