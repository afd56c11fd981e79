"""Honeycomb meshes: regular hexagons of side ``a`` clipped to a domain (FHEM, paper section 2).

Flat-oriented hexagons (an edge with outward normal ``+x``) sit in rows at
``y = y0 + 1.5 a j`` with centres ``x = x0 + sqrt(3) a (i + (j mod 2) / 2)``, with
``origin = (x0, y0)``. The domain is a convex polygon (the outline), minus any
number of circular holes (tunnels, boreholes). Each hexagon is clipped to it:

- **outline**: exact Sutherland-Hodgman clipping by the half-planes of the sides,
  so straight faces stay straight. :func:`honeycomb_rectangle` aligns the
  rectangle ``[0, sqrt(3) a nx] x [0, 1.5 a ny]`` with the lattice, so that
  clipping leaves only whole, half and quarter hexagons: no slivers.
- **circular holes**: each circle is replaced by the polygon through its
  crossings with the hexagon edges (a chord in every cut cell), so the cut
  cells stay convex and neighbours share their crossing points exactly. The
  geometric error is the area between the arcs and the chords, about
  ``(L^3 / 12 R)`` per chord of length ``L``; :attr:`PolygonMesh.area_error`
  reports it.

To avoid slivers, lattice vertices within ``snap * a`` of a side or a circle are
first moved onto it (every cell moves a shared vertex alike), and clipped
pieces smaller than ``min_area * a^2`` are dropped (their area counts in the
area error).

The mesh is a :class:`PolygonMesh`:

- ``cells``: counter-clockwise vertex lists in units of ``a``, relative to each
  cell's centre;
- ``centres``;
- the boundary-element edges: one per polygon edge, with its cell, midpoint,
  outward normal and length;
- ``interfaces``: pairs of edges shared by two cells, the first one's normal
  pointing into the second;
- ``external``: edges on the domain's boundary, with ``face`` naming the side
  of the outline (``face_names``) or the hole (``"hole0"``, ``"hole1"``, ...).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from jaxdem.errors import InvalidGeometryError

_TOL = 1e-9  # geometric tolerance in units of a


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
    face: np.ndarray  # (n_external,) side or hole name
    width: float  # bounding box of the cells, user units
    height: float
    exact_area: float  # area of the domain (outline minus holes), user units

    @property
    def n_cells(self) -> int:
        return len(self.cells)

    @property
    def area(self) -> float:
        return float(sum(_area(c) for c in self.cells)) * self.a**2

    @property
    def area_error(self) -> float:
        """Relative area error of the cells against the exact domain."""
        return (self.area - self.exact_area) / self.exact_area

    def turned(self, angle: float) -> "PolygonMesh":
        """The same mesh turned by ``angle`` (radians, counter-clockwise) about the origin:
        a honeycomb at any orientation (its cells, edge data and faces move with it)."""
        c, s = np.cos(angle), np.sin(angle)
        rot = np.array([[c, s], [-s, c]])  # row vectors: x @ rot turns x by angle
        vertices = np.concatenate(self.vertices()) @ rot
        span = vertices.max(axis=0) - vertices.min(axis=0)
        return replace(self, centres=self.centres @ rot, cells=tuple(np.asarray(cell) @ rot for cell in self.cells),
                       edge_mid=self.edge_mid @ rot, edge_normal=self.edge_normal @ rot,
                       width=float(span[0]), height=float(span[1]))

    def vertices(self) -> list:
        """Per cell, its ``(k, 2)`` vertices in user units."""
        return [centre + cell * self.a for cell, centre in zip(self.cells, self.centres)]

    def vertex_displacements(self, U) -> list:
        """Per cell, ``(k, 2)`` displacements of its vertices from the nodal ``U``
        ``(nodes, 2)`` (``n`` nodes per edge): vertex ``k`` moves with the mean of the two
        boundary nodes beside it (the last node of edge ``k - 1``, the first of edge ``k``)."""
        U = np.asarray(U)
        per_edge = U.shape[0] // self.edge_cell.size
        out = []
        for c in range(self.n_cells):
            edges = np.arange(self.cell_first_edge[c], self.cell_first_edge[c + 1])
            first, last = edges * per_edge, edges * per_edge + per_edge - 1
            out.append(0.5 * (U[first] + U[np.roll(last, 1)]))
        return out


def _area(v):
    w = np.roll(v, -1, axis=0)
    return 0.5 * float(np.sum(v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]))


def _clip(poly, phi, crossing):
    """Sutherland-Hodgman: keep the part of ``poly`` where ``phi <= 0``.

    ``phi`` is evaluated at the vertices (points with ``|phi| <= tol`` count as on
    the boundary); ``crossing(p, q)`` returns the boundary point on segment ``pq``.
    """
    out = []
    values = phi(poly)
    values = np.where(np.abs(values) <= _TOL, 0.0, values)
    for k in range(len(poly)):
        p, q = poly[k], poly[(k + 1) % len(poly)]
        dp, dq = values[k], values[(k + 1) % len(poly)]
        if dp <= 0:
            out.append(p)
        if dp * dq < 0:
            # the same point whichever cell clips the shared edge: order the ends
            a_, b_ = (p, q) if tuple(p) < tuple(q) else (q, p)
            out.append(crossing(a_, b_))
    return np.array(out).reshape(-1, 2)


def _half_plane(p0, normal):
    """``phi`` and ``crossing`` of the half-plane ``(x - p0) . normal <= 0``."""
    def phi(x):
        return (x - p0) @ normal

    def crossing(p, q):
        dp, dq = phi(p), phi(q)
        return p + (q - p) * (dp / (dp - dq))

    return phi, crossing


def _outside_circle(centre, radius):
    """``phi`` and ``crossing`` of the outside of a circle (the hole is removed)."""
    def phi(x):
        return radius - np.linalg.norm(x - centre, axis=-1)

    def crossing(p, q):
        d, f = q - p, p - centre
        A, B, C = d @ d, 2.0 * f @ d, f @ f - radius**2
        s = np.sqrt(max(B * B - 4.0 * A * C, 0.0))
        roots = [(-B - s) / (2 * A), (-B + s) / (2 * A)]
        t = min(roots, key=lambda r: abs(r - 0.5) if 0.0 <= r <= 1.0 else np.inf)
        return p + t * d

    return phi, crossing


def _check_outline(outline):
    outline = np.asarray(outline, dtype=np.float64)
    if outline.ndim != 2 or outline.shape[1] != 2 or len(outline) < 3 or not np.all(np.isfinite(outline)):
        raise InvalidGeometryError("outline must be a (k >= 3, 2) array of finite vertices")
    e = np.roll(outline, -1, axis=0) - outline
    cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    if np.any(cross <= 0):
        raise InvalidGeometryError(
            "outline must be a convex polygon with counter-clockwise vertices; cover a non-convex "
            "domain by convex outlines or by holes")
    return outline


def _snap(vertices, sides, holes, tol):
    """Move vertices within ``tol`` of an outline side or a hole circle onto it."""
    v = vertices.copy()
    for p0, p1, normal in sides:
        d = (v - p0) @ normal
        along = (v - p0) @ (p1 - p0) / ((p1 - p0) @ (p1 - p0))
        near = (np.abs(d) < tol) & (along >= 0.0) & (along <= 1.0)
        v[near] -= d[near, None] * normal
    for centre, radius in holes:
        r = np.linalg.norm(v - centre, axis=1)
        near = np.abs(r - radius) < tol
        v[near] = centre + (v[near] - centre) * (radius / r[near])[:, None]
    return v


def _disk_in_outline_area(outline, centre, radius, samples=4096):
    angles = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
    circle = centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    for k in range(len(outline)):
        p0, p1 = outline[k], outline[(k + 1) % len(outline)]
        t = (p1 - p0) / np.linalg.norm(p1 - p0)
        circle = _clip(circle, *_half_plane(p0, np.array([t[1], -t[0]])))
        if len(circle) < 3:
            return 0.0
    # the polygon inscribed with ``samples`` vertices: correct its area to the disk's
    return _area(circle) * (np.pi / (0.5 * samples * np.sin(2 * np.pi / samples)))


def _sides(outline):
    """``(p0, p1, outward normal)`` of each side of the counter-clockwise ``outline``."""
    ends = np.roll(outline, -1, axis=0)
    tangents = (ends - outline) / np.linalg.norm(ends - outline, axis=1)[:, None]
    return [(outline[k], ends[k], np.array([tangents[k, 1], -tangents[k, 0]])) for k in range(len(outline))]


def _cut_by_holes(poly, circles):
    """``poly`` with each circle's inside removed: the arc replaced by the chord through its
    crossings with the edges (convex, and neighbours share the crossings); a hole that
    crosses one cell more than once, or lies inside it, is an error (the cells are too
    coarse for it)."""
    for centre, radius in circles:
        if len(poly) < 3:
            break
        phi, crossing = _outside_circle(centre, radius)
        values = phi(poly)
        values = np.where(np.abs(values) <= _TOL, 0.0, values)
        changes = np.sum(values * np.roll(values, -1) < 0)
        edge = np.roll(poly, -1, axis=0) - poly
        outward = np.stack([edge[:, 1], -edge[:, 0]], axis=1)
        inside_cell = np.all(np.sum((centre - poly) * outward, axis=1) <= 0)
        if changes > 2 or (inside_cell and np.all(values < 0)):
            raise InvalidGeometryError("a hole crosses one cell more than once: make a smaller than the radius")
        poly = _clip(poly, phi, crossing)
    return poly


def honeycomb_mesh(outline, a: float, holes=(), origin=(0.0, 0.0), face_names=None,
                   snap: float = 0.05, min_area: float = 1e-3) -> PolygonMesh:
    """Cover ``outline`` minus circular ``holes`` by hexagons of side ``a`` (module docstring).

    **Arguments:**

    - `outline`: ``(k, 2)`` vertices of a convex polygon, counter-clockwise, user units.
    - `a`: hexagon side.
    - `holes`: ``(cx, cy, radius)`` triples; a hole may cross the outline
      (a quarter plate with the hole centred at a corner).
    - `origin`: a hexagon centre of the lattice.
    - `face_names`: one name per side (side ``k`` runs from vertex ``k`` to ``k + 1``);
      default ``"side0"``, ``"side1"``, ...
    - `snap`, `min_area`: sliver control, in units of ``a`` and ``a^2``.

    **Returns:** a :class:`PolygonMesh`. Raises
    :class:`~jaxdem.errors.InvalidGeometryError` for a non-convex outline, a
    hole smaller than about one cell, or an empty mesh.
    """
    if not a > 0:
        raise InvalidGeometryError(f"hexagon side a must be positive, got {a}")
    outline = _check_outline(outline) / a
    names = [f"side{k}" for k in range(len(outline))] if face_names is None else list(face_names)
    if len(names) != len(outline):
        raise InvalidGeometryError(f"face_names needs {len(outline)} names, got {len(names)}")
    circles = []
    for hole in holes:
        cx, cy, radius = (float(v) for v in hole)
        if not radius >= a:
            raise InvalidGeometryError(f"hole radius {radius} is below the hexagon side {a}: refine the mesh")
        circles.append((np.array([cx, cy]) / a, radius / a))
    sides = _sides(outline)

    origin = np.asarray(origin, dtype=np.float64) / a
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    j_range = range(int(np.floor((lo[1] - origin[1]) / 1.5)) - 1, int(np.ceil((hi[1] - origin[1]) / 1.5)) + 2)
    i_range = range(int(np.floor((lo[0] - origin[0]) / np.sqrt(3.0))) - 2,
                    int(np.ceil((hi[0] - origin[0]) / np.sqrt(3.0))) + 2)
    angles = -np.pi / 6.0 + np.arange(6) * np.pi / 3.0
    hexagon = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    cells, centres = [], []
    for j in j_range:
        for i in i_range:
            c = origin + np.array([np.sqrt(3.0) * (i + 0.5 * (j % 2)), 1.5 * j])
            poly = _snap(hexagon + c, sides, circles, snap)
            for p0, _, normal in sides:
                poly = _clip(poly, *_half_plane(p0, normal))
                if len(poly) < 3:
                    break
            poly = _cut_by_holes(poly, circles)
            if len(poly) < 3:
                continue
            keep = np.linalg.norm(poly - np.roll(poly, 1, axis=0), axis=1) > _TOL  # drop repeated vertices
            poly = poly[keep]
            if len(poly) >= 3 and _area(poly) > min_area:
                cells.append(poly - c)
                centres.append(c)
    if not cells:
        raise InvalidGeometryError("the honeycomb mesh is empty: the domain is smaller than one cell")
    exact = abs(_area(outline)) - sum(_disk_in_outline_area(outline, c, r) for c, r in circles)
    return _mesh_from_cells(a, cells, centres, lambda ends, normals: _face_names(ends, sides, names, circles), exact)


def _face_names(ends, sides, names, circles):
    """The side or hole name of each external edge ``ends`` ``(e, 2, 2)`` (units of ``a``)."""
    face = np.full(len(ends), "", dtype=object)
    for (p0, _, normal), name in zip(sides, names):
        on = np.all(np.abs((ends - p0) @ normal) < 1e-7, axis=1)
        face[on & (face == "")] = name
    for h, (centre, radius) in enumerate(circles):
        on = np.all(np.abs(np.linalg.norm(ends - centre, axis=-1) - radius) < 1e-7, axis=1)
        face[on & (face == "")] = f"hole{h}"
    return face


def _mesh_from_cells(a, cells, centres, name_faces, exact_area):
    """The :class:`PolygonMesh` of ``cells`` (units of ``a``, relative to ``centres``);
    ``name_faces(ends, normals)`` names the external edges, ``exact_area`` in units of ``a^2``."""
    mids, normals, lengths, owner, first, ends = [], [], [], [], [0], []
    for k, (poly, c) in enumerate(zip(cells, centres)):
        q = np.roll(poly, -1, axis=0)
        t = q - poly
        length = np.linalg.norm(t, axis=1)
        mids.append(0.5 * (poly + q) + c)
        ends.append(np.stack([poly + c, q + c], axis=1))
        normals.append(np.stack([t[:, 1], -t[:, 0]], axis=1) / length[:, None])
        lengths.append(length)
        owner.append(np.full(len(poly), k))
        first.append(first[-1] + len(poly))
    mids, normals, lengths = np.concatenate(mids), np.concatenate(normals), np.concatenate(lengths)
    ends = np.concatenate(ends)
    keys, pairs = {}, []
    for e, m in enumerate(np.round(mids / _TOL).astype(np.int64)):
        key = (int(m[0]), int(m[1]))
        if key in keys:
            pairs.append((keys.pop(key), e))
        else:
            keys[key] = e
    external = np.array(sorted(keys.values()), dtype=np.int64)
    face = name_faces(ends[external], normals[external])
    if np.any(face == ""):
        raise InvalidGeometryError("honeycomb: an unmatched edge lies inside the domain (a dropped sliver); "
                                   "lower min_area")
    all_vertices = np.concatenate([p + c for p, c in zip(cells, centres)])
    extent = all_vertices.max(axis=0) - all_vertices.min(axis=0)
    return PolygonMesh(
        a=float(a), centres=np.array(centres) * a, cells=tuple(cells), edge_cell=np.concatenate(owner),
        edge_mid=mids * a, edge_normal=normals, edge_length=lengths * a, cell_first_edge=np.array(first),
        interfaces=np.array(pairs, dtype=np.int64).reshape(-1, 2), external=external, face=face.astype(str),
        width=float(extent[0]) * a, height=float(extent[1]) * a, exact_area=float(exact_area) * a**2,
    )


def honeycomb_rectangle(nx: int, ny: int, a: float = 1.0, holes=()) -> PolygonMesh:
    """The rectangle ``[0, sqrt(3) a nx] x [0, 1.5 a ny]`` covered by hexagons of side ``a``.

    **Arguments:** `nx` cells per row (``>= 1``), `ny` row spacings (``>= 1``), `a`,
    optional circular `holes` as in :func:`honeycomb_mesh`.

    **Returns:** a :class:`PolygonMesh` (module docstring) whose faces are named
    ``"bottom"``, ``"right"``, ``"top"``, ``"left"``. Without holes it has no
    area error.
    """
    if nx < 1 or ny < 1 or not a > 0:
        raise InvalidGeometryError(f"honeycomb needs nx, ny >= 1 and a > 0, got {nx}, {ny}, {a}")
    w, h = np.sqrt(3.0) * nx * a, 1.5 * ny * a
    outline = np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])
    return honeycomb_mesh(outline, a, holes, face_names=("bottom", "right", "top", "left"))


def honeycomb_block(nx: int, ny: int, a: float = 1.0) -> PolygonMesh:
    """``ny`` rows of ``nx`` whole hexagons of side ``a`` (no clipping): a block with jagged
    sides, every other row sticking out by half a cell at both ends.

    The cell centres are those of the lattice of the module docstring with
    ``origin = (0, 0)``. External edges are named by their outward normal: the
    vertical edges ``"left"`` and ``"right"``, the slanted ones ``"bottom"`` and
    ``"top"``. The block's ends, the vertical edges of the rows that stick out, are
    ``"left_end"`` and ``"right_end"``.
    """
    if nx < 1 or ny < 1 or not a > 0:
        raise InvalidGeometryError(f"a honeycomb block needs nx, ny >= 1 and a > 0, got {nx}, {ny}, {a}")
    angles = -np.pi / 6.0 + np.arange(6) * np.pi / 3.0
    hexagon = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    centres = [np.array([np.sqrt(3.0) * (i + 0.5 * (j % 2)), 1.5 * j]) for j in range(ny) for i in range(nx)]

    def name_faces(ends, normals):
        x = ends[:, :, 0].mean(axis=1)
        vertical = np.abs(normals[:, 0]) > 0.99
        face = np.where(normals[:, 1] > 0, "top", "bottom").astype(object)
        face[vertical & (normals[:, 0] < 0)] = "left"
        face[vertical & (normals[:, 0] > 0)] = "right"
        face[vertical & (x < x[vertical].min() + _TOL)] = "left_end"
        face[vertical & (x > x[vertical].max() - _TOL)] = "right_end"
        return face

    return _mesh_from_cells(a, [hexagon] * len(centres), centres, name_faces, len(centres) * 1.5 * np.sqrt(3.0))
