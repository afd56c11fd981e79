"""Honeycomb meshes of rectangles: regular hexagons of side ``a``, halved along the faces.

Flat-oriented hexagons (an edge with outward normal ``+x``) sit in rows at
``y = 1.5 a j`` with centres ``x = sqrt(3) a (i + j / 2)``. A rectangle
``[0, sqrt(3) a nx] x [0, 1.5 a ny]`` then has its vertical faces through the
centres of every other row and along cell edges in between. Its horizontal faces
run through the centres of the first and last rows. Clipping the cells to the
rectangle therefore leaves only whole hexagons, half hexagons and quarter
hexagons: no slivers, no area error, straight faces.

The mesh is a :class:`PolygonMesh`:

- ``cells``: counter-clockwise vertex lists in units of ``a``, relative to each
  cell's centre;
- ``centres``;
- the boundary-element edges: one per polygon edge, with its cell, midpoint,
  outward normal and length;
- ``interfaces``: pairs of edges shared by two cells, the first one's normal
  pointing into the second;
- ``external``: edges on the rectangle's faces, with ``face`` naming which.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidGeometryError


@dataclass(frozen=True)
class PolygonMesh:
    """Convex polygonal cells with shared-edge topology (see module docstring)."""

    a: float
    centres: np.ndarray  # (n_cells, 2), user units
    cells: tuple  # per cell: (k, 2) vertices in units of a, relative to its centre
    edge_cell: np.ndarray  # (n_edges,)
    edge_mid: np.ndarray  # (n_edges, 2), user units
    edge_normal: np.ndarray  # (n_edges, 2)
    edge_length: np.ndarray  # (n_edges,), user units
    cell_first_edge: np.ndarray  # (n_cells + 1,) edges of cell c are first[c]:first[c+1]
    interfaces: np.ndarray  # (n_interfaces, 2) edge indices
    external: np.ndarray  # (n_external,) edge indices
    face: np.ndarray  # (n_external,) 'left' | 'right' | 'bottom' | 'top'
    width: float
    height: float

    @property
    def n_cells(self) -> int:
        return len(self.cells)

    @property
    def area(self) -> float:
        return float(sum(_area(c) for c in self.cells)) * self.a**2


def _area(v):
    w = np.roll(v, -1, axis=0)
    return 0.5 * float(np.sum(v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]))


def _clip(poly, axis, level, keep_below):
    """Sutherland-Hodgman clip of a convex polygon by ``x_axis <= level`` (or ``>=``)."""
    out = []
    sign = 1.0 if keep_below else -1.0
    for k in range(len(poly)):
        p, q = poly[k], poly[(k + 1) % len(poly)]
        dp, dq = sign * (level - p[axis]), sign * (level - q[axis])
        if dp >= 0:
            out.append(p)
        if dp * dq < 0:
            out.append(p + (q - p) * (dp / (dp - dq)))
    return np.array(out)


def honeycomb_rectangle(nx: int, ny: int, a: float = 1.0) -> PolygonMesh:
    """The rectangle ``[0, sqrt(3) a nx] x [0, 1.5 a ny]`` covered by hexagons of side ``a``.

    **Arguments:** `nx` cells per row (``>= 1``), `ny` row spacings (``>= 1``), `a`.

    **Returns:** a :class:`PolygonMesh` (module docstring).
    """
    if nx < 1 or ny < 1 or not a > 0:
        raise InvalidGeometryError(f"honeycomb needs nx, ny >= 1 and a > 0, got {nx}, {ny}, {a}")
    width, height = np.sqrt(3.0) * nx, 1.5 * ny  # in units of a
    angles = -np.pi / 6.0 + np.arange(6) * np.pi / 3.0
    hexagon = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    tol = 1e-9
    cells, centres = [], []
    for j in range(ny + 1):
        for i in range(-1, nx + 2):
            c = np.array([np.sqrt(3.0) * (i + 0.5 * (j % 2)), 1.5 * j])
            poly = hexagon + c
            for axis, level, below in ((0, 0.0, False), (0, width, True), (1, 0.0, False), (1, height, True)):
                if len(poly):
                    poly = _clip(poly, axis, level, below)
            if len(poly) < 3:
                continue
            keep = np.linalg.norm(poly - np.roll(poly, 1, axis=0), axis=1) > tol  # drop repeated vertices
            poly = poly[keep]
            if len(poly) >= 3 and _area(poly) > tol:
                cells.append(poly - c)
                centres.append(c)
    mids, normals, lengths, owner, first = [], [], [], [], [0]
    for k, (poly, c) in enumerate(zip(cells, centres)):
        q = np.roll(poly, -1, axis=0)
        t = q - poly
        length = np.linalg.norm(t, axis=1)
        mids.append(0.5 * (poly + q) + c)
        normals.append(np.stack([t[:, 1], -t[:, 0]], axis=1) / length[:, None])
        lengths.append(length)
        owner.append(np.full(len(poly), k))
        first.append(first[-1] + len(poly))
    mids, normals, lengths = np.concatenate(mids), np.concatenate(normals), np.concatenate(lengths)
    keys = {}
    pairs = []
    for e, m in enumerate(np.round(mids / tol).astype(np.int64)):
        key = (int(m[0]), int(m[1]))
        if key in keys:
            pairs.append((keys.pop(key), e))
        else:
            keys[key] = e
    external = np.array(sorted(keys.values()), dtype=np.int64)
    face = np.full(external.size, "", dtype=object)
    em = mids[external]
    for name, hit in (("left", np.abs(em[:, 0]) < tol), ("right", np.abs(em[:, 0] - width) < tol),
                      ("bottom", np.abs(em[:, 1]) < tol), ("top", np.abs(em[:, 1] - height) < tol)):
        face[hit] = name
    if np.any(face == ""):
        raise InvalidGeometryError("honeycomb: an unmatched edge lies inside the rectangle")
    return PolygonMesh(
        a=float(a), centres=np.array(centres) * a, cells=tuple(cells), edge_cell=np.concatenate(owner),
        edge_mid=mids * a, edge_normal=normals, edge_length=lengths * a, cell_first_edge=np.array(first),
        interfaces=np.array(pairs, dtype=np.int64).reshape(-1, 2), external=external, face=face.astype(str),
        width=width * a, height=height * a,
    )
