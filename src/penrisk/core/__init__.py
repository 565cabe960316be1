"""The compiled core: plain numba functions on floats and arrays (poliastro style)."""
