"""Numerical building blocks: the numba set-up and the small linear algebra kernels."""
