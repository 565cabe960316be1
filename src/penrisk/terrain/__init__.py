"""Terrain: what the probe lands on besides the soil (rocks)."""
