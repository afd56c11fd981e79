"""Free hexagon element method (FHEM, paper section 2): elastic cells joined by penalty springs.

Every cell of a :class:`~jaxdem.geometry.honeycomb.PolygonMesh` is an elastic
element of :mod:`jaxdem.elements` (``"trefftz"``: the hybrid-Trefftz polygon, the
default; ``"vem"``: the virtual element; ``"bem"``: the paper's constant-element BEM
cell, eq. 2-4, and its consistent variants). It has one
node at the midpoint of each edge, with DOFs ``(u_x, u_y)``; global DOF
``2 * edge + k``. A cell's nodal forces are ``f = L a K u`` (eq. 4 times the
element length). Two cells that share an edge are joined at their two nodes by
the penalty springs of eq. (6): with the first cell's outward normal ``n`` and
``t = (-n_y, n_x)``, the interface traction on it is

    p = (k_n n n^T + k_t t t^T) (u^+ - u^-),   k_n = alpha E / a,  k_t = kt_ratio k_n,

and the nodal force is ``L p`` (equal and opposite on the second cell).

Equilibrium: ``sum_cells L a K u + springs = f_ext + reactions``. With BEM cells
the matrix is non-symmetric (KLU); with Trefftz and VEM cells it is symmetric
(Cholesky). Cells of one node count are computed together, each distinct shape once.
The solve runs in units of ``a`` and ``E``, so the answer does not depend on the
unit system.

Optional loads, absent from the computation when not given:

- ``body_force`` ``b`` (force per volume, e.g. ``(0, -rho g)``): eq. (4)'s
  ``V``, nodal forces ``L a V`` from the element's body-force tractions;
- ``eigenstrain`` ``eps*`` per cell (swelling, gas pressure, prestress): the
  Eshelby forces of eq. (5), ``p^mu = sigma* n`` with ``sigma* = D eps*`` on every
  edge of the cell. Across an interface inside a uniform zone they cancel
  (``p^mu+ + p^mu- = 0``), so only the zone's boundary is loaded, as in the
  paper; a VEM cell with ``eps*`` alone strains by exactly ``eps*`` unstressed.
  The stress of a cell is then ``D eps(u) - sigma*``. Plane strain keeps
  ``eps*_zz = 0``.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float, Int

from jaxdem.elements import ELEMENTS, SYMMETRIC, polygon_boundary
from jaxdem.elements.kelvin import check_elastic_constants, effective_poisson
from jaxdem.errors import InvalidParameterError, is_traced
from jaxdem.geometry.honeycomb import PolygonMesh
from jaxdem.geometry.rigid import rigid_body_modes
from jaxdem.linalg.sparse import SparsePattern, build_pattern

# Penalty alpha = k_n a / E, per dtype, from the penalty study (8 x 8 VEM block in tension,
# tests/test_fhem_domains.py). The interface compliance costs -0.56 / alpha of stiffness;
# round-off grows like alpha * eps. float64: error 5.9e-6 at 1e5, 5.9e-7 at 1e6, 5e-7 at
# 1e9, 8e-5 at 1e10. float32: -5.7e-3 at 1e2, -1.4e-3 at 1e3, +8.5e-3 at 1e4, and from 1e5
# on the answer is wrong (-83 % at 1e6) or the factorisation fails, while the backward
# error stays at 5e-8: a too-large penalty is caught only by this bound.
DEFAULT_ALPHA = {"float64": 1e6, "float32": 1e3}
MAX_ALPHA = {"float64": 1e9, "float32": 1e3}


class FHEMParams(eqx.Module):
    """Differentiable inputs (user units): ``E``, ``nu``, penalty ``alpha = k_n a / E``,
    ``kt_ratio = k_t / k_n``, nodal ``load`` and ``prescribed`` values ``(n_nodes, 2)``,
    VEM stabilisation ``tau``; optional ``body_force`` ``(2,)`` and per-cell
    ``eigenstrain`` ``(n_cells, 3)`` as ``(eps_xx, eps_yy, eps_xy)``."""

    E: Float[Array, ""]
    nu: Float[Array, ""]
    alpha: Float[Array, ""]
    kt_ratio: Float[Array, ""]
    load: Float[Array, "nodes 2"]
    prescribed: Float[Array, "nodes 2"]
    tau: Float[Array, ""]
    body_force: Float[Array, "2"] | None = None
    eigenstrain: Float[Array, "cells 3"] | None = None


class FHEMSystem(eqx.Module):
    """Static topology of an FHEM assembly (build with :func:`fhem_system`)."""

    parts: tuple  # per node count: material-free element matrices, "dof_lengths", "nodes", "area", "normals",
    #               each with a leading axis over the distinct cell shapes of that node count
    group_dofs: tuple  # per node count: (cells, 2 * nodes) DOFs
    group_cells: tuple  # per node count: (cells,) cell indices
    group_shape: tuple  # per node count: (cells,) index of the cell's shape in ``parts``
    spring_dofs: Int[Array, "ni 4"]
    spring_frame: Float[Array, "ni 2 2"]  # rows n, t of the first cell's edge
    spring_length: Float[Array, " ni"]  # units of a
    node_length: Float[Array, " nodes"]  # units of a
    node_xy: Float[Array, "nodes 2"]  # user units
    free: Bool[Array, " ndof"]
    pattern: SparsePattern
    a: float = eqx.field(static=True)
    element: str = eqx.field(static=True)
    plane: str = eqx.field(static=True)
    per_edge: int = eqx.field(static=True, default=1)
    dtype: str = eqx.field(static=True, default="float64")

    @property
    def n_nodes(self) -> int:
        return int(self.node_length.shape[0])

    @property
    def n_cells(self) -> int:
        return int(sum(c.shape[0] for c in self.group_cells))

    def cell_blocks(self, params: FHEMParams):
        """Nodal-force stiffness of every cell, per node count, in units of ``E`` (``a = 1``).
        Each distinct shape is computed once (vectorised over the shapes of a node count)."""
        stiffness = ELEMENTS[self.element][1]
        kwargs = {"tau": params.tau} if self.element == "vem" else {}
        blocks = []
        for parts, shape in zip(self.parts, self.group_shape):
            K = jax.vmap(lambda p: stiffness(p, 1.0, params.nu, 1.0, self.plane, **kwargs))(parts)
            blocks.append((parts["dof_lengths"][:, :, None] * K)[shape])
        return blocks

    def nodal_loads(self, params: FHEMParams):
        """External nodal forces in units of ``E a``, ``(2 n_nodes,)``: point loads, then the
        body force and the Eshelby forces when the parameters carry them."""
        f = (params.load / (params.E * self.a)).reshape(-1)
        if params.body_force is None and params.eigenstrain is None:
            return f
        body = ELEMENTS[self.element][2]
        eigenstress = None if params.eigenstrain is None else self.eigenstress(params) / params.E
        for parts, dofs, cells, shape in zip(self.parts, self.group_dofs, self.group_cells, self.group_shape):
            lengths = parts["dof_lengths"][shape]  # per DOF, units of a
            if params.body_force is not None:
                T = jax.vmap(lambda p: body(p, params.nu, self.plane))(parts)[shape]
                f = f.at[dofs].add(lengths * (T @ params.body_force) * self.a / params.E)
            if eigenstress is not None:
                t = jnp.einsum("cik,csk->csi", eigenstress[cells], parts["normals"][shape]).reshape(dofs.shape)
                f = f.at[dofs].add(lengths * t)
        return f

    def eigenstress(self, params: FHEMParams):
        """``sigma* = D eps*`` per cell, ``(n_cells, 2, 2)`` (user units)."""
        nu_k = effective_poisson(params.nu, self.plane)
        mu = params.E / (2.0 * (1.0 + params.nu))
        lam = 2.0 * mu * nu_k / (1.0 - 2.0 * nu_k)
        e = params.eigenstrain
        tr = e[:, 0] + e[:, 1]
        sxx, syy, sxy = lam * tr + 2 * mu * e[:, 0], lam * tr + 2 * mu * e[:, 1], 2 * mu * e[:, 2]
        return jnp.stack([jnp.stack([sxx, sxy], -1), jnp.stack([sxy, syy], -1)], -2)

    def spring_blocks(self, params: FHEMParams):
        """``[[S, -S], [-S, S]]`` with ``S = L alpha (n n^T + kt_ratio t t^T)`` (units of ``E``)."""
        n, t = self.spring_frame[:, 0], self.spring_frame[:, 1]
        S = params.alpha * self.spring_length[:, None, None] * (
            n[:, :, None] * n[:, None, :] + params.kt_ratio * t[:, :, None] * t[:, None, :])
        return jnp.block([[S, -S], [-S, S]])

    def cell_stress(self, params: FHEMParams, U):
        """Mean stress of every cell, ``(n_cells, 3)`` as ``(s_xx, s_yy, s_xy)`` (user units).

        By the mean-stress theorem ``sigma = sym(sum_s x_s (x) f_s) / |Omega|``, with the nodal
        forces ``f = L a K u`` of the cell. For VEM cells this is exactly ``D eps(u)`` (the
        stabilisation forces are orthogonal to linear fields); for BEM cells, whose
        tractions are not moment-free, it is the symmetric part.
        """
        n_cells = int(sum(c.shape[0] for c in self.group_cells))
        out = jnp.zeros((n_cells, 3))
        u = (U / self.a).reshape(-1)
        for parts, dofs, cells, shape, block in zip(self.parts, self.group_dofs, self.group_cells, self.group_shape,
                                                    self.cell_blocks(params)):
            f = jnp.einsum("cab,cb->ca", block, u[dofs]).reshape(dofs.shape[0], -1, 2)
            nodes = parts["nodes"][shape]
            x = nodes - nodes.mean(axis=1, keepdims=True)
            m = jnp.einsum("csa,csb->cab", x, f) / parts["area"][shape][:, None, None]
            sigma = 0.5 * (m + jnp.swapaxes(m, 1, 2)) * params.E
            out = out.at[cells].set(jnp.stack([sigma[:, 0, 0], sigma[:, 1, 1], sigma[:, 0, 1]], axis=1))
        if params.eigenstrain is not None:
            s = self.eigenstress(params)
            out = out - jnp.stack([s[:, 0, 0], s[:, 1, 1], s[:, 0, 1]], axis=1)
        return out

    def jumps(self, U):
        """Interface jumps ``(u^+ - u^-) . (n, t)``, shape ``(ni, 2)``."""
        u = U.reshape(-1)[self.spring_dofs]
        return jnp.einsum("cre,ce->cr", self.spring_frame, u[:, 2:] - u[:, :2])


def edge_nodes(edges, n: int = 1) -> np.ndarray:
    """Node indices of the mesh ``edges`` with ``n`` boundary elements per edge, in order."""
    return (np.asarray(edges)[:, None] * n + np.arange(n)).ravel()


def traction_loads(system: FHEMSystem, edges, traction) -> np.ndarray:
    """Nodal forces ``(n_nodes, 2)`` of a uniform ``traction`` ``(2,)`` (force per length, user
    units) on the mesh ``edges`` (e.g. ``mesh.external[mesh.face == "right"]``); add them
    to ``load``."""
    nodes = edge_nodes(edges, system.per_edge)
    out = np.zeros((system.n_nodes, 2))
    out[nodes] = np.asarray(traction, dtype=np.float64) * (np.asarray(system.node_length)[nodes] * system.a)[:, None]
    return out


def _node_positions(mesh: PolygonMesh, cell: int, n: int) -> np.ndarray:
    """Midpoints of the ``n`` boundary elements of every edge of ``cell``, user units."""
    v = mesh.cells[cell] * mesh.a + mesh.centres[cell]
    w = np.roll(v, -1, axis=0)
    frac = (np.arange(n) + 0.5) / n
    return (v[:, None] + frac[None, :, None] * (w - v)[:, None]).reshape(-1, 2)


def fhem_system(mesh: PolygonMesh, element: str = "trefftz", plane: str = "strain", fixed=None, n: int = 1,
                dtype: str = "float64") -> FHEMSystem:
    """Build the FHEM system of ``mesh`` with cells of kind ``element``.

    **Arguments:**

    - `mesh`: from :func:`jaxdem.geometry.honeycomb.honeycomb_rectangle`.
    - `element`: a key of :data:`jaxdem.elements.ELEMENTS`: ``"trefftz"`` (default), ``"vem"``,
      ``"bem"``, ``"bem_equilibrated"``, ``"bem_projected"``.
    - `plane`: ``"strain"`` or ``"stress"``.
    - `fixed`: ``(n_nodes, 2)`` mask of prescribed nodal DOFs (default none).
    - `n`: boundary elements per cell edge; node ``n * edge + k`` is the ``k``-th
      along the edge, counter-clockwise in its cell (:func:`edge_nodes`).
    - `dtype`: ``"float64"`` or ``"float32"`` (symmetric cells only, ``"trefftz"`` and
      ``"vem"``: the non-symmetric KLU solve of BEM cells is float64).
    """
    if dtype not in MAX_ALPHA:
        raise ValueError(f"dtype must be one of {sorted(MAX_ALPHA)}, got {dtype!r}")
    if element not in ELEMENTS:
        raise ValueError(f"unknown element {element!r}; use one of {sorted(ELEMENTS)}")
    if dtype == "float32" and element not in SYMMETRIC:
        raise ValueError(f"{element!r} cells need float64 (their non-symmetric solve has no float32 backend)")
    n_nodes = mesh.edge_cell.size * n
    shapes = {}  # distinct cell shapes, by edge count
    for cell, c in enumerate(mesh.cells):
        shapes.setdefault(len(c), {}).setdefault(tuple(np.round(c, 9).ravel()), []).append(cell)
    parts, group_dofs, group_cells, group_shape = [], [], [], []
    for by_shape in shapes.values():
        cells = [c for members in by_shape.values() for c in members]
        group_shape.append(np.repeat(np.arange(len(by_shape)), [len(m) for m in by_shape.values()]))
        shape_parts = []
        for members in by_shape.values():
            boundary = polygon_boundary(mesh.cells[members[0]], n)
            shape_parts.append(dict(ELEMENTS[element][0](boundary), dof_lengths=np.repeat(boundary.lengths, 2),
                                    nodes=boundary.nodes, area=np.asarray(boundary.area), normals=boundary.normals))
        parts.append({k: jnp.asarray(np.stack([p[k] for p in shape_parts]), dtype=dtype) for k in shape_parts[0]})
        edges = np.stack([np.arange(mesh.cell_first_edge[c], mesh.cell_first_edge[c + 1]) for c in cells])
        nodes = edge_nodes(edges.ravel(), n).reshape(len(cells), -1)
        group_dofs.append(np.stack([2 * nodes, 2 * nodes + 1], axis=-1).reshape(len(cells), -1))
        group_cells.append(np.asarray(cells))
    # the k-th node of an edge faces the (n - 1 - k)-th node of the same edge seen from the other cell
    a_ = edge_nodes(mesh.interfaces[:, 0], n)
    b_ = edge_nodes(mesh.interfaces[:, 1], n).reshape(-1, n)[:, ::-1].ravel()
    spring_dofs = np.stack([2 * a_, 2 * a_ + 1, 2 * b_, 2 * b_ + 1], axis=1)
    normal = np.repeat(mesh.edge_normal[mesh.interfaces[:, 0]], n, axis=0)
    frame = np.stack([normal, np.stack([-normal[:, 1], normal[:, 0]], axis=1)], axis=1)
    node_length = np.repeat(mesh.edge_length / (n * mesh.a), n)
    node_xy = np.concatenate([_node_positions(mesh, c, n) for c in range(mesh.n_cells)])
    fixed = np.zeros((n_nodes, 2), dtype=bool) if fixed is None else np.asarray(fixed, dtype=bool)
    return FHEMSystem(
        parts=tuple(parts), group_dofs=tuple(jnp.asarray(d, dtype=jnp.int32) for d in group_dofs),
        group_cells=tuple(jnp.asarray(c, dtype=jnp.int32) for c in group_cells),
        group_shape=tuple(jnp.asarray(c, dtype=jnp.int32) for c in group_shape),
        spring_dofs=jnp.asarray(spring_dofs, dtype=jnp.int32), spring_frame=jnp.asarray(frame, dtype=dtype),
        spring_length=jnp.asarray(node_length[a_], dtype=dtype), node_length=jnp.asarray(node_length, dtype=dtype),
        node_xy=jnp.asarray(node_xy, dtype=dtype),
        free=jnp.asarray(~fixed.reshape(-1)),
        pattern=build_pattern(list(group_dofs) + [spring_dofs], 2 * n_nodes,
                              rigid_body_modes((node_xy - node_xy.mean(axis=0)) / mesh.a).astype(dtype), 2),
        a=mesh.a, element=element, plane=plane, per_edge=int(n), dtype=dtype,
    )


def fhem_params(system: FHEMSystem, E, nu, alpha=None, kt_ratio=1.0, load=None, prescribed=None, tau=1.0,
                body_force=None, eigenstrain=None):
    """:class:`FHEMParams` in the system's dtype, with defaults (zero loads and
    prescribed values, no body force, no eigenstrain).

    The penalty defaults to ``DEFAULT_ALPHA[dtype]``. Concrete inputs are checked
    (:class:`~jaxdem.errors.InvalidParameterError`): ``E > 0``, ``-1 < nu < 0.5``,
    ``0 < alpha <= MAX_ALPHA[dtype]`` (beyond it round-off swamps the answer),
    ``kt_ratio >= 0`` and finite loads.
    """
    shape = (system.n_nodes, 2)
    alpha = DEFAULT_ALPHA[system.dtype] if alpha is None else alpha
    check_elastic_constants(E, nu)
    if not is_traced(alpha, kt_ratio):
        if not (np.isfinite(alpha) and alpha > 0 and np.isfinite(kt_ratio) and kt_ratio >= 0):
            raise InvalidParameterError(f"penalty alpha must be positive and kt_ratio >= 0, got {alpha}, {kt_ratio}")
        if alpha > MAX_ALPHA[system.dtype]:
            raise InvalidParameterError(
                f"penalty alpha = {alpha:g} is too large for {system.dtype}: round-off would swamp the answer; "
                f"keep it <= {MAX_ALPHA[system.dtype]:g} (default {DEFAULT_ALPHA[system.dtype]:g})")
    dtype = jnp.dtype(system.dtype)

    def arr(v, default_shape):
        if v is None:
            return None
        if not is_traced(v) and not np.all(np.isfinite(np.asarray(v))):
            raise InvalidParameterError("FHEM loads, prescribed values, body force and eigenstrain must be finite")
        return jnp.asarray(v, dtype=dtype).reshape(default_shape)

    def scalar(v):
        return jnp.asarray(v, dtype=dtype)

    return FHEMParams(
        E=scalar(E), nu=scalar(nu), alpha=scalar(alpha), kt_ratio=scalar(kt_ratio),
        load=jnp.zeros(shape, dtype) if load is None else arr(load, shape),
        prescribed=jnp.zeros(shape, dtype) if prescribed is None else arr(prescribed, shape), tau=scalar(tau),
        body_force=arr(body_force, (2,)), eigenstrain=arr(eigenstrain, (system.n_cells, 3)),
    )
