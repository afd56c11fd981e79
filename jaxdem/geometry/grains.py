"""Grains of bonded disks: clusters whose inner bonds never break.

A bonded disk packing cracks around single disks, so a crack under compression runs
along smooth, round boundaries and the packing's friction angle and UCS/BTS stay low.
Rock cracks around (and through) its grains, which interlock. The clumped-particle
model (Cho, Martin & Sego 2007) and the grain-based models (Potyondy 2010) give the
packing that structure: disks are grouped into grains, the bonds inside a grain do not
break, and only the bonds between grains carry the bond law. The grains here are elastic
(their inner bonds keep their springs), so the packing's elastic constants do not change,
only where it can crack.

:func:`grain_clusters` groups the disks by seeded greedy aggregation over the bond graph:
in the order of NumPy's ``default_rng(seed).permutation``, every disk not yet in a grain
starts one and grows it breadth-first through bonds to disks not yet in one (its
neighbours, then theirs), up to ``size`` disks.
The result depends on the topology and the seed only, not on the machine.
:func:`inner_bonds` marks the contacts inside a grain (for ``breakable`` masks, or
strengths raised beyond reach).
"""

from __future__ import annotations

import numpy as np

from jaxdem.errors import InvalidParameterError
from jaxdem.geometry.contacts import ContactTopology


def _disk_bonds(topology: ContactTopology) -> np.ndarray:
    """``(n_contacts,)`` the real contacts between two distinct disks."""
    return topology.mask & (topology.j < topology.n_disks) & (topology.i != topology.j)


def grain_clusters(topology: ContactTopology, size: int, seed: int = 0) -> np.ndarray:
    """``(n_disks,)`` the grain of every disk: clusters of at most ``size`` bonded disks
    (module docstring); ``size = 1`` gives every disk its own grain."""
    if int(size) != size or size < 1:
        raise InvalidParameterError(f"a grain needs a whole number of disks >= 1, got {size}")
    n = topology.n_disks
    disk = _disk_bonds(topology)
    i, j = np.unique(np.stack([topology.i[disk], topology.j[disk]], axis=1), axis=0).T  # a joint's elements once
    order = np.argsort(np.concatenate([i, j]), kind="stable")
    neighbours = np.concatenate([j, i])[order]
    start = np.searchsorted(np.concatenate([i, j])[order], np.arange(n + 1))
    grain = np.full(n, -1)
    count = 0
    for d in np.random.default_rng(seed).permutation(n):
        if grain[d] >= 0:
            continue
        grain[d], members, at = count, [d], 0
        while at < len(members) and len(members) < size:  # breadth-first
            for e in neighbours[start[members[at]]: start[members[at] + 1]]:
                if grain[e] < 0 and len(members) < size:
                    grain[e] = count
                    members.append(e)
            at += 1
        count += 1
    return grain


def inner_bonds(topology: ContactTopology, grain: np.ndarray) -> np.ndarray:
    """``(n_contacts,)`` the real disk-disk contacts whose two disks lie in one grain."""
    disk = _disk_bonds(topology)
    j = np.where(disk, topology.j, 0)
    return disk & (grain[topology.i] == grain[j])
