"""Figures: each function takes results and a path, and writes a PNG atomically."""
