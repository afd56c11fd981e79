"""Writing SPFC results: ``disks.csv``, ``contacts.csv``, ``walls.csv`` and a summary.

- ``disks.csv``: ``id, x, y, r, ux, uy, phi`` (``phi = 0`` when rotations are off).
- ``contacts.csv``: ``i, j, N, Q`` with tension positive; ``j >= n_disks`` is a wall.
- ``walls.csv``: ``name, ux, uy, phi, Rx, Ry, M``: wall motion and the reaction
  that its support applies to it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _with_phi(per_body) -> np.ndarray:
    """``(n_bodies, 3)`` view of a per-body array, with a zero ``phi`` column when rotations are off."""
    A = np.asarray(per_body)
    return A if A.shape[1] == 3 else np.column_stack([A, np.zeros(A.shape[0])])


def write_results(scene, solution, out: str | Path) -> list[Path]:
    """Write the CSV files above into ``out``; returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    topo, n = scene.topology, scene.packing.n
    U, R = _with_phi(solution.displacement), _with_phi(solution.reaction)
    disks = np.column_stack([np.arange(n), scene.packing.x, scene.packing.r, U[:n]])
    paths = [out / "disks.csv", out / "contacts.csv", out / "walls.csv"]
    np.savetxt(paths[0], disks, delimiter=",", header="id,x,y,r,ux,uy,phi", comments="",
               fmt=["%d"] + ["%.17g"] * 6)
    active = topo.mask
    F = np.asarray(solution.contact_force)[active]
    contacts = np.column_stack([topo.i[active], topo.j[active], F])
    np.savetxt(paths[1], contacts, delimiter=",", header="i,j,N,Q", comments="", fmt=["%d", "%d", "%.17g", "%.17g"])
    with paths[2].open("w") as fh:
        fh.write("name,ux,uy,phi,Rx,Ry,M\n")
        for w, wall in enumerate(scene.walls):
            row = np.concatenate([U[n + w], R[n + w]])
            fh.write(wall.name + "," + ",".join(f"{v:.17g}" for v in row) + "\n")
    return paths


def summary_table(scene, solution, timings: dict[str, float] | None = None) -> str:
    """A plain-text summary: sizes, residual, forces and wall reactions."""
    topo, system = scene.topology, scene.system
    F = np.asarray(solution.contact_force)[topo.mask]
    U = _with_phi(solution.displacement)
    rows = [
        ("disks", f"{scene.packing.n}"),
        ("walls", f"{len(scene.walls)}"),
        ("contacts", f"{topo.n_active} ({int((topo.j[topo.mask] >= topo.n_disks).sum())} with walls)"),
        ("DOF", f"{system.n_dof} ({system.dpb} per body)"),
        ("mean coordination (disks)", f"{topo.coordination()[: topo.n_disks].mean():.3f}"),
        ("equilibrium residual", f"{float(solution.residual):.3e}"),
        ("max |u| (disks)", f"{np.abs(U[: scene.packing.n, :2]).max():.6e}"),
        ("N min / max", f"{F[:, 0].min():.6e} / {F[:, 0].max():.6e}"),
        ("|Q| max", f"{np.abs(F[:, 1]).max():.6e}"),
    ]
    R = np.asarray(solution.reaction)
    applied = np.asarray(scene.system.external_forces(scene.params))[:, :2].sum(axis=0)
    rows.append(("sum of loads + weight", f"({applied[0]:.6e}, {applied[1]:.6e})"))
    rows.append(("force balance |loads + reactions|", f"{np.linalg.norm(applied + R[:, :2].sum(axis=0)):.3e}"))
    for w, wall in enumerate(scene.walls):
        rx, ry = R[topo.n_disks + w, :2]
        rows.append((f"reaction on wall {wall.name!r}", f"({rx:.6e}, {ry:.6e})"))
    for name, seconds in (timings or {}).items():
        rows.append((name, f"{seconds:.3f} s"))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k.ljust(width)}  {v}" for k, v in rows)
