"""ParaView output: VTK unstructured grids (``.vtu``, written by ``meshio``) and ``.pvd`` series.

- :func:`spfc_grid`: the disks as points (a ``vertex`` cell each) with point data
  ``radius``, ``displacement`` ``(u_x, u_y, 0)`` and ``rotation``, and the disk-disk
  contacts as ``line`` cells with cell data ``N``, ``Q`` (tension positive) and
  ``intact`` (1 bonded, 0 broken; padding slots and wall contacts are left out; bonds
  with width: one line per joint, its moment ``M`` and bonded share ``intact``). In
  ParaView show the points as spheres scaled by ``radius`` (Point Gaussian), the lines
  coloured by ``N`` (force chains) or ``intact`` (crack map).
- :func:`fhem_grid`: every FHEM cell as a ``polygon`` with its own corner points (the
  hexagons are free: corners are not shared), point data ``displacement`` (from the
  nodes beside each corner) and cell data ``stress`` ``(s_xx, s_yy, s_xy)``.
- :func:`write_series`: one ``.vtu`` per increment and the ``.pvd`` collection that
  ParaView opens as a time series (the increment index, or given times, as time).
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np


def _meshio():
    import meshio

    return meshio


def _xyz(xy):
    xy = np.asarray(xy, dtype=np.float64)
    return np.column_stack([xy, np.zeros(len(xy))])


def spfc_grid(topology, displacement, force=None, intact=None, joints=None):
    """A ``meshio.Mesh`` of an SPFC state (module docstring): ``topology`` from
    ``detect_contacts``, ``displacement`` ``(n_bodies, dpb)``, ``force`` ``(nc, 2)``,
    ``intact`` ``(nc,)`` (default: every bond intact). With ``joints`` (bonds with width,
    :func:`~jaxdem.geometry.flat_joints`; ``topology`` its element topology) there is one
    line per joint: ``N``, ``Q`` summed over its elements, its moment ``M`` on disk ``i``
    and ``intact`` the bonded share of its width (partly cracked joints between 0 and 1)."""
    meshio = _meshio()
    F = np.zeros((topology.n_contacts, 2)) if force is None else np.asarray(force, dtype=np.float64)
    bonded = np.ones(topology.n_contacts) if intact is None else np.asarray(intact, dtype=np.float64)
    moment = None
    if joints is not None:
        first = joints.first
        F, moment, bonded = joints.per_joint(F), joints.moment(F), joints.intact_fraction(bonded)
        i, j, mask = (np.asarray(a)[first] for a in (topology.i, topology.j, topology.mask))
    else:
        i, j, mask = topology.i, topology.j, np.asarray(topology.mask)
    nd = topology.n_disks
    U = np.asarray(displacement, dtype=np.float64)[:nd]
    keep = mask & (np.asarray(j) < nd)
    lines = np.stack([i[keep], j[keep]], axis=1)
    vertex_zeros = np.zeros(nd)
    cell_data = {"N": [vertex_zeros, F[keep, 0]], "Q": [vertex_zeros, F[keep, 1]],
                 "intact": [np.ones(nd), bonded[keep]]}
    if moment is not None:
        cell_data["M"] = [vertex_zeros, moment[keep]]
    return meshio.Mesh(
        _xyz(topology.centre[:nd]),
        [("vertex", np.arange(nd)[:, None]), ("line", lines)],
        point_data={"radius": np.asarray(topology.radius, dtype=np.float64),
                    "displacement": _xyz(U[:, :2]),
                    "rotation": U[:, 2] if U.shape[1] == 3 else vertex_zeros},
        cell_data=cell_data,
    )


def fhem_grid(mesh, U, stress, cell_data=None):
    """A ``meshio.Mesh`` of an FHEM state: ``mesh`` a ``PolygonMesh``, ``U`` the nodal
    displacements ``(nodes, 2)``, ``stress`` ``(n_cells, 3)``, more per-cell arrays in
    ``cell_data`` (e.g. ``damage``). Cells with the same number of corners share a
    ``polygon`` block (meshio's blocks are rectangular)."""
    meshio = _meshio()
    corners, moves = mesh.vertices(), mesh.vertex_displacements(U)
    fields = {"stress": np.asarray(stress, dtype=np.float64)}
    fields.update({k: np.asarray(v, dtype=np.float64) for k, v in (cell_data or {}).items()})
    points, displacement, blocks, cells = [], [], {}, {}
    offset = 0
    for c, (x, u) in enumerate(zip(corners, moves)):
        k = len(x)
        points.append(x)
        displacement.append(u)
        blocks.setdefault(k, []).append(np.arange(offset, offset + k))
        cells.setdefault(k, []).append(c)
        offset += k
    sizes = sorted(blocks)
    return meshio.Mesh(
        _xyz(np.concatenate(points)),
        [("polygon", np.array(blocks[k])) for k in sizes],
        point_data={"displacement": _xyz(np.concatenate(displacement))},
        cell_data={name: [v[cells[k]] for k in sizes] for name, v in fields.items()},
    )


def write_series(grids, out, name: str = "state", times=None) -> Path:
    """Write every ``meshio.Mesh`` of ``grids`` to ``out/name_0000.vtu``... and the
    ``out/name.pvd`` collection that indexes them (``times`` default: 0, 1, ...); returns
    the ``.pvd`` path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    grids = list(grids)
    times = range(len(grids)) if times is None else times
    entries = []
    for k, (grid, t) in enumerate(zip(grids, times)):
        file = f"{name}_{k:04d}.vtu"
        grid.write(out / file, file_format="vtu")
        entries.append(f'    <DataSet timestep={quoteattr(repr(float(t)))} part="0" file={quoteattr(file)}/>')
    pvd = out / f"{name}.pvd"
    pvd.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
                   + "\n".join(entries) + "\n  </Collection>\n</VTKFile>\n")
    return pvd


def spfc_series(topology, result, out, name: str = "spfc") -> Path:
    """:func:`write_series` of an SPFC incremental run (``IncrementalResult``): one grid
    per increment with its displacements, contact forces and intact fractions."""
    U, F, intact = (np.asarray(a) for a in (result.U, result.force, result.intact))
    return write_series((spfc_grid(topology, U[k], F[k], intact[k]) for k in range(U.shape[0])), out, name)
