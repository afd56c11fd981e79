"""Host-side checks that turn bad SPFC and FHEM input into named errors before a solve.

- :func:`check_params`: stiffnesses finite and non-negative, loads, prescribed
  values, eigenforces and gravity finite (:class:`InvalidParameterError`).
- :func:`check_supports`: zero-energy modes that the supports leave free
  (:class:`RigidBodyModeError`, naming the bodies):

  1. *local mechanisms*: a body whose own stiffness block (neighbours held) is
     singular on its free DOFs, e.g. a rotating disk with a single contact or any
     rotating disk when ``k_t = 0``;
  2. *rigid modes of a cluster*: the bodies that are not fully prescribed are
     split into clusters connected by springs; for each cluster, every
     combination of its rigid translations and rotation that costs no energy
     (the null space of their 3x3 energy matrix) is tested against its
     prescribed DOFs.

- :func:`check_fhem_supports`: the same cluster test for FHEM cells joined by
  interface springs (every elastic cell has exactly the three rigid modes).

All are sufficient conditions for a singular stiffness; whatever they miss is
caught after the solve by the residual check of :func:`jaxdem.solve.solve`.
Run on concrete arrays only (they are not traced).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from jaxdem.errors import FloatingBodyError, InvalidParameterError, RigidBodyModeError
from jaxdem.geometry.rigid import rigid_body_modes

ZERO_ENERGY = 1e-12  # relative energy below which a mode counts as free


def _listing(idx, limit=20) -> str:
    idx = np.asarray(idx).tolist()
    return f"{idx[:limit]}{' ...' if len(idx) > limit else ''}"


def check_params(system, params) -> None:
    """Raise :class:`InvalidParameterError` for negative or non-finite inputs."""
    mask = np.asarray(system.mask) > 0
    for name in ("kn", "kt"):
        k = np.asarray(getattr(params, name))
        bad = np.flatnonzero(mask & ~(np.isfinite(k) & (k >= 0)))
        if bad.size:
            raise InvalidParameterError(
                f"stiffness {name} must be finite and non-negative; contacts {_listing(bad)} "
                f"have {k[bad[:5]].tolist()}"
            )
    if not (np.asarray(params.kn)[mask] > 0).any():
        raise InvalidParameterError("every normal stiffness kn is zero: nothing holds the assembly")
    for name in ("load", "prescribed", "eigen", "body_force"):
        value = getattr(params, name)
        if value is not None and not np.isfinite(np.asarray(value)).all():
            raise InvalidParameterError(f"{name} contains NaN or infinite values")


def _body_labels(system, bodies) -> str:
    names = [f"disk {b}" if b < system.n_disks else f"wall {b - system.n_disks}" for b in bodies[:20]]
    return ", ".join(names) + (" ..." if len(bodies) > 20 else "")


def check_supports(system, params) -> None:
    """Raise :class:`RigidBodyModeError` for unconstrained modes (module docstring)."""
    dpb, nb = system.dpb, system.n_bodies
    b = np.asarray(system.b)
    dofs = np.asarray(system.dofs)
    k = np.stack([np.asarray(params.kn), np.asarray(params.kt)], axis=1) * np.asarray(system.mask)[:, None]
    free = np.asarray(system.free).reshape(nb, dpb)
    i, j = np.asarray(system.i), np.asarray(system.j)

    # 1. local mechanisms: per-body stiffness block on its free DOFs
    blocks = np.einsum("cra,cr,crb->cab", b, k, b)
    own = np.zeros((nb, dpb, dpb))
    np.add.at(own, i, blocks[:, :dpb, :dpb])
    np.add.at(own, j, blocks[:, dpb:, dpb:])
    # held DOFs get the body's own largest diagonal, so only free directions can vanish
    body_scale = np.abs(own).max(axis=(1, 2))
    held = np.einsum("ba,ac->bac", ~free, np.eye(dpb)) * body_scale[:, None, None]
    free_only = own * free[:, :, None] * free[:, None, :] + held
    lowest = np.linalg.eigvalsh(free_only)[:, 0]
    bad = np.flatnonzero(free.any(axis=1) & (lowest <= 1e-10 * body_scale)).tolist()
    if bad:
        raise RigidBodyModeError(
            f"{len(bad)} bodies can move without straining any spring while their neighbours are "
            f"held (a single contact, or rotation with k_t = 0; switch rotations off or add "
            f"supports): {_body_labels(system, bad)}"
        )

    # 2. rigid modes of clusters of not-fully-prescribed bodies
    moving = free.any(axis=1)
    stiff = (k.sum(axis=1) > 0) & moving[i] & moving[j]
    graph = coo_matrix((np.ones(stiff.sum()), (i[stiff], j[stiff])), shape=(nb, nb))
    _, label = connected_components(graph, directed=False)
    centre = np.asarray(system.centre) / system.length
    for cluster in np.unique(label[moving]):
        members = np.flatnonzero((label == cluster) & moving)
        names, modes = _rigid_modes(centre, members, dpb)  # (3, n_dof) unit rigid motions
        inside = np.zeros(nb, dtype=bool)
        inside[members] = True
        touching = inside[i] | inside[j]
        # energy Gram matrix of the rigid motions: its null space holds every free
        # combination (e.g. a rotation about the single contact that holds a cluster)
        jumps = np.einsum("cra,mca->mcr", b[touching], modes[:, dofs[touching]])
        gram = np.einsum("mcr,cr,ncr->mn", jumps, k[touching], jumps)
        value, vector = np.linalg.eigh(gram)
        null = vector[:, value <= ZERO_ENERGY * max(k[touching].sum(), 1e-300)]
        if not null.shape[1]:
            continue
        held = ~free.reshape(-1)
        restraint = (modes.T @ null)[held]
        rank = np.linalg.matrix_rank(restraint, tol=1e-10) if restraint.size else 0
        if rank < null.shape[1]:
            described = ", ".join(names[q] if np.isclose(np.abs(null[:, c]).max(), 1.0) else "a combination"
                                  for c, q in enumerate(np.abs(null).argmax(axis=0)))
            raise RigidBodyModeError(
                f"a cluster of {members.size} bodies has {null.shape[1] - rank} unconstrained rigid-body "
                f"mode(s) among [{described}]: prescribe more DOFs or add walls. Bodies: "
                f"{_body_labels(system, members)}"
            )

def _rigid_modes(centre, members, dpb):
    """Names and ``(3, n_dof)`` unit rigid translations and rotation (about the cluster
    centroid) of the ``members``, in scaled DOFs."""
    modes = np.zeros((3, centre.shape[0], dpb))
    rel = centre[members] - centre[members].mean(axis=0)
    modes[:, members] = rigid_body_modes(rel, dpb).reshape(members.size, dpb, 3).transpose(2, 0, 1)
    modes[2] /= max(np.abs(modes[2]).max(), 1e-300)
    return ("translation x", "translation y", "rotation"), modes.reshape(3, -1)


def check_fhem_supports(system) -> None:
    """Raise :class:`RigidBodyModeError` when a cluster of FHEM cells connected by
    interface springs is not held against its three rigid motions by prescribed
    DOFs, and :class:`FloatingBodyError` when it has no prescribed DOF at all."""
    n_cells = int(sum(c.shape[0] for c in system.group_cells))
    node_cell = np.zeros(system.n_nodes, dtype=np.int64)
    for dofs, cells in zip(system.group_dofs, system.group_cells):
        node_cell[np.asarray(dofs)[:, 0::2] // 2] = np.asarray(cells)[:, None]
    springs = np.asarray(system.spring_dofs)[:, [0, 2]] // 2
    graph = coo_matrix((np.ones(len(springs)), (node_cell[springs[:, 0]], node_cell[springs[:, 1]])),
                       shape=(n_cells, n_cells))
    _, label = connected_components(graph, directed=False)
    held = ~np.asarray(system.free).reshape(-1, 2)
    xy = np.asarray(system.node_xy)
    for cluster in np.unique(label):
        cells = np.flatnonzero(label == cluster)
        nodes = np.flatnonzero(label[node_cell] == cluster)
        where = np.argwhere(held[nodes])
        if not where.size:
            raise FloatingBodyError(f"{cells.size} FHEM cells are joined to no prescribed DOF: cells {_listing(cells)}")
        rel = xy[nodes] - xy[nodes].mean(axis=0)
        modes = np.stack([np.tile([1.0, 0.0], (nodes.size, 1)), np.tile([0.0, 1.0], (nodes.size, 1)),
                          np.stack([-rel[:, 1], rel[:, 0]], axis=1)])  # (3, nodes, 2)
        restraint = modes[:, where[:, 0], where[:, 1]].T
        rank = np.linalg.matrix_rank(restraint / np.abs(restraint).max(axis=0).clip(1e-300), tol=1e-9)
        if rank < 3:
            raise RigidBodyModeError(
                f"a cluster of {cells.size} FHEM cells keeps {3 - rank} unconstrained rigid-body mode(s): "
                f"its prescribed DOFs do not stop every translation and the rotation; cells {_listing(cells)}")
