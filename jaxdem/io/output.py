"""Writing results: CSV tables and the summary rows of ``jaxdem run``.

SPFC (:func:`write_results`):

- ``disks.csv``: ``id, x, y, r, ux, uy, phi`` (``phi = 0`` when rotations are off).
- ``contacts.csv``: ``i, j, N, Q`` with tension positive; ``j >= n_disks`` is a wall.
- ``walls.csv``: ``name, ux, uy, phi, Rx, Ry, M``: wall motion and the reaction
  that its support applies to it.

FHEM (:func:`write_fhem_results`):

- ``nodes.csv``: ``node, cell, x, y, ux, uy, Rx, Ry`` (one node per boundary element).
- ``cells.csv``: ``cell, cx, cy, sxx, syy, sxy`` (mean stress of the cell).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _with_phi(per_body) -> np.ndarray:
    """``(n_bodies, 3)`` view of a per-body array, with a zero ``phi`` column when rotations are off."""
    A = np.asarray(per_body)
    return A if A.shape[1] == 3 else np.column_stack([A, np.zeros(A.shape[0])])


def write_results(scene, U, force, reaction, out: str | Path) -> list[Path]:
    """Write the SPFC CSV files above into ``out``; returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    topo, n = scene.topology, scene.packing.n
    U, R = _with_phi(U), _with_phi(reaction)
    disks = np.column_stack([np.arange(n), scene.packing.x, scene.packing.r, U[:n]])
    paths = [out / "disks.csv", out / "contacts.csv", out / "walls.csv"]
    np.savetxt(paths[0], disks, delimiter=",", header="id,x,y,r,ux,uy,phi", comments="",
               fmt=["%d"] + ["%.17g"] * 6)
    active = topo.mask
    contacts = np.column_stack([topo.i[active], topo.j[active], np.asarray(force)[active]])
    np.savetxt(paths[1], contacts, delimiter=",", header="i,j,N,Q", comments="", fmt=["%d", "%d", "%.17g", "%.17g"])
    with paths[2].open("w") as fh:
        fh.write("name,ux,uy,phi,Rx,Ry,M\n")
        for w, wall in enumerate(scene.walls):
            row = np.concatenate([U[n + w], R[n + w]])
            fh.write(wall.name + "," + ",".join(f"{v:.17g}" for v in row) + "\n")
    return paths


def write_fhem_results(scene, U, reaction, stress, out: str | Path) -> list[Path]:
    """Write the FHEM CSV files above into ``out``; returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    system, mesh = scene.system, scene.mesh
    nodes = np.arange(system.n_nodes)
    cell = np.repeat(mesh.edge_cell, system.per_edge)
    table = np.column_stack([nodes, cell, np.asarray(system.node_xy), np.asarray(U), np.asarray(reaction)])
    paths = [out / "nodes.csv", out / "cells.csv"]
    np.savetxt(paths[0], table, delimiter=",", header="node,cell,x,y,ux,uy,Rx,Ry", comments="",
               fmt=["%d", "%d"] + ["%.17g"] * 6)
    cells = np.column_stack([np.arange(mesh.n_cells), mesh.centres, np.asarray(stress)])
    np.savetxt(paths[1], cells, delimiter=",", header="cell,cx,cy,sxx,syy,sxy", comments="",
               fmt=["%d"] + ["%.17g"] * 5)
    return paths


def summary_rows(scene, results: dict) -> list[tuple[str, str]]:
    """``(name, value)`` rows of a run: sizes, residual, forces and reactions (linear), or
    convergence, peak load and broken bonds (incremental)."""
    rows = _spfc_rows(scene) if scene.model == "spfc" else _fhem_rows(scene)
    if results["U"].ndim == 3:
        return rows + _incremental_rows(results)
    U, R = np.asarray(results["U"]), np.asarray(results["reaction"])
    rows.append(("equilibrium residual", f"{float(results['residual']):.3e}"))
    if scene.model == "spfc":
        topo = scene.topology
        F = np.asarray(results["force"])[topo.mask]
        applied = np.asarray(scene.system.external_forces(scene.params))[:, :2].sum(axis=0)
        rows += [("max |u| (disks)", f"{np.abs(U[: scene.packing.n, :2]).max():.6e}"),
                 ("N min / max", f"{F[:, 0].min():.6e} / {F[:, 0].max():.6e}"),
                 ("|Q| max", f"{np.abs(F[:, 1]).max():.6e}"),
                 ("sum of loads + weight", f"({applied[0]:.6e}, {applied[1]:.6e})"),
                 ("force balance |loads + reactions|", f"{np.linalg.norm(applied + R[:, :2].sum(axis=0)):.3e}")]
        for w, wall in enumerate(scene.walls):
            rx, ry = R[topo.n_disks + w, :2]
            rows.append((f"reaction on wall {wall.name!r}", f"({rx:.6e}, {ry:.6e})"))
    else:
        rows += [("max |u|", f"{np.abs(U).max():.6e}"),
                 ("sum of reactions", f"({R[:, 0].sum():.6e}, {R[:, 1].sum():.6e})")]
    return rows


def _spfc_rows(scene):
    topo, system = scene.topology, scene.system
    return [("model", "SPFC"), ("disks", f"{scene.packing.n}"), ("walls", f"{len(scene.walls)}"),
            ("contacts", f"{topo.n_active} ({int((topo.j[topo.mask] >= topo.n_disks).sum())} with walls)"),
            ("DOF", f"{system.n_dof} ({system.dpb} per body)"),
            ("mean coordination (disks)", f"{topo.coordination()[: topo.n_disks].mean():.3f}")]


def _fhem_rows(scene):
    system, mesh = scene.system, scene.mesh
    return [("model", f"FHEM ({system.element} cells, plane {system.plane}, {system.per_edge} per edge)"),
            ("cells", f"{mesh.n_cells}"), ("interfaces", f"{len(mesh.interfaces)}"),
            ("DOF", f"{2 * system.n_nodes} ({int((~np.asarray(system.free)).sum())} prescribed)")]


def _incremental_rows(results):
    ok = np.asarray(results["converged"])
    bad = np.flatnonzero(~ok)
    if not bad.size:
        end = "all increments converged"
    elif int(np.asarray(results["iterations"])[bad[0]]) == 0:  # not attempted: the stop rule fired
        end = f"stopped after increment {int(bad[0])} (the load dropped past its peak)"
    else:
        end = f"equilibrium lost at increment {int(bad[0]) + 1}"
    load = np.asarray(results["curve_load"])
    broken = (np.asarray(results["intact"]) < 0.5).sum(axis=1)
    k = int(np.argmax(np.where(ok, np.abs(load), -np.inf))) if ok.any() else 0
    return [("increments", f"{ok.size} ({int(ok.sum())} converged)"),
            ("end of the run", end),
            ("peak load (increment)", f"{load[k]:.6e} ({k + 1})"),
            ("broken bonds at the end", f"{int(broken[-1])}"),
            ("iterations (total / max per increment)",
             f"{int(np.sum(results['iterations']))} / {int(np.max(results['iterations']))}"),
            ("largest residual (converged)", f"{np.max(np.asarray(results['residual'])[ok], initial=0.0):.3e}")]
