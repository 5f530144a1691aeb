"""Compiled kernels of the hot paths (numba)."""
