"""Regular triangular (hexagonal close-packed) disk lattices.

Rows of equal disks of radius ``R`` touching their neighbours: row spacing
``sqrt(3) R``, odd rows shifted by ``R``. Every interior disk has six contacts at
angles ``k pi / 3``. This is the lattice whose effective moduli have the closed
form of :func:`jaxdem.solve.lattice_moduli` (``docs/theory.md``, "Exact answers").
"""

from __future__ import annotations

import numpy as np

from jaxdem.geometry.packing import Packing


def triangular_packing(nx: int, ny: int, radius: float = 1.0, origin=(0.0, 0.0)) -> Packing:
    """A finite ``nx`` x ``ny`` triangular lattice block.

    **Arguments:**

    - `nx`: disks per row (odd rows hold the same number, shifted by ``radius``).
    - `ny`: number of rows.
    - `radius`: disk radius ``R``.
    - `origin`: centre of the first disk.

    **Returns:** a :class:`Packing` with ``nx * ny`` disks; the lowest row's
    envelope touches ``y = origin_y - R``.
    """
    if nx < 1 or ny < 1:
        raise ValueError(f"a lattice needs nx, ny >= 1, got {nx}, {ny}")
    col, row = np.meshgrid(np.arange(nx), np.arange(ny))
    x = origin[0] + radius * (2.0 * col + (row % 2))
    y = origin[1] + np.sqrt(3.0) * radius * row
    centres = np.stack([x.ravel(), y.ravel()], axis=1)
    return Packing(centres, np.full(nx * ny, float(radius)))


def triangular_periodic_cell(nx: int, ny: int, radius: float = 1.0) -> tuple[Packing, np.ndarray]:
    """A periodic cell of the triangular lattice.

    **Arguments:**

    - `nx`: disks per row, ``>= 2``.
    - `ny`: rows, even and ``>= 2`` so that the stacking repeats.
    - `radius`: disk radius ``R``.

    **Returns:** ``(packing, cell)`` with ``cell = (2 R nx, sqrt(3) R ny)`` the
    lengths of the rectangular periodic box (origin at ``(0, 0)``).
    """
    if nx < 2 or ny < 2 or ny % 2:
        raise ValueError(f"a periodic cell needs nx >= 2 and even ny >= 2, got {nx}, {ny}")
    packing = triangular_packing(nx, ny, radius, origin=(radius / 2.0, np.sqrt(3.0) * radius / 2.0))
    cell = np.array([2.0 * radius * nx, np.sqrt(3.0) * radius * ny])
    return packing, cell


def lattice_disc(across: int, flat: float = 0.35) -> Packing:
    """A disc of diameter about ``across`` disks cut from the triangular lattice (radius 1),
    centred at the origin, flattened at top and bottom where its surface makes the angle
    ``flat`` (radians) with the vertical axis: platens then load several disks (a loading
    arc of ``2 flat``), not one or two, at every size (the Brazilian test)."""
    lattice = triangular_packing(across + 4, across + 4)
    row = np.round(lattice.x[:, 1] / np.sqrt(3.0))
    centre = np.array([lattice.x[:, 0].mean(), np.sqrt(3.0) * np.round(row.mean())])
    rel = lattice.x - centre
    keep = (np.linalg.norm(rel, axis=1) <= across - 1.0 + 1e-9) & (
        np.abs(rel[:, 1]) <= (across - 1.0) * np.cos(flat) + 1e-9)
    return Packing(rel[keep], lattice.r[keep])
