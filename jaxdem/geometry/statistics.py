"""Statistics of a packing: what two random packings of one material share.

Random packings are chaotic in floating-point round-off (the relaxation amplifies a
last-bit difference into another arrangement), so a packing regenerated from its seed
on another CPU is another sample of the same material, not the same disks. What is
reproducible is its statistics, and :func:`packing_statistics` measures them:

- ``disks``: the number of disks;
- ``fraction``: the area fraction of the disks in their envelope (the bounding box of
  the disks, or the periodic ``cell``); ``interior_fraction``: that of the disks whose
  centres lie at least ``margin`` mean diameters inside it, in that inner box;
- ``coordination``: the mean number of contacts (bonds, gaps up to ``contact_tol``) per
  disk, and ``interior_coordination`` over the interior disks alone (walls excluded);
- ``r_mean``, ``r_min``, ``r_max``, ``r_cv``: the radius distribution;
- ``overlap``: the largest overlap, relative to the pair's mean radius.

Lengths are the packing's units. All NumPy, host side.
"""

from __future__ import annotations

import numpy as np

from jaxdem.geometry.contacts import detect_contacts
from jaxdem.geometry.packing import Packing


def packing_statistics(packing: Packing, contact_tol: float, cell=None, margin: float = 2.0,
                       interior=None) -> dict:
    """The statistics of ``packing`` (module docstring) with bonds across gaps up to
    ``contact_tol`` mean radii; ``cell``: ``(Lx, Ly)`` of a periodic packing (then every
    disk is interior); ``margin``: the interior's distance from the envelope, in mean
    diameters; ``interior``: ``(mask, area)``, the interior disks and the interior's area,
    where the envelope's inset box is not the interior (a disc, a block with an opening:
    :meth:`~jaxdem.geometry.Specimen.interior`).

    **Returns:** a dict of floats (``disks`` an int)."""
    topology = detect_contacts(packing, contact_tol=contact_tol, overlap_tol=np.inf, cell=cell)
    z = topology.coordination()[: packing.n]
    r = packing.r
    if cell is not None:
        lo, hi = np.zeros(2), np.asarray(cell, dtype=np.float64)
        inner, inner_area = np.ones(packing.n, dtype=bool), float(np.prod(hi))
    else:
        xmin, ymin, xmax, ymax = packing.bounds()
        lo, hi = np.array([xmin, ymin]), np.array([xmax, ymax])
        inset = margin * 2.0 * r.mean()
        inner = np.all((packing.x >= lo + inset) & (packing.x <= hi - inset), axis=1)
        inner_area = np.prod(np.maximum(hi - lo - 2.0 * inset, 0.0))
    if interior is not None:
        inner, inner_area = interior
    gap = topology.gap / (0.5 * (r[topology.i] + r[topology.j]))
    return {
        "disks": int(packing.n),
        "fraction": float(packing.area.sum() / np.prod(hi - lo)),
        "interior_fraction": float(packing.area[inner].sum() / inner_area) if inner.any() else float("nan"),
        "coordination": float(z.mean()),
        "interior_coordination": float(z[inner].mean()) if inner.any() else float("nan"),
        "r_mean": float(r.mean()),
        "r_min": float(r.min()),
        "r_max": float(r.max()),
        "r_cv": float(r.std() / r.mean()),
        "overlap": float(max(0.0, -gap.min(initial=0.0))),
    }
