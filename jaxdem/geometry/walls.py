"""Rigid walls (platens, supports): straight lines that disks rest on.

A :class:`Wall` is the line through ``point`` with unit ``normal`` pointing into the
material (towards the disks). In the SPFC model each wall is a rigid boundary body
with the same DOFs as a disk (``u_x, u_y`` and, with rotations, ``phi`` about its
reference point), usually all prescribed; the forces it takes are the support
reactions of the paper's Fig. 3 (``A, B, H_A, H_B``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jaxdem.errors import InvalidGeometryError
from jaxdem.geometry.packing import Packing


@dataclass(frozen=True)
class Wall:
    """A rigid straight wall.

    **Arguments:**

    - `point`: a point on the wall line, shape ``(2,)``.
    - `normal`: normal pointing into the material; normalised here.
    - `name`: label used in outputs and error messages.
    """

    point: tuple[float, float]
    normal: tuple[float, float]
    name: str = "wall"

    def __post_init__(self):
        p = np.asarray(self.point, dtype=np.float64)
        m = np.asarray(self.normal, dtype=np.float64)
        norm = np.linalg.norm(m) if m.shape == (2,) else 0.0
        if p.shape != (2,) or not np.isfinite(p).all() or not np.isfinite(norm) or norm == 0.0:
            raise InvalidGeometryError(f"wall {self.name!r} needs a finite point and a non-zero normal")
        object.__setattr__(self, "point", tuple(p))
        object.__setattr__(self, "normal", tuple(m / norm))


_SIDES = {
    "bottom": (1, +1.0),
    "top": (1, -1.0),
    "left": (0, +1.0),
    "right": (0, -1.0),
}


def platen(packing: Packing, side: str, name: str | None = None) -> Wall:
    """A wall touching the packing's envelope on ``side``.

    **Arguments:**

    - `packing`: the disks.
    - `side`: one of ``"bottom"``, ``"top"``, ``"left"``, ``"right"``.
    - `name`: label; defaults to ``side``.

    **Returns:** the :class:`Wall` tangent to the extreme disks of that side, with
    its normal pointing into the packing.
    """
    if side not in _SIDES:
        raise InvalidGeometryError(f"unknown wall side {side!r}; use one of {sorted(_SIDES)}")
    axis, sign = _SIDES[side]
    xmin, ymin, xmax, ymax = packing.bounds()
    lo, hi = (xmin, ymin), (xmax, ymax)
    level = lo[axis] if sign > 0 else hi[axis]
    centre = [(xmin + xmax) / 2.0, (ymin + ymax) / 2.0]
    centre[axis] = level
    normal = [0.0, 0.0]
    normal[axis] = sign
    return Wall(tuple(centre), tuple(normal), name or side)
