"""The periodic cube of side L: minimum image and wrapping, defined once (docs/model.md §1).

The scalar forms are numba functions inlined into the kernels (``inv_l = 1/L`` hoisted by the
caller); called from Python they take whole numpy arrays.
"""

from __future__ import annotations

import numpy as np

from dipsim.jit import jit


@jit(inline="always")
def image_shift(d, L, inv_l):
    """L rint(d / L): the multiple of L that `minimum_image` removes from d."""
    return L * np.rint(d * inv_l)


@jit(inline="always")
def minimum_image(d, L, inv_l):
    """d - L rint(d / L), in [-L/2, L/2]: a separation component's nearest image."""
    return d - L * np.rint(d * inv_l)


@jit(inline="always")
def minimum_image_separation(x, i, j, L, inv_l):
    """The nearest image of x[i] - x[j], x (N, 3): its three components."""
    return (
        minimum_image(x[i, 0] - x[j, 0], L, inv_l),
        minimum_image(x[i, 1] - x[j, 1], L, inv_l),
        minimum_image(x[i, 2] - x[j, 2], L, inv_l),
    )


@jit(inline="always")
def wrap_coordinate(v, L):
    """v folded into [0, L) (a value that rounds up to L goes to 0)."""
    w = v - L * np.floor(v / L)
    return w - L if w >= L else w


def minimum_image_vectors(dx, L: float) -> np.ndarray:
    """Separations dx (..., 3) replaced by their nearest images (a new array)."""
    dx = np.asarray(dx, dtype=np.float64)
    return minimum_image(dx, float(L), 1.0 / float(L))


def wrap_with_images(positions, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Unwrapped positions split into x in [0, L) and integer image flags: x + L image."""
    image = np.floor(positions / L)
    x = positions - image * L
    over = x >= L  # x can round up to exactly L for tiny negative inputs
    x[over] -= L
    image[over] += 1
    return x, image.astype(np.int64)


def wrap(positions, L: float) -> np.ndarray:
    """Positions folded into [0, L) (a new float64 array)."""
    return wrap_with_images(np.asarray(positions, dtype=np.float64), float(L))[0]
