"""Compiled (numba) rigid-transform helper shared by the annealing and close-hand kernels."""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def compose(A, B, out):
    """out = A B for rigid 4 x 4 transforms (last row 0 0 0 1)."""
    for a in range(3):
        for b in range(4):
            out[a, b] = A[a, 0] * B[0, b] + A[a, 1] * B[1, b] + A[a, 2] * B[2, b]
        out[a, 3] += A[a, 3]
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0
