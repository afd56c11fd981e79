"""Matplotlib figures of SPFC and FHEM results (host side, non-interactive backend).

Each function takes a scene (:mod:`jaxdem.scene`) or its parts and plain arrays,
writes one PNG and returns its path; ``jaxdem plot`` and ``jaxdem run`` call them
on the saved results, and they work the same from Python.

- :func:`force_chain` (SPFC): a segment on every contact, width ``~ |N|``,
  compression blue, tension red (tension positive).
- :func:`crack_map` (both): broken bonds (intact fraction below 1/2) in red over
  the intact ones; FHEM: the broken interfaces as red edges over the cells.
- :func:`displacement_field` (both): ``|u|`` of every disk / cell, on the
  (magnified) deformed shape.
- :func:`stress_field` (both): a stress component, FHEM per cell (eq. 7 on the
  cell), SPFC per disk by the Love-Weber average (:func:`disk_stress`).
- :func:`load_displacement`: load-displacement curves of incremental runs.
- :func:`pareto`: error against run time, one marker per method, the Pareto front.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection, PolyCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

STRESS_NAMES = ("stress xx", "stress yy", "stress xy")
BLUE, RED, ORANGE = (0.1, 0.3, 0.8, 1.0), (0.85, 0.1, 0.1, 1.0), (0.95, 0.55, 0.1, 1.0)


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def _figure(width, height):
    fig, ax = plt.subplots(figsize=(7, 7 * max(0.3, min(2.0, height / max(width, 1e-300)))))
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    return fig, ax


def _spfc_axes(scene):
    xmin, ymin, xmax, ymax = scene.packing.bounds()
    fig, ax = _figure(xmax - xmin, ymax - ymin)
    for wall in scene.walls:
        p, m = np.asarray(wall.point), np.asarray(wall.normal)
        t = np.array([-m[1], m[0]])
        span = 0.5 * abs(np.ptp(scene.packing.x, axis=0) @ t) + 3 * scene.packing.r.max()
        ax.plot(*np.stack([p - span * t, p + span * t]).T, color="k", linewidth=2)
    return fig, ax


def _disks(ax, packing, values=None, cmap="viridis", label=None):
    patches = PatchCollection([Circle(c, r) for c, r in zip(packing.x, packing.r)], linewidth=0.3,
                              edgecolor="0.6", facecolor="0.93" if values is None else None, cmap=cmap)
    if values is not None:
        patches.set_array(np.asarray(values))
        ax.figure.colorbar(patches, ax=ax, label=label, shrink=0.8)
    ax.add_collection(patches)


def _segments(scene, keep):
    """Centre-to-centre (or centre-to-contact-point for walls) segments of the contacts ``keep``."""
    topo, x = scene.topology, scene.packing.x
    i, j = topo.i[keep], topo.j[keep]
    end = np.where((j < topo.n_disks)[:, None], x[i] + topo.branch[keep], topo.point[keep])
    return np.stack([x[i], end], axis=1)


def force_chain(scene, force, path, title=None, max_width: float = 4.0) -> Path:
    """Force chains of the SPFC contact ``force`` ``(nc, 2)`` (``(N, Q)``) on ``scene``."""
    active = scene.topology.mask
    N = np.asarray(force)[active, 0]
    scale = max(np.abs(N).max(initial=0.0), 1e-300)
    fig, ax = _spfc_axes(scene)
    _disks(ax, scene.packing)
    ax.add_collection(LineCollection(_segments(scene, active), linewidths=max_width * np.abs(N) / scale,
                                     colors=np.where(N[:, None] < 0, [BLUE], [RED])))
    ax.autoscale_view()
    ax.set_title(title or f"{scene.title}\nforce chains: width ~ |N|, blue compression, red tension", fontsize=10)
    return _save(fig, path)


def crack_map(scene, intact, path, title=None, U=None) -> Path:
    """Broken bonds (``intact < 1/2``) in red over the intact ones in grey; FHEM scenes
    draw the broken interfaces over the cells (deformed by ``U`` when given)."""
    broken = np.asarray(intact) < 0.5
    if scene.model == "fhem":
        mesh = scene.mesh
        fig, ax = _figure(mesh.width, mesh.height)
        ax.add_collection(PolyCollection(mesh.vertices(), facecolors="0.93", edgecolors="0.7", linewidths=0.3))
        per_edge = scene.system.per_edge
        edges = mesh.interfaces[:, 0]
        cut = broken.reshape(len(edges), per_edge).any(axis=1)
        ax.add_collection(LineCollection(_edge_segments(mesh, edges[cut]), colors=[RED], linewidths=2.0))
        count = f"{int(cut.sum())} of {len(edges)} interfaces broken"
    else:
        topo = scene.topology
        keep = topo.mask & (topo.j < topo.n_disks)
        fig, ax = _spfc_axes(scene)
        _disks(ax, scene.packing)
        if scene.joints is not None:  # bonds with width: a joint's colour is its broken share
            first = scene.joints.first
            lost = 1.0 - scene.joints.intact_fraction(np.asarray(intact) >= 0.5)
            part = keep[first] & (lost > 1e-9) & (lost < 1.0 - 1e-9)
            whole = keep[first] & (lost >= 1.0 - 1e-9)
            for joints, colour, width in ((keep[first] & (lost <= 1e-9), "0.6", 0.4), (part, ORANGE, 1.2),
                                          (whole, RED, 2.0)):
                slots = np.zeros(len(keep), dtype=bool)
                slots[first[joints]] = True  # one element slot draws its joint
                ax.add_collection(LineCollection(_segments(scene, slots), colors=[colour], linewidths=width))
            count = (f"{int(whole.sum())} of {int(keep[first].sum())} joints broken (red), "
                     f"{int(part.sum())} partly (orange)")
        else:
            ax.add_collection(LineCollection(_segments(scene, keep & ~broken), colors="0.6", linewidths=0.4))
            ax.add_collection(LineCollection(_segments(scene, keep & broken), colors=[RED], linewidths=2.0))
            count = f"{int((keep & broken).sum())} of {int(keep.sum())} bonds broken (red)"
    ax.autoscale_view()
    ax.set_title(title or f"{scene.title}\ncrack map: {count}", fontsize=10)
    return _save(fig, path)


def _edge_segments(mesh, edges):
    """End points ``(k, 2, 2)`` of mesh ``edges`` (from their cells' vertices)."""
    out = []
    for e in edges:
        c = mesh.edge_cell[e]
        v = mesh.cells[c] * mesh.a + mesh.centres[c]
        k = e - mesh.cell_first_edge[c]
        out.append([v[k], v[(k + 1) % len(v)]])
    return np.asarray(out).reshape(-1, 2, 2)


def _magnify(size, U):
    return 0.1 * size / max(np.abs(np.asarray(U)[:, :2]).max(initial=0.0), 1e-300)


def _deformed_cells(mesh, moves, magnify, values, label):
    """Figure and axes with the FHEM cells' vertices moved by ``magnify * moves`` (from
    ``mesh.vertex_displacements``), coloured by one of ``values`` per cell."""
    fig, ax = _figure(mesh.width, mesh.height)
    cells = PolyCollection([x + magnify * m for x, m in zip(mesh.vertices(), moves)], array=np.asarray(values),
                           cmap="viridis", edgecolors="k", linewidths=0.3)
    ax.add_collection(cells)
    fig.colorbar(cells, ax=ax, label=label, shrink=0.8)
    return fig, ax


def displacement_field(scene, U, path, magnify: float | None = None, title=None) -> Path:
    """``|u|`` per disk (SPFC, at the displaced centres) or per cell corner mean (FHEM,
    deformed mesh); ``magnify`` defaults to 10 % of the body size over the largest ``|u|``."""
    U = np.asarray(U)
    if scene.model == "fhem":
        mesh = scene.mesh
        magnify = _magnify(max(mesh.width, mesh.height), U) if magnify is None else magnify
        moves = mesh.vertex_displacements(U)
        fig, ax = _deformed_cells(mesh, moves, magnify, [np.linalg.norm(m, axis=1).mean() for m in moves], "|u|")
    else:
        n = scene.packing.n
        xmin, ymin, xmax, ymax = scene.packing.bounds()
        magnify = _magnify(max(xmax - xmin, ymax - ymin), U[:n]) if magnify is None else magnify
        moved = scene.packing.x + magnify * U[:n, :2]
        fig, ax = _spfc_axes(scene)
        _disks(ax, type(scene.packing)(moved, scene.packing.r), np.linalg.norm(U[:n, :2], axis=1), label="|u|")
    ax.autoscale_view()
    ax.set_title(title or f"{scene.title}\ndisplacement magnitude (shape x {magnify:.3g})", fontsize=10)
    return _save(fig, path)


def disk_stress(topology, force) -> np.ndarray:
    """Love-Weber average stress ``(n_disks, 3)`` ``(s_xx, s_yy, s_xy)`` of every disk,
    ``sigma = (1 / (pi r^2)) sym sum_c (x_c - x_i) (x) f_c`` over its contacts, with
    ``f = N n + Q t`` the contact force on disk ``i`` (tension positive; per unit
    thickness). Summed over the disks, ``area * sigma`` equals the boundary forces'
    ``sum x (x) f`` in equilibrium (tested)."""
    F = np.asarray(force, dtype=np.float64)
    active = np.asarray(topology.mask)
    n = topology.normal
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    f = (F[:, :1] * n + F[:, 1:] * t) * active[:, None]
    nd = topology.n_disks
    moment = np.zeros((nd, 2, 2))
    x = topology.centre
    np.add.at(moment, topology.i, np.einsum("ca,cb->cab", topology.point - x[topology.i], f))
    disk = topology.j < nd
    j = topology.j[disk]
    xj = x[topology.i[disk]] + topology.branch[disk]
    np.add.at(moment, j, np.einsum("ca,cb->cab", topology.point[disk] - xj, -f[disk]))
    sym = 0.5 * (moment + moment.transpose(0, 2, 1)) / (np.pi * topology.radius**2)[:, None, None]
    return np.stack([sym[:, 0, 0], sym[:, 1, 1], sym[:, 0, 1]], axis=1)


def stress_field(scene, U, stress, path, component: int = 1, title=None) -> Path:
    """Stress component ``component`` (0, 1, 2 = xx, yy, xy) of ``stress`` ``(n, 3)``: per
    FHEM cell on the deformed mesh (:func:`fhem_deformed`), or per SPFC disk
    (e.g. :func:`disk_stress`)."""
    if scene.model == "fhem":
        return fhem_deformed(scene.mesh, U, stress, path, component)
    fig, ax = _spfc_axes(scene)
    values = np.asarray(stress)[:, component]
    limit = max(np.abs(values).max(initial=0.0), 1e-300)
    _disks(ax, scene.packing, values, cmap="coolwarm", label=STRESS_NAMES[component])
    ax.collections[-1].set_clim(-limit, limit)
    ax.autoscale_view()
    ax.set_title(title or f"{scene.title}\n{STRESS_NAMES[component]} per disk (Love-Weber, tension positive)",
                 fontsize=10)
    return _save(fig, path)


def fhem_deformed(mesh, U, stress, path, component: int = 0, magnify: float | None = None) -> Path:
    """Write a PNG of the FHEM ``mesh`` deformed by the nodal ``U`` ``(nodes, 2)`` and coloured
    by ``stress[:, component]`` (``0, 1, 2`` = ``s_xx, s_yy, s_xy``; one value per cell).

    Cell vertices move with the mean of the two boundary nodes beside them. ``magnify``
    defaults to 10 % of the mesh size over the largest displacement.
    """
    U = np.asarray(U)
    magnify = _magnify(max(mesh.width, mesh.height), U) if magnify is None else magnify
    fig, ax = _deformed_cells(mesh, mesh.vertex_displacements(U), magnify, np.asarray(stress)[:, component],
                              STRESS_NAMES[component])
    ax.autoscale_view()
    ax.set_title(f"FHEM deformed mesh (displacements x {magnify:.3g})", fontsize=10)
    return _save(fig, path)


def load_displacement(curves: dict, path, xlabel="displacement", ylabel="load", title=None, converged=None) -> Path:
    """One line per ``label: (displacement, load)`` of ``curves``, converged increments
    only (``converged[label]``, default all); where a run lost equilibrium, a cross marks
    its last converged state."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, (d, f) in curves.items():
        d, f = np.asarray(d), np.asarray(f)
        ok = np.ones(len(d), bool) if converged is None else np.asarray(converged.get(label, np.ones(len(d), bool)))
        line, = ax.plot(d[ok], f[ok], "-o", markersize=2.5, label=label)
        if not ok.all() and ok.any():
            last = np.flatnonzero(ok)[-1]
            ax.plot(d[last], f[last], "x", markersize=9, color=line.get_color(),
                    label=f"{label}: equilibrium lost after increment {last + 1}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or "load-displacement", fontsize=10)
    return _save(fig, path)


def pareto_front(time, error) -> np.ndarray:
    """Indices of the points that no other point beats in both run time and error, by time."""
    time, error = np.asarray(time, float), np.asarray(error, float)
    order = np.lexsort((error, time))
    front, best = [], np.inf
    for k in order:
        if error[k] < best:
            front.append(k)
            best = error[k]
    return np.asarray(front, dtype=int)


def pareto(rows, path, title=None) -> Path:
    """Error against run time (log-log) of ``rows``: dicts with ``method``, ``time`` (s),
    ``error`` and an optional ``label``; one marker style per method, the front as a line."""
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    methods = list(dict.fromkeys(r["method"] for r in rows))
    for method in methods:
        pts = [r for r in rows if r["method"] == method]
        ax.loglog([r["time"] for r in pts], [r["error"] for r in pts], "o-", label=method, markersize=4)
        for r in pts:
            if r.get("label"):
                ax.annotate(str(r["label"]), (r["time"], r["error"]), fontsize=6, xytext=(2, 2),
                            textcoords="offset points")
    front = pareto_front([r["time"] for r in rows], [r["error"] for r in rows])
    ax.loglog([rows[k]["time"] for k in front], [rows[k]["error"] for k in front], "k--", linewidth=0.8,
              label="Pareto front")
    ax.set_xlabel("run time (s, compiled)")
    ax.set_ylabel("error")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title or "error against run time", fontsize=10)
    return _save(fig, path)
