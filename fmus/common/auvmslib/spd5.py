"""Symmetric positive definite 5x5 systems A x = b in scalar closed form (LDL^T, no pivoting).

The mass matrix of the AUVMS is solved several hundred thousand times per simulated scenario;
unrolled scalar code is several times faster than numpy's LAPACK call on a 5x5 matrix.
A is given packed as its upper triangle row by row:
(a00, a01, a02, a03, a04, a11, a12, a13, a14, a22, a23, a24, a33, a34, a44).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # unpacked() imports numpy when called: the FMUs need none
    import numpy as np

PACKED_INDEX = ((0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (1, 1), (1, 2), (1, 3), (1, 4),
                (2, 2), (2, 3), (2, 4), (3, 3), (3, 4), (4, 4))


def factor(a):
    """The factors (L below the diagonal, column by column, and D) of A = L D L^T."""
    a00, a01, a02, a03, a04, a11, a12, a13, a14, a22, a23, a24, a33, a34, a44 = a
    d0 = a00
    l10, l20, l30, l40 = a01 / d0, a02 / d0, a03 / d0, a04 / d0
    d1 = a11 - l10 * a01
    u21, u31, u41 = a12 - l20 * a01, a13 - l30 * a01, a14 - l40 * a01
    l21, l31, l41 = u21 / d1, u31 / d1, u41 / d1
    d2 = a22 - l20 * a02 - l21 * u21
    u32 = a23 - l30 * a02 - l31 * u21
    u42 = a24 - l40 * a02 - l41 * u21
    l32, l42 = u32 / d2, u42 / d2
    d3 = a33 - l30 * a03 - l31 * u31 - l32 * u32
    u43 = a34 - l40 * a03 - l41 * u31 - l42 * u32
    l43 = u43 / d3
    d4 = a44 - l40 * a04 - l41 * u41 - l42 * u42 - l43 * u43
    return (l10, l20, l30, l40, l21, l31, l41, l32, l42, l43, d0, d1, d2, d3, d4)


def solve(factors, b):
    """x with A x = b, from factor(A)."""
    l10, l20, l30, l40, l21, l31, l41, l32, l42, l43, d0, d1, d2, d3, d4 = factors
    b0, b1, b2, b3, b4 = b
    z1 = b1 - l10 * b0
    z2 = b2 - l20 * b0 - l21 * z1
    z3 = b3 - l30 * b0 - l31 * z1 - l32 * z2
    z4 = b4 - l40 * b0 - l41 * z1 - l42 * z2 - l43 * z3
    x4 = z4 / d4
    x3 = z3 / d3 - l43 * x4
    x2 = z2 / d2 - l32 * x3 - l42 * x4
    x1 = z1 / d1 - l21 * x2 - l31 * x3 - l41 * x4
    x0 = b0 / d0 - l10 * x1 - l20 * x2 - l30 * x3 - l40 * x4
    return x0, x1, x2, x3, x4


def multiply(a, x) -> tuple:
    """A x."""
    a00, a01, a02, a03, a04, a11, a12, a13, a14, a22, a23, a24, a33, a34, a44 = a
    x0, x1, x2, x3, x4 = x
    return (a00 * x0 + a01 * x1 + a02 * x2 + a03 * x3 + a04 * x4,
            a01 * x0 + a11 * x1 + a12 * x2 + a13 * x3 + a14 * x4,
            a02 * x0 + a12 * x1 + a22 * x2 + a23 * x3 + a24 * x4,
            a03 * x0 + a13 * x1 + a23 * x2 + a33 * x3 + a34 * x4,
            a04 * x0 + a14 * x1 + a24 * x2 + a34 * x3 + a44 * x4)


def unpacked(a) -> np.ndarray:
    """The full symmetric 5x5 numpy array of a packed A."""
    import numpy
    full = numpy.empty((5, 5))
    for value, (i, j) in zip(a, PACKED_INDEX):
        full[i, j] = full[j, i] = value
    return full
