"""Rigid-body motions of a plane assembly sampled at its points.

The three in-plane rigid motions (translations ``x``, ``y`` and the small rotation
about the origin, eq. 17a with a common body rotation) are the null space of every
free elastic body and of every spring assembly: cells, contact clusters and whole
systems are checked against them, and multigrid keeps them on its coarse levels.
"""

from __future__ import annotations

import numpy as np


def rigid_body_modes(points, dpb: int = 2) -> np.ndarray:
    """``(n dpb, 3)``: translation ``x``, translation ``y`` and the unit rotation about
    the origin at the ``points`` ``(n, 2)``, DOFs ``(u_x, u_y[, phi])`` per point
    (``dpb`` = 2 or 3); the rotation mode has ``u = (-y, x)`` and ``phi = 1``."""
    points = np.asarray(points, dtype=np.float64)
    if dpb not in (2, 3):
        raise ValueError(f"dpb must be 2 or 3, got {dpb}")
    modes = np.zeros((points.shape[0], dpb, 3))
    modes[:, 0, 0] = modes[:, 1, 1] = 1.0
    modes[:, 0, 2], modes[:, 1, 2] = -points[:, 1], points[:, 0]
    if dpb == 3:
        modes[:, 2, 2] = 1.0
    return modes.reshape(-1, 3)
