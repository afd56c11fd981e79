"""A hexagon with exact rigid-body modes and an exact patch test: the lowest-order
virtual element (VEM) on the same edge-midpoint DOFs as the BEM hexagon.

The DOFs are those of :mod:`jaxdem.elements.bem_hexagon`: one displacement per
boundary element (``n`` per edge, counter-clockwise, ``(u_x, u_y)``), read as the
element's mean displacement. The uniform strain of a displacement field follows
from them exactly by the divergence theorem::

    eps(u) = sym( 1/|Omega| sum_s L_s u_s (x) n_s ),

so the consistency stiffness ``K_c = |Omega| B^T D B``, with ``eps = B u`` and
``D`` Hooke's law, reproduces every uniform stress state exactly: the nodal
forces are ``L_s sigma n_s``. The stabilisation acts only on the ``12 n - 6``
DOF patterns that are not linear fields:
``K_s = tau * tr(K_c) / 3 * (I - P)``, with ``P`` the orthogonal projector
onto the six linear fields (two translations, the rotation, three strains)
sampled at the nodes. ``tr(K_c) / 3`` is the mean stiffness of the three strain
modes that ``K_c`` carries, so with ``tau = 1`` every higher mode is as stiff as
the mean constant-strain mode: the scale follows the consistency stiffness (the
trace recipe) and ``tau`` is a dimensionless ratio. Therefore:

- ``K = K_c + K_s`` is symmetric and positive semi-definite;
- its null space is exactly the three rigid-body modes;
- the nodal forces of any displacement are self-equilibrated in force and moment;
- the patch test holds to round-off.

``tau`` (default 1) does not affect the patch test, but it sets the answer on
coarse meshes, because nothing else holds the higher modes: the cantilever of
``tests/cantilever.py`` at 4 cell rows is off by +74, +17, +2.0 and −2.4 % for
``tau = 1/16, 1/4, 1, 4`` (8 rows: +21, +5.0, +0.7, −0.6 %). The energy the
hybrid-Trefftz cell (:mod:`jaxdem.elements.trefftz_polygon`) gives the higher modes of
a regular hexagon corresponds to ``tau = 1.95, 1.76, 0.75`` at ``nu = 0, 0.25, 0.45``:
no single number is right for every material. That cell has no such parameter.

A uniform body force ``b`` loads node ``s`` with ``|Omega| w_s b``. The weights
are the areas of the triangles (centroid, element ``s``) over ``|Omega|``,
corrected by least squares so that ``sum w_s = 1`` and ``sum w_s x_s = x_c``: the
load then has the body force's resultant and moment, and does work
``|Omega| b . u(x_c)`` on every linear field exactly.

:func:`vem_hexagon_stiffness` returns the traction stiffness (force per length
per displacement), like :func:`jaxdem.elements.hexagon_stiffness`, so the two
elements are interchangeable. It is differentiable in ``E``, ``nu``, ``a`` and
``tau``.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from jaxdem.elements.bem_hexagon import hexagon_boundary, polygon_centroid
from jaxdem.elements.kelvin import check_elastic_constants, effective_poisson
from jaxdem.geometry.rigid import rigid_body_modes


def _linear_fields(nodes: np.ndarray) -> np.ndarray:
    """``(12 n, 6)``: translations x, y, rotation, strains xx, yy, xy at the nodes."""
    x, y = nodes[:, 0], nodes[:, 1]
    zero = np.zeros_like(x)
    strains = [(x, zero), (zero, y), (y, x)]
    return np.concatenate([rigid_body_modes(nodes), np.stack([np.stack(f, axis=1).ravel() for f in strains], axis=1)],
                          axis=1)


def strain_operator(boundary) -> np.ndarray:
    """``B`` ``(3, 2 s)``: Voigt strain ``(eps_xx, eps_yy, 2 eps_xy)`` from the node values."""
    m = boundary.nodes.shape[0]
    B = np.zeros((3, 2 * m))
    w = boundary.lengths / boundary.area
    nx, ny = boundary.normals[:, 0], boundary.normals[:, 1]
    B[0, 0::2] = w * nx
    B[1, 1::2] = w * ny
    B[2, 0::2] = w * ny
    B[2, 1::2] = w * nx
    return B


def vem_parts(boundary) -> dict[str, np.ndarray]:
    """Material-free parts: ``K_c = mu (lam Kc_lam + Kc_mu)``, the stabilisation
    projector ``S = I - P`` and the node lengths (NumPy)."""
    B = strain_operator(boundary)
    D_lam = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    D_mu = np.diag([2.0, 2.0, 1.0])
    N = _linear_fields(boundary.nodes - boundary.nodes.mean(axis=0))
    rel = boundary.nodes - boundary.nodes.mean(axis=0)
    centroid = polygon_centroid(boundary.vertices) - boundary.nodes.mean(axis=0)
    w0 = 0.5 * boundary.lengths * np.abs(np.sum((boundary.nodes - (centroid + boundary.nodes.mean(axis=0)))
                                                 * boundary.normals, axis=1)) / boundary.area
    C = np.concatenate([np.ones((1, rel.shape[0])), rel.T])  # sum w = 1, sum w x = x_c
    w = w0 + C.T @ np.linalg.solve(C @ C.T, np.concatenate([[1.0], centroid]) - C @ w0)
    return {
        "body": np.kron(boundary.area * w / boundary.lengths, np.eye(2)).T,
        "Kc_lam": boundary.area * B.T @ D_lam @ B,
        "Kc_mu": boundary.area * B.T @ D_mu @ B,
        "S": np.eye(N.shape[0]) - N @ np.linalg.solve(N.T @ N, N.T),
        "lengths": np.repeat(boundary.lengths, 2),
    }


def vem_body_tractions(parts, nu, plane: str = "strain"):
    """``T`` ``(2 s, 2)``: nodal tractions ``a T b`` of a uniform body force ``b`` (module docstring)."""
    return jnp.asarray(parts["body"])


def vem_stiffness_from_parts(parts, E, nu, a, plane: str = "strain", tau=1.0):
    """Traction stiffness from :func:`vem_parts` (pure JAX)."""
    nu_k = effective_poisson(nu, plane)
    lam = 2.0 * nu_k / (1.0 - 2.0 * nu_k)  # mu = 1
    Kc = lam * parts["Kc_lam"] + parts["Kc_mu"]
    Ks = tau * jnp.trace(Kc) / 3.0 * parts["S"]
    mu = E / (2.0 * (1.0 + nu))
    return (mu / a) * (Kc + Ks) / parts["lengths"][:, None]  # nodal force = L_s * traction


def vem_stiffness(boundary, E, nu, a, plane: str = "strain", tau=1.0):
    """Traction stiffness of the VEM polygon whose ``boundary`` is in units of ``a``."""
    check_elastic_constants(E, nu)
    return vem_stiffness_from_parts(vem_parts(boundary), E, nu, a, plane, tau)


def vem_hexagon_stiffness(E, nu, a, n: int = 1, orientation: str = "flat", plane: str = "strain", tau=1.0):
    """Traction stiffness ``K`` (``(12 n, 12 n)``) of the VEM hexagon (module docstring)."""
    return vem_stiffness(hexagon_boundary(n, orientation), E, nu, a, plane, tau)
