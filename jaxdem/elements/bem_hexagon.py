"""The paper's free hexagon: a constant-element BEM hexagon and its stiffness (eq. 2-4).

Each edge of a regular hexagon of side ``a`` is split into ``n`` straight constant
boundary elements (``n = 1`` is the paper's element). Each carries one node at
its midpoint with a uniform displacement and a uniform traction. Collocating the
boundary integral equation at the nodes (eq. 2, with ``c = 1/2`` at smooth points)
gives

    (1/2 I + H) u = G p,   so   p = K u,   K = G^-1 (1/2 I + H),

which is the paper's ``K = B^-1 A`` (eq. 3-4) with ``A = 1/2 I + H``, ``B = G``.
``K`` maps the ``12 n`` nodal displacements to the nodal tractions (force per
length). DOF order: node ``s`` (counter-clockwise), then ``(u_x, u_y)``.
Node 0 sits on the edge whose outward normal is ``+x`` (``"flat"``) or lies at
angle ``pi/6`` (``"pointy"``, the flat hexagon turned by 30 degrees).

**Scale and units.** Everything is computed for the unit hexagon (``a = 1``,
``mu = 1``), with the logarithm of the Kelvin kernel referred to
``rho = LOG_REFERENCE * a``. Then ``K(E, nu, a) = mu / a * K_unit(nu)`` exactly,
for any user unit, and the element never meets the degenerate scale. With
``rho`` fixed at one user unit, the matrix ``G`` becomes singular at
``a ~ 1.2 - 1.7`` (it depends on ``nu``; ``a = 1.43`` for ``nu = 0.25``).
``LOG_REFERENCE = 1.25`` puts the unit hexagon at effective size 0.8, on the
plateau of best conditioning for every ``nu`` in ``(-1, 0.5)``
(``tests/test_bem_hexagon.py`` measures it).

**Known defects of this element** (measured in the tests; DESIGN.md section 2).
``K`` is not symmetric: ``||K - K^T|| / ||K|| = 0.052`` for ``n = 1``. The value
depends on ``rho``; it is 0.080 with ``rho = a``. ``K`` annihilates the two rigid
translations to round-off, but not the rigid rotation:
``||K u_rot|| / (||K|| ||u_rot||) = 0.059``. It reproduces a uniform strain only to
8.8 % (``n = 1``; independent of ``rho``), and refinement converges like ``n^-1/2``
(6.6, 4.6, 3.2 % for ``n = 2, 4, 8``).

Everything is differentiable in ``E``, ``nu`` and ``a``: the geometric moments
of :mod:`jaxdem.elements.segment_integrals` are fixed numbers of the unit
hexagon, and the material enters in JAX.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import InvalidParameterError
from .kelvin import effective_poisson
from .segment_integrals import segment_moments

LOG_REFERENCE = 1.25  # rho / a: reference length of ln r in the Kelvin kernel


@dataclass(frozen=True)
class HexagonBoundary:
    """Boundary elements of the unit hexagon (side 1, centre at the origin).

    ``nodes``, ``tangents``, ``normals``: ``(6 n, 2)``; ``lengths``: ``(6 n,)``;
    ``moments``: dict of ``(6 n, 6 n)`` arrays (source node, element).
    """

    n: int
    orientation: str
    vertices: np.ndarray
    nodes: np.ndarray
    tangents: np.ndarray
    normals: np.ndarray
    lengths: np.ndarray
    moments: dict


@lru_cache(maxsize=32)
def hexagon_boundary(n: int = 1, orientation: str = "flat") -> HexagonBoundary:
    """The unit hexagon split into ``n`` constant elements per edge (cached)."""
    if int(n) != n or n < 1:
        raise InvalidParameterError(f"elements per edge must be a positive integer, got {n}")
    start = {"flat": -np.pi / 6.0, "pointy": 0.0}
    if orientation not in start:
        raise InvalidParameterError(f"orientation must be 'flat' or 'pointy', got {orientation!r}")
    angles = start[orientation] + np.arange(7) * np.pi / 3.0
    vertices = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    frac = np.arange(n + 1) / n
    ends = np.concatenate([vertices[e] + np.outer(frac, vertices[e + 1] - vertices[e]) for e in range(6)])
    ends = ends.reshape(6, n + 1, 2)
    p1, p2 = ends[:, :-1].reshape(-1, 2), ends[:, 1:].reshape(-1, 2)
    lengths = np.linalg.norm(p2 - p1, axis=1)
    tangents = (p2 - p1) / lengths[:, None]
    normals = np.stack([tangents[:, 1], -tangents[:, 0]], axis=1)
    nodes = 0.5 * (p1 + p2)
    moments = segment_moments(nodes, nodes, 0.5 * lengths, tangents, normals, self_mask=np.eye(6 * n, dtype=bool))
    return HexagonBoundary(n, orientation, vertices[:6], nodes, tangents, normals, lengths, moments)


def _outer(a, b):
    return a[None, :, :, None] * b[None, :, None, :]  # (1, s, 2, 2) over elements


def bem_matrices(boundary: HexagonBoundary, nu):
    """``G`` and ``H`` of the unit hexagon (``mu = 1``), each ``(12 n, 12 n)``."""
    m = {k: jnp.asarray(v)[:, :, None, None] for k, v in boundary.moments.items()}
    t, nn = jnp.asarray(boundary.tangents), jnp.asarray(boundary.normals)
    tt, tn, ntm, nnm = _outer(t, t), _outer(t, nn), _outer(nn, t), _outer(nn, nn)
    eye = jnp.eye(2)
    half = jnp.asarray(0.5 * boundary.lengths)[None, :, None, None]
    A = -1.0 / (8.0 * jnp.pi * (1.0 - nu))
    B = -1.0 / (4.0 * jnp.pi * (1.0 - nu))
    G = A * ((3.0 - 4.0 * nu) * eye * (m["I_ln"] - 2.0 * half * np.log(LOG_REFERENCE))
             - (tt * m["I_tt"] + (tn + ntm) * m["I_tn"] + nnm * m["I_nn"]))
    H = B * ((1.0 - 2.0 * nu) * eye * m["theta"] + 2.0 * (tt * m["J_tt"] + (tn + ntm) * m["J_tn"] + nnm * m["J_nn"])
             - (1.0 - 2.0 * nu) * (tn - ntm) * m["L"])
    size = 2 * boundary.nodes.shape[0]
    # (source, element, i, k) -> rows (source, i), columns (element, k)
    return (G.transpose(0, 2, 1, 3).reshape(size, size), H.transpose(0, 2, 1, 3).reshape(size, size))


def check_elastic_constants(E, nu) -> None:
    """Named errors for ``E <= 0`` or ``nu`` outside ``(-1, 0.5)`` (concrete values only)."""
    E_, nu_ = np.asarray(E), np.asarray(nu)
    if not (np.all(np.isfinite(E_)) and np.all(E_ > 0)):
        raise InvalidParameterError(f"Young's modulus must be positive and finite, got {E}")
    if not (np.all(nu_ > -1.0) and np.all(nu_ < 0.5)):
        raise InvalidParameterError(f"Poisson ratio {nu} lies outside (-1, 0.5)")


def hexagon_stiffness(E, nu, a, n: int = 1, orientation: str = "flat", plane: str = "strain"):
    """Traction stiffness ``K`` (``(12 n, 12 n)``, force per length per displacement).

    **Arguments:**

    - `E`, `nu`: the lab's Young's modulus and Poisson ratio.
    - `a`: side length, in the same length unit as the displacements.
    - `n`: constant elements per edge (``1`` is the paper's element).
    - `orientation`: ``"flat"`` or ``"pointy"``.
    - `plane`: ``"strain"`` or ``"stress"``.

    **Returns:** ``K`` with ``p = K u`` (module docstring). Nodal forces are
    ``lengths * a * p``.
    """
    if not any(isinstance(v, jax.core.Tracer) for v in (E, nu)):  # traced values: checked by the caller
        check_elastic_constants(E, nu)
    nu_k = effective_poisson(nu, plane)
    mu = E / (2.0 * (1.0 + nu))
    G, H = bem_matrices(hexagon_boundary(n, orientation), nu_k)
    return (mu / a) * jnp.linalg.solve(G, 0.5 * jnp.eye(G.shape[0]) + H)
