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

**Known defects of this element** (measured in the tests; ``docs/theory.md``, "Corrections to the paper").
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

import jax.numpy as jnp
import numpy as np

from jaxdem.elements.kelvin import check_elastic_constants, effective_poisson
from jaxdem.elements.segment_integrals import domain_moments, segment_moments
from jaxdem.errors import InvalidParameterError

LOG_REFERENCE = 1.25  # rho / a: reference length of ln r in the Kelvin kernel


@dataclass(frozen=True)
class PolygonBoundary:
    """Constant boundary elements of a convex polygon, lengths in units of ``a``.

    ``nodes``, ``tangents``, ``normals``: ``(s, 2)`` with ``s = n x edges``;
    ``lengths``: ``(s,)``; ``area``: enclosed area; ``moments``: dict of ``(s, s)``
    arrays (source node, element) of :func:`segment_moments`.
    """

    n: int
    vertices: np.ndarray
    nodes: np.ndarray
    tangents: np.ndarray
    normals: np.ndarray
    lengths: np.ndarray
    area: float
    moments: dict


def polygon_boundary(vertices, n: int = 1) -> PolygonBoundary:
    """Split each edge of the counter-clockwise polygon ``vertices`` into ``n`` elements."""
    if int(n) != n or n < 1:
        raise InvalidParameterError(f"elements per edge must be a positive integer, got {n}")
    vertices = np.asarray(vertices, dtype=np.float64)
    closed = np.concatenate([vertices, vertices[:1]])
    area = 0.5 * float(np.sum(closed[:-1, 0] * closed[1:, 1] - closed[1:, 0] * closed[:-1, 1]))
    if area <= 0:
        raise InvalidParameterError("polygon vertices must be counter-clockwise with positive area")
    frac = np.arange(n + 1) / n
    ends = np.stack([closed[e] + np.outer(frac, closed[e + 1] - closed[e]) for e in range(len(vertices))])
    p1, p2 = ends[:, :-1].reshape(-1, 2), ends[:, 1:].reshape(-1, 2)
    lengths = np.linalg.norm(p2 - p1, axis=1)
    tangents = (p2 - p1) / lengths[:, None]
    normals = np.stack([tangents[:, 1], -tangents[:, 0]], axis=1)
    nodes = 0.5 * (p1 + p2)
    moments = segment_moments(nodes, nodes, 0.5 * lengths, tangents, normals, self_mask=np.eye(len(nodes), dtype=bool))
    return PolygonBoundary(int(n), vertices, nodes, tangents, normals, lengths, area, moments)


def polygon_centroid(vertices) -> np.ndarray:
    """Centroid ``(2,)`` of the counter-clockwise polygon ``vertices`` ``(k, 2)``."""
    v = np.asarray(vertices, dtype=np.float64)
    w = np.roll(v, -1, axis=0)
    cross = v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]
    return np.sum((v + w) * cross[:, None], axis=0) / (3.0 * np.sum(cross))


def hexagon_vertices(orientation: str = "flat") -> np.ndarray:
    """The six vertices of the unit regular hexagon (side 1, centre at the origin)."""
    start = {"flat": -np.pi / 6.0, "pointy": 0.0}
    if orientation not in start:
        raise InvalidParameterError(f"orientation must be 'flat' or 'pointy', got {orientation!r}")
    angles = start[orientation] + np.arange(6) * np.pi / 3.0
    return np.stack([np.cos(angles), np.sin(angles)], axis=1)


@lru_cache(maxsize=32)
def hexagon_boundary(n: int = 1, orientation: str = "flat") -> PolygonBoundary:
    """The unit hexagon split into ``n`` constant elements per edge (cached)."""
    return polygon_boundary(hexagon_vertices(orientation), n)


def kernel_parts(moments, boundary: PolygonBoundary, xp=np) -> dict:
    """``G`` and ``H`` parts for the sources of ``moments`` (``(p, s)`` arrays of
    :func:`segment_moments`), each ``(2 p, 2 s)``: rows (source, i), columns (element, k)."""
    m = {k: v[:, :, None, None] for k, v in moments.items()}
    t, nn = boundary.tangents, boundary.normals

    def outer(a, b):
        return a[None, :, :, None] * b[None, :, None, :]

    tt, tn, nt, nnm = outer(t, t), outer(t, nn), outer(nn, t), outer(nn, nn)
    eye = np.eye(2)
    half = (0.5 * boundary.lengths)[None, :, None, None]
    parts = {
        "G_ln": eye * (m["I_ln"] - 2.0 * half * np.log(LOG_REFERENCE)),
        "G_rr": tt * m["I_tt"] + (tn + nt) * m["I_tn"] + nnm * m["I_nn"],
        "H_theta": eye * m["theta"],
        "H_rr": tt * m["J_tt"] + (tn + nt) * m["J_tn"] + nnm * m["J_nn"],
        "H_skew": (tn - nt) * m["L"],
    }
    p, s = moments["theta"].shape
    return {k: xp.reshape(xp.transpose(v, (0, 2, 1, 3)), (2 * p, 2 * s)) for k, v in parts.items()}


