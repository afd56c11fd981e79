"""The paper's BEM cell made consistent: two variants that remove its rigid-mode defects,
to show how much of its error they cause.

The paper's cell (:mod:`jaxdem.elements.bem_hexagon`) has nodal forces ``f = L a K u``
that are not self-equilibrated (their resultant moment is not zero) and a stiffness
that does not annihilate the rigid rotation. With ``Q = I - R (R^T R)^-1 R^T``, the
orthogonal projector onto the complement of the three rigid modes ``R`` sampled at the
nodes (``Q f`` has zero resultant force and moment for nodal forces ``f``):

- ``"bem_equilibrated"``: ``K_f = Q L K``: the forces are self-equilibrated;
- ``"bem_projected"``: ``K_f = Q L K Q``: also blind to every rigid motion.

Neither is symmetric and neither passes the patch test: the uniform-strain error of
the paper's cell (8.8 %) is not a rigid-mode defect. The body force keeps the paper's
load vector.
"""

from __future__ import annotations

import numpy as np

from jaxdem.elements.bem_hexagon import bem_parts, bem_stiffness_from_parts
from jaxdem.geometry.rigid import rigid_body_modes


def bem_consistent_parts(boundary) -> dict[str, np.ndarray]:
    """:func:`~jaxdem.elements.bem_hexagon.bem_parts` with the rigid-mode projector ``Q``."""
    R = rigid_body_modes(boundary.nodes - boundary.nodes.mean(axis=0))
    Q = np.eye(R.shape[0]) - R @ np.linalg.solve(R.T @ R, R.T)
    return {**bem_parts(boundary), "Q": Q, "len_a": np.repeat(boundary.lengths, 2)}


def _projected(parts, E, nu, a, plane, right: bool):
    K = parts["len_a"][:, None] * bem_stiffness_from_parts(parts, E, nu, a, plane)
    K = parts["Q"] @ K
    if right:
        K = K @ parts["Q"]
    return K / parts["len_a"][:, None]


def bem_equilibrated_stiffness(parts, E, nu, a, plane: str = "strain"):
    """Traction stiffness of ``"bem_equilibrated"`` (module docstring, pure JAX)."""
    return _projected(parts, E, nu, a, plane, right=False)


def bem_projected_stiffness(parts, E, nu, a, plane: str = "strain"):
    """Traction stiffness of ``"bem_projected"`` (module docstring, pure JAX)."""
    return _projected(parts, E, nu, a, plane, right=True)

