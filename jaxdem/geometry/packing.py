"""Disk packings: the host-side description of an SPFC body.

A :class:`Packing` is ``n`` rigid disks in the plane: centres ``x`` of shape
``(n, 2)`` and radii ``r`` of shape ``(n,)``, in the user's length unit. It is an
immutable NumPy container validated on construction; everything that runs under
``jit`` is derived from it once (see :mod:`jaxdem.geometry.contacts`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jaxdem.errors import EmptyPackingError, InvalidGeometryError


@dataclass(frozen=True)
class Packing:
    """``n`` disks with centres ``x`` ``(n, 2)`` and radii ``r`` ``(n,)``.

    **Arguments:**

    - `x`: disk centres, shape ``(n, 2)``.
    - `r`: disk radii, shape ``(n,)``, all strictly positive.

    Raises :class:`EmptyPackingError` for ``n = 0`` and
    :class:`InvalidGeometryError` for non-finite values, non-positive radii or
    mismatched shapes.
    """

    x: np.ndarray
    r: np.ndarray

    def __post_init__(self):
        x = np.array(self.x, dtype=np.float64)  # own copies: frozen below, the caller's stay writable
        r = np.array(self.r, dtype=np.float64)
        if x.size == 0 or r.size == 0:
            raise EmptyPackingError("the packing is empty: it holds no disks")
        if x.ndim != 2 or x.shape[1] != 2 or r.shape != (x.shape[0],):
            raise InvalidGeometryError(
                f"centres must have shape (n, 2) and radii (n,); got {x.shape} and {r.shape}"
            )
        bad = np.flatnonzero(~np.isfinite(x).all(axis=1) | ~np.isfinite(r))
        if bad.size:
            raise InvalidGeometryError(f"non-finite centre or radius for disks {bad[:10].tolist()}")
        bad = np.flatnonzero(r <= 0)
        if bad.size:
            raise InvalidGeometryError(f"non-positive radius for disks {bad[:10].tolist()}")
        x.setflags(write=False)
        r.setflags(write=False)
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "r", r)

    @property
    def n(self) -> int:
        """Number of disks."""
        return int(self.r.shape[0])

    @property
    def area(self) -> np.ndarray:
        """Disk areas ``pi r^2`` (per unit thickness), shape ``(n,)``."""
        return np.pi * self.r**2

    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the disks' envelope."""
        lo = (self.x - self.r[:, None]).min(axis=0)
        hi = (self.x + self.r[:, None]).max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def subset(self, keep: np.ndarray) -> "Packing":
        """The packing restricted to the disks selected by ``keep`` (mask or indices)."""
        return Packing(self.x[keep], self.r[keep])

    def scaled(self, factor: float) -> "Packing":
        """The packing with every length multiplied by ``factor``."""
        return Packing(self.x * factor, self.r * factor)
