"""Contact detection: from disks and walls to an immutable contact topology.

Bodies are numbered disks first (``0 .. n_disks - 1``) then walls
(``n_disks .. n_bodies - 1``). A contact ``c`` joins body ``i[c]`` (always a disk)
to body ``j[c]`` (a disk with ``j > i``, or a wall) and carries

- ``normal[c]``: unit normal from ``i`` towards ``j`` (shape ``(nc, 2)``);
- ``point[c]``: the contact point (for disks, on the centre line at the middle of
  the gap; for walls, the foot of the perpendicular from the disk centre);
- ``branch[c]``: branch vector ``x_j + shift - x_i`` (disk-disk) or
  ``point - x_i`` (disk-wall), used for homogenised stresses;
- ``shift[c]``: periodic image offset of ``j`` (zero unless the cell is periodic);
- ``gap[c]``: surface gap, negative for overlap.

Two disks are in contact when their gap is at most ``contact_tol`` times the mean
of their radii; a gap below ``-overlap_tol`` times that mean is an
:class:`OverlapError`. Walls use the disk radius as reference length. All arrays
have fixed shapes; :meth:`ContactTopology.padded` adds masked empty slots so that
several packings can share one compiled function.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree

from jaxdem.errors import OverlapError
from jaxdem.geometry.packing import Packing
from jaxdem.geometry.walls import Wall


@dataclass(frozen=True)
class ContactTopology:
    """Static contact graph of disks and walls (NumPy, host side).

    See the module docstring for the meaning of each array. ``mask`` is ``True``
    on real contacts and ``False`` on padding slots, which join body 0 to itself
    with zero normal and carry no stiffness.
    """

    n_disks: int
    walls: tuple[Wall, ...]
    centre: np.ndarray  # (n_bodies, 2) reference points; walls: mean contact point
    radius: np.ndarray  # (n_disks,)
    i: np.ndarray  # (nc,) int
    j: np.ndarray  # (nc,) int
    normal: np.ndarray  # (nc, 2)
    point: np.ndarray  # (nc, 2)
    branch: np.ndarray  # (nc, 2)
    shift: np.ndarray  # (nc, 2)
    gap: np.ndarray  # (nc,)
    mask: np.ndarray  # (nc,) bool
    cell: np.ndarray | None = None  # periodic box lengths, or None

    @property
    def n_bodies(self) -> int:
        return self.n_disks + len(self.walls)

    @property
    def n_contacts(self) -> int:
        """Number of contact slots (real and padding)."""
        return int(self.i.shape[0])

    @property
    def n_active(self) -> int:
        return int(self.mask.sum())

    @property
    def is_wall_contact(self) -> np.ndarray:
        return self.j >= self.n_disks

    def spanned_gaps(self) -> np.ndarray:
        """The gap each bond spans (``BondParams.gap``): the surface gap of every active
        disk-disk contact where it is positive, 0 for touching or overlapping pairs, wall
        contacts and padding slots."""
        return np.where(self.mask & ~self.is_wall_contact, np.maximum(self.gap, 0.0), 0.0)

    def coordination(self) -> np.ndarray:
        """Number of active contacts of every body, shape ``(n_bodies,)``."""
        counts = np.zeros(self.n_bodies, dtype=int)
        np.add.at(counts, self.i[self.mask], 1)
        np.add.at(counts, self.j[self.mask], 1)
        return counts

    def padded(self, capacity: int) -> "ContactTopology":
        """The same topology with ``capacity`` slots, the extra ones masked out."""
        extra = capacity - self.n_contacts
        if extra < 0:
            raise ValueError(f"capacity {capacity} is below the {self.n_contacts} contacts present")

        def pad(a, value=0):
            return np.concatenate([a, np.full((extra,) + a.shape[1:], value, dtype=a.dtype)])

        return replace(
            self,
            i=pad(self.i), j=pad(self.j), normal=pad(self.normal), point=pad(self.point),
            branch=pad(self.branch), shift=pad(self.shift), gap=pad(self.gap),
            mask=pad(self.mask, False),
        )


def padded_with_ghosts(topology: ContactTopology, n_disks: int, n_contacts: int) -> ContactTopology:
    """``topology`` grown to ``n_disks`` disks and ``n_contacts`` slots, so that the SPFC
    systems of different packings share every shape (and one compiled function serves
    them all): the extra disks are ghosts (to be held fixed), the extra slots masked
    contacts between distinct ghost pairs that touch every ghost. The sparse pattern then
    has ``dpb^2 (n_disks + 2 n_contacts)`` entries for every packing whose disks all have
    contacts that join distinct pairs (raises otherwise, and for topologies with walls);
    :func:`ghost_capacity` finds capacities that suit several topologies."""
    if topology.walls:
        raise ValueError("ghost padding is for topologies without walls (walls are numbered after the disks)")
    pairs = np.unique(np.sort(np.stack([topology.i, topology.j], axis=1)[topology.mask], axis=1), axis=0)
    if len(pairs) != topology.n_active or topology.n_active != topology.n_contacts:
        raise ValueError("ghost padding needs unpadded topologies whose contacts join distinct pairs")
    ghosts, extra = n_disks - topology.n_disks, n_contacts - topology.n_contacts
    if not _ghosts_fit(ghosts, extra) or np.any(topology.coordination()[: topology.n_disks] == 0):
        raise ValueError(f"cannot pad {topology.n_disks} disks and {topology.n_contacts} contacts to {n_disks} and "
                         f"{n_contacts}: g ghosts take ceil(g / 2) to g (g - 1) / 2 slots (ghost_capacity)")
    cover = [(a, (a + 1) % ghosts) for a in range(0, ghosts, 2)]  # every ghost in a pair
    cover = [tuple(sorted(p)) for p in cover]
    rest = [(a, b) for a in range(ghosts) for b in range(a + 1, ghosts) if (a, b) not in set(cover)]
    ghost_pairs = (cover + rest)[:extra]
    gi, gj = (topology.n_disks + np.array([p[k] for p in ghost_pairs], dtype=topology.i.dtype).reshape(-1)
              for k in (0, 1))
    far = topology.centre.max(axis=0) + 10.0 * topology.radius.max()
    centre = np.concatenate([topology.centre, far + 3.0 * topology.radius.max() * np.arange(ghosts)[:, None]])
    padded = topology.padded(n_contacts)  # masked slots; here they join ghost pairs, not body 0 to itself
    return replace(padded, n_disks=n_disks, centre=centre,
                   radius=np.concatenate([topology.radius, np.full(ghosts, topology.radius.mean())]),
                   i=np.concatenate([topology.i, gi]), j=np.concatenate([topology.j, gj]))


def _ghosts_fit(ghosts: int, extra: int) -> bool:
    return ghosts >= 0 and extra >= 0 and (ghosts == 0) == (extra == 0) and (
        ghosts == 0 or -(-ghosts // 2) <= extra <= ghosts * (ghosts - 1) // 2) and ghosts != 1


def ghost_capacity(topologies) -> tuple[int, int]:
    """The smallest ``(n_disks, n_contacts)`` (growing the disk count first) to which
    :func:`padded_with_ghosts` can pad every one of ``topologies``."""
    n = np.array([t.n_disks for t in topologies])
    c = np.array([t.n_contacts for t in topologies])
    n_disks, n_contacts = int(n.max()), int(c.max())
    while True:
        n_contacts = max(n_contacts, int(np.max(c + np.where(n_disks > n, -(-(n_disks - n) // 2), 0))))
        if all(_ghosts_fit(n_disks - a, n_contacts - b) for a, b in zip(n, c)):
            return n_disks, n_contacts
        n_disks += 1


def _disk_pairs(packing: Packing, contact_tol: float, cell):
    """Candidate pairs within reach, with minimum-image branch vectors."""
    x, r = packing.x, packing.r
    reach = 2.0 * r.max() * (1.0 + contact_tol)
    if cell is None:
        pairs = cKDTree(x).query_pairs(reach, output_type="ndarray")
        shift = np.zeros((len(pairs), 2))
    else:
        cell = np.asarray(cell, dtype=np.float64)
        if reach >= cell.min() / 2.0:
            raise ValueError("the periodic cell is too small for minimum-image contacts")
        wrapped = np.mod(x, cell)
        pairs = cKDTree(wrapped, boxsize=cell).query_pairs(reach, output_type="ndarray")
        d = x[pairs[:, 1]] - x[pairs[:, 0]] if len(pairs) else np.zeros((0, 2))
        shift = -cell * np.round(d / cell)
    pairs = pairs.reshape(-1, 2)
    return pairs, shift


def detect_contacts(
    packing: Packing,
    walls: tuple[Wall, ...] | list[Wall] = (),
    contact_tol: float = 1e-6,
    overlap_tol: float = 1e-6,
    cell=None,
) -> ContactTopology:
    """Find disk-disk and disk-wall contacts.

    **Arguments:**

    - `packing`: the disks.
    - `walls`: rigid walls; each becomes a boundary body after the disks.
    - `contact_tol`: largest gap, relative to the mean radius of the pair (the disk
      radius for walls), still counted as a contact (a bond for bonded models).
    - `overlap_tol`: largest overlap, relative likewise, accepted as round-off.
    - `cell`: ``(Lx, Ly)`` for a periodic box, else ``None``.

    **Returns:** a :class:`ContactTopology`.

    Raises :class:`OverlapError` naming the worst pairs when disks or walls overlap
    beyond ``overlap_tol``.
    """
    walls = tuple(walls)
    x, r = packing.x, packing.r
    pairs, shift = _disk_pairs(packing, contact_tol, cell)
    i, j = pairs[:, 0], pairs[:, 1]
    branch = x[j] + shift - x[i]
    dist = np.linalg.norm(branch, axis=1)
    ref = 0.5 * (r[i] + r[j])
    gap = dist - r[i] - r[j]
    _check_overlap(gap / ref, overlap_tol, [f"disks {a} and {b}" for a, b in zip(i, j)])
    keep = gap <= contact_tol * ref
    i, j, branch, shift, dist, gap = i[keep], j[keep], branch[keep], shift[keep], dist[keep], gap[keep]
    normal = branch / dist[:, None]
    point = x[i] + (r[i] + 0.5 * gap)[:, None] * normal

    blocks = [(i, j, normal, point, branch, shift, gap)]
    centres = [x]
    for w, wall in enumerate(walls):
        m = np.asarray(wall.normal)
        height = (x - np.asarray(wall.point)) @ m
        wgap = height - r
        _check_overlap(wgap / r, overlap_tol, [f"disk {k} and wall {wall.name!r}" for k in range(packing.n)])
        (k,) = np.nonzero(wgap <= contact_tol * r)
        foot = x[k] - height[k, None] * m
        blocks.append((
            k, np.full(k.shape, packing.n + w), np.tile(-m, (k.size, 1)), foot,
            foot - x[k], np.zeros((k.size, 2)), wgap[k],
        ))
        centres.append((foot.mean(axis=0) if k.size else np.asarray(wall.point))[None, :])
    i, j, normal, point, branch, shift, gap = (np.concatenate(parts) for parts in zip(*blocks))
    return ContactTopology(
        n_disks=packing.n, walls=walls, centre=np.concatenate(centres), radius=r.copy(),
        i=i.astype(np.int64), j=j.astype(np.int64), normal=normal, point=point, branch=branch,
        shift=shift, gap=gap, mask=np.ones(i.shape, dtype=bool),
        cell=None if cell is None else np.asarray(cell, dtype=np.float64),
    )


def _check_overlap(rel_gap: np.ndarray, overlap_tol: float, labels) -> None:
    bad = np.flatnonzero(rel_gap < -overlap_tol)
    if bad.size:
        worst = bad[np.argsort(rel_gap[bad])][:5]
        listed = ", ".join(f"{labels[b]} ({-rel_gap[b]:.3g})" for b in worst)
        raise OverlapError(
            f"{bad.size} overlaps beyond the tolerance {overlap_tol:g} (relative to the radius); "
            f"worst: {listed}"
        )
