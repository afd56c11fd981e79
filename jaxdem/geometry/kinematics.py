"""Contact kinematics of rigid bodies under small rotations (paper eq. 15-17a).

Every body ``b`` (disk or wall) moves rigidly: translation ``(u_x, u_y)`` and, with
rotations on, a small rotation ``phi`` about its reference point ``X_b``. The
displacement of a material point ``c`` of body ``b`` is

    u_b(c) = (u_x, u_y) + phi * z x (c - X_b) = (u_x - phi a_y, u_y + phi a_x),

with the arm ``a = c - X_b``: the linearised form of eq. (15), which is (17a)
written with the standard sign convention (the paper's printed (15)/(17a) mix
signs; ``docs/theory.md``, "Corrections to the paper"). The jump at contact ``c`` between bodies ``i`` and ``j``
with unit normal ``n`` (from ``i`` to ``j``) and tangent ``t = (-n_y, n_x)`` is

    Delta_e = e . (u_j(c) - u_i(c)),  e in {n, t},

so ``Delta_n > 0`` is opening (tension positive, ``docs/theory.md``, "Conventions"). For two
disks, ``a_i = r_i n`` and ``a_j = -r_j n`` and this reduces to
``Delta_t = t . (u_j - u_i) - r_i phi_i - r_j phi_j``. A rigid motion of all
bodies gives ``Delta = 0`` exactly.

The jump is linear in the DOFs: ``Delta[c] = B[c] @ concat(U[i[c]], U[j[c]])`` with
``B[c]`` of shape ``(2, 2 * dpb)``, rows ``(n, t)``, ``dpb`` = 3 (with rotations)
or 2 (without).
"""

from __future__ import annotations

import numpy as np


def _cross(a: np.ndarray, e: np.ndarray) -> np.ndarray:
    """``a x e`` (z component) row by row: the lever arm of a rotation on direction ``e``."""
    return a[:, 0] * e[:, 1] - a[:, 1] * e[:, 0]


def jump_operator(normal, arm_i, arm_j, rotations: bool) -> np.ndarray:
    """The per-contact matrices ``B`` of ``Delta = B @ (U_i, U_j)``.

    **Arguments:**

    - `normal`: ``(nc, 2)`` unit normals from ``i`` to ``j``.
    - `arm_i`, `arm_j`: ``(nc, 2)`` contact point minus each body's reference point.
    - `rotations`: include the ``phi`` columns.

    **Returns:** ``B`` of shape ``(nc, 2, 2 * dpb)``.
    """
    normal = np.asarray(normal, dtype=np.float64)
    tangent = np.stack([-normal[:, 1], normal[:, 0]], axis=1)
    rows = []
    for e in (normal, tangent):
        cols_i = [-e[:, 0], -e[:, 1]]
        cols_j = [e[:, 0], e[:, 1]]
        if rotations:
            cols_i.append(-_cross(arm_i, e))
            cols_j.append(_cross(arm_j, e))
        rows.append(np.stack(cols_i + cols_j, axis=1))
    return np.stack(rows, axis=1)