def body_parts(x, boundary: PolygonBoundary, xp=np) -> dict:
    """``D_ln``, ``D_rr`` ``(2 p, 2)``: ``int_Omega u*_ik(y, x_p)`` for a unit body force ``b_i``."""
    d_ln, d_rr = domain_moments(x, boundary.nodes, 0.5 * boundary.lengths, boundary.tangents, boundary.normals, xp=xp)
    p = x.shape[0]
    return {"D_ln": xp.reshape(xp.einsum("s,ik->ski", d_ln - boundary.area * np.log(LOG_REFERENCE), np.eye(2)),
                               (2 * p, 2)),
            "D_rr": xp.reshape(xp.transpose(d_rr, (0, 2, 1)), (2 * p, 2))}


def bem_parts(boundary: PolygonBoundary) -> dict[str, np.ndarray]:
    """The material-free parts of ``G`` and ``H`` (each ``(2 s, 2 s)``) and of the
    body-force vector (``(2 s, 2)``), NumPy.

    ``G = A (M G_ln - G_rr)``, ``H = B ((1 - 2 nu) H_theta + 2 H_rr - (1 - 2 nu) H_skew)``
    with ``A, B, M`` of :mod:`jaxdem.elements.kelvin` (``mu = 1``); see
    :mod:`jaxdem.elements.segment_integrals` for the moments.
    """
    return {**kernel_parts(boundary.moments, boundary), **body_parts(boundary.nodes, boundary)}


def bem_from_parts(parts, nu):
    """``G`` and ``H`` (``mu = 1``) from :func:`bem_parts` for the Poisson ratio ``nu``."""
    A = -1.0 / (8.0 * jnp.pi * (1.0 - nu))
    B = -1.0 / (4.0 * jnp.pi * (1.0 - nu))
    G = A * ((3.0 - 4.0 * nu) * parts["G_ln"] - parts["G_rr"])
    H = B * ((1.0 - 2.0 * nu) * (parts["H_theta"] - parts["H_skew"]) + 2.0 * parts["H_rr"])
    return G, H


def bem_matrices(boundary: PolygonBoundary, nu):
    """``G`` and ``H`` of the polygon in units of ``a`` (``mu = 1``), each ``(2 s, 2 s)``."""
    return bem_from_parts(bem_parts(boundary), nu)


def bem_stiffness_from_parts(parts, E, nu, a, plane: str = "strain"):
    """Traction stiffness ``K = mu / a * G^-1 (1/2 I + H)`` from :func:`bem_parts` (pure JAX)."""
    G, H = bem_from_parts(parts, effective_poisson(nu, plane))
    mu = E / (2.0 * (1.0 + nu))
    return (mu / a) * jnp.linalg.solve(G, 0.5 * jnp.eye(G.shape[0]) + H)


def bem_body_tractions(parts, nu, plane: str = "strain"):
    """``T`` ``(2 s, 2)``: the body-force tractions ``V = B^-1 b = a T b`` of eq. (4) for a
    uniform body force ``b`` (force per volume), with ``b`` of eq. (2) from the domain
    integral of ``u*`` (:func:`~jaxdem.elements.segment_integrals.domain_moments`)."""
    nu_k = effective_poisson(nu, plane)
    G, _ = bem_from_parts(parts, nu_k)
    return jnp.linalg.solve(G, body_from_parts(parts, nu_k))


def body_from_parts(parts, nu):
    """``b`` of eq. (2) per unit body force (``mu = 1``), ``(2 p, 2)``, from :func:`body_parts`."""
    A = -1.0 / (8.0 * jnp.pi * (1.0 - nu))
    return A * ((3.0 - 4.0 * nu) * parts["D_ln"] - parts["D_rr"])


def bem_stiffness(boundary: PolygonBoundary, E, nu, a, plane: str = "strain"):
    """Traction stiffness of a polygon whose ``boundary`` is given in units of ``a``."""
    check_elastic_constants(E, nu)
    return bem_stiffness_from_parts(bem_parts(boundary), E, nu, a, plane)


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
    return bem_stiffness(hexagon_boundary(n, orientation), E, nu, a, plane)
