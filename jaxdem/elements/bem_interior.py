"""Displacements and stresses inside a BEM cell from its boundary solution (paper eq. 7).

For a point ``xi`` inside the polygon (``c = 1``), the boundary integral equation
with constant elements reads

    u(xi) = G(xi) p - H(xi) u + b(xi) b_body,

with ``G(xi)``, ``H(xi)`` the rows of the element integrals of
:mod:`jaxdem.elements.segment_integrals` for the source ``xi`` (no principal
value: ``xi`` never lies on the boundary) and ``b(xi)`` the domain integral of
``u*``. The moments are evaluated in ``jax.numpy``, so the strain is the exact
derivative ``jax.jacfwd`` of this closed form ("kinematic equations" of the
paper) and the stress follows from Hooke's law. Everything is in units of the
cell (``a = 1``); the physical scaling is ``u = (a / mu) G p - H u + (a^2 / mu) b``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxdem.elements.bem_hexagon import PolygonBoundary, bem_from_parts, body_from_parts, body_parts, kernel_parts
from jaxdem.elements.kelvin import effective_poisson
from jaxdem.elements.segment_integrals import segment_moments


def interior_displacement(boundary: PolygonBoundary, xi, u, p, E, nu, a, plane: str = "strain", body=None):
    """``u(xi)`` (eq. 7) at one interior point ``xi`` ``(2,)`` in units of ``a`` (cell
    coordinates), from nodal displacements ``u`` and tractions ``p`` ``(2 s,)`` in user
    units; optional uniform ``body`` force ``(2,)`` per volume. Returns ``(2,)``."""
    nu_k = effective_poisson(nu, plane)
    mu = E / (2.0 * (1.0 + nu))
    x = jnp.reshape(xi, (1, 2))
    moments = segment_moments(x, boundary.nodes, 0.5 * boundary.lengths, boundary.tangents, boundary.normals,
                              self_mask=jnp.zeros((1, boundary.nodes.shape[0]), dtype=bool), xp=jnp)
    G, H = bem_from_parts(kernel_parts(moments, boundary, xp=jnp), nu_k)
    out = (a / mu) * G @ p - H @ u
    if body is not None:
        out = out + (a * a / mu) * body_from_parts(body_parts(x, boundary, xp=jnp), nu_k) @ body
    return out


def interior_stress(boundary: PolygonBoundary, xi, u, p, E, nu, a, plane: str = "strain", body=None):
    """In-plane stress ``(s_xx, s_yy, s_xy)`` at ``xi`` from the derivative of
    :func:`interior_displacement` and Hooke's law (plane strain or stress)."""
    grad = jax.jacfwd(interior_displacement, argnums=1)(boundary, xi, u, p, E, nu, a, plane, body) / a
    eps = 0.5 * (grad + grad.T)
    nu_k = effective_poisson(nu, plane)
    mu = E / (2.0 * (1.0 + nu))
    lam = 2.0 * mu * nu_k / (1.0 - 2.0 * nu_k)
    tr = eps[0, 0] + eps[1, 1]
    return jnp.stack([lam * tr + 2 * mu * eps[0, 0], lam * tr + 2 * mu * eps[1, 1], 2 * mu * eps[0, 1]])
