"""Reading and writing packings: CSV (``x,y,r``) and YADE's text export.

- CSV: a header line naming the columns ``x``, ``y``, ``r`` (any order, extra
  columns ignored), one disk per line.
- YADE: ``yade.export.text`` writes ``x y z r`` per sphere, with ``#`` comment
  lines; the z coordinate is dropped (a 2D slice of the spheres at their centres).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from jaxdem.errors import InvalidGeometryError
from jaxdem.geometry.packing import Packing


def read_csv(path: str | Path) -> Packing:
    """Read a packing from a CSV file with columns ``x, y, r``."""
    path = Path(path)
    with path.open() as fh:
        header = [h.strip().lower() for h in fh.readline().split(",")]
        missing = [c for c in ("x", "y", "r") if c not in header]
        if missing:
            raise InvalidGeometryError(f"{path}: missing CSV columns {missing} (header: {header})")
        cols = [header.index(c) for c in ("x", "y", "r")]
        try:
            data = np.loadtxt(fh, delimiter=",", usecols=cols, ndmin=2)
        except ValueError as err:
            raise InvalidGeometryError(f"{path}: unreadable number ({err})") from None
    return Packing(data[:, :2], data[:, 2])


def write_csv(packing: Packing, path: str | Path) -> None:
    """Write ``packing`` as CSV with a ``x,y,r`` header (17 significant digits)."""
    np.savetxt(Path(path), np.column_stack([packing.x, packing.r]), delimiter=",",
               header="x,y,r", comments="", fmt="%.17g")


def read_yade(path: str | Path) -> Packing:
    """Read YADE's ``x y z r`` text export (``#`` comments); ``z`` is ignored."""
    path = Path(path)
    try:
        data = np.loadtxt(path, comments="#", ndmin=2)
    except ValueError as err:
        raise InvalidGeometryError(f"{path}: not a YADE 'x y z r' text export ({err})") from None
    if data.size and data.shape[1] < 4:
        raise InvalidGeometryError(f"{path}: YADE export needs 4 columns 'x y z r', found {data.shape[1]}")
    data = data.reshape(-1, max(4, data.shape[1] if data.size else 4))
    return Packing(data[:, :2], data[:, 3])
