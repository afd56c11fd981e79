"""Specimens of one bonded-disk material: every specimen cut from a periodic packing.

A bonded-particle material is a packing procedure as much as a set of bond values.
Specimens relaxed against walls are two materials, a dense core and a loose,
anisotropic skin at every wall, and an opening cut by whole disks leaves a soft,
low-coordination rim (``docs/theory.md``, "Packings and specimens"). So every specimen of a material here is
cut from a packing that had no walls: :func:`~jaxdem.geometry.random_periodic_cell`
(same fraction, dispersity and generator), cut by disk *centres*, then cleaned of disks
with fewer than ``min_bonds`` bonds (gaps up to ``bond_gap`` mean radii) and of the
disks of mechanisms (chains of two-bond disks; :func:`~jaxdem.geometry.remove_mechanisms`). Its interior
is then the periodic cell's material, up to the cut.

A centre cut is not where the material's elastic surface lies: the bonds that cross it
are lost, so the cut acts as a free surface about ``l / pi`` inside it (``l`` the mean
bond length; :func:`elastic_skin`), and a glued face as a platen ``(1 + GRIP) r - l / pi``
inside. The scaled model's twin (:func:`tunnel_specimen`) is cut that far outside its
nominal faces, so that the body the springs see is the model's. The UCS rectangles and
Brazilian discs keep the plain cut, and their strengths are read on the cut's size: their
free sides then carry about 3 % less than the nominal width would at 1 000 disks
(``2 l / pi`` over a width of 44 mean radii), inside the ensembles' 13-21 % scatter.

A :class:`Specimen` is the disks and the cut:

- ``kind``: ``"cell"`` (the periodic packing itself; ``box`` is the cell),
  ``"rectangle"`` (``box`` = the cut lines; for uniaxial and biaxial tests),
  ``"disc"`` (a Brazilian disc of ``radius`` centred at the origin, cut flat at
  ``y = box[1], box[3]``), ``"tunnel"`` (a rectangle with a circular opening of
  ``radius`` at ``centre``);
- ``box``: ``(xmin, ymin, xmax, ymax)``: the cut lines. Platens are glued to the disks
  that a face line cuts (``jaxdem``'s glued platens), so there is no wall contact and no
  gap to a platen;
- ``recipe``: how it was made (a dict of the generator's arguments), saved with it so
  that a shipped specimen is checked against the material that asks for it.

Lengths are in mean disk radii until :meth:`Specimen.scaled`. Random packings are
chaotic in round-off, so results that depend on a specimen ship it (:meth:`Specimen.save`,
:func:`load_specimen`) rather than rebuild it on another CPU.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from jaxdem.errors import InvalidGeometryError
from jaxdem.geometry.contacts import detect_contacts
from jaxdem.geometry.packing import Packing
from jaxdem.geometry.random_packing import random_periodic_cell, remove_floating, remove_mechanisms

KINDS = ("cell", "rectangle", "disc", "tunnel")
DISPERSITY = 0.3  # uniform radii 1 +- 0.3 (the materials' default)
GRIP = 1.0  # a platen grips the disks that end within this many mean radii of its cut line


@dataclass(frozen=True)
class Specimen:
    """Disks cut from a periodic packing (module docstring).

    **Arguments:**

    - `packing`: the disks.
    - `kind`: one of ``"cell"``, ``"rectangle"``, ``"disc"``, ``"tunnel"``.
    - `box`: ``(xmin, ymin, xmax, ymax)``, the cut lines (the periodic cell for ``"cell"``).
    - `radius`: the disc's radius, or the tunnel's opening radius (else 0).
    - `centre`: the opening's centre (tunnels), else the box centre.
    - `recipe`: the generator's arguments (saved with the specimen).
    - `offsets`: ``(free sides, glued faces, opening)``: how far the cut lies outside the
      modelled body (:meth:`nominal`; the elastic skin of :func:`tunnel_specimen`), else zeros.
    """

    packing: Packing
    kind: str
    box: tuple[float, float, float, float]
    radius: float = 0.0
    centre: tuple[float, float] | None = None
    recipe: dict = field(default_factory=dict, compare=False)
    offsets: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InvalidGeometryError(f"unknown specimen kind {self.kind!r}; use one of {KINDS}")
        box = tuple(float(b) for b in self.box)
        if len(box) != 4 or not (box[0] < box[2] and box[1] < box[3]):
            raise InvalidGeometryError(f"specimen box must be (xmin, ymin, xmax, ymax) with min < max, got {box}")
        object.__setattr__(self, "box", box)
        centre = self.centre if self.centre is not None else (0.5 * (box[0] + box[2]), 0.5 * (box[1] + box[3]))
        object.__setattr__(self, "centre", tuple(float(c) for c in centre))

    @property
    def cell(self) -> np.ndarray | None:
        """The periodic cell ``(Lx, Ly)`` of a ``"cell"`` specimen, else ``None``."""
        return np.array([self.box[2] - self.box[0], self.box[3] - self.box[1]]) if self.kind == "cell" else None

    @property
    def width(self) -> float:
        return self.box[2] - self.box[0]

    @property
    def height(self) -> float:
        return self.box[3] - self.box[1]

    def nominal(self) -> tuple[tuple[float, float, float, float], float]:
        """``(box, radius)`` of the body the specimen models: the cut moved by the elastic
        skin (``offsets``, :func:`tunnel_specimen`)."""
        free, gripped, hole = self.offsets
        x0, y0, x1, y1 = self.box
        return (x0 + free, y0 + gripped, x1 - free, y1 - gripped), self.radius + hole

    def faces(self, grip: float = GRIP) -> tuple[np.ndarray, ...]:
        """Indices of the disks on the bottom, top, left and right faces: those that the cut
        line cuts or that end within ``grip`` mean radii inside it (the platen grips the
        ground end face: about two disks per mean diameter of face, as many as a face
        relaxed against a wall holds, instead of the one that the line alone cuts)."""
        x, r = self.packing.x, self.packing.r
        reach = r + grip * r.mean()
        lo, hi = np.array(self.box[:2]), np.array(self.box[2:])
        return (np.flatnonzero(x[:, 1] - reach < lo[1]), np.flatnonzero(x[:, 1] + reach > hi[1]),
                np.flatnonzero(x[:, 0] - reach < lo[0]), np.flatnonzero(x[:, 0] + reach > hi[0]))

    def interior(self, margin: float = 2.0) -> tuple[np.ndarray, float]:
        """``(mask, area)``: the disks whose centres lie at least ``margin`` mean diameters
        inside the cut (from every cut line, the disc's rim and the opening) and the area
        of that region (every disk of a cell)."""
        x, d = self.packing.x, margin * 2.0 * self.packing.r.mean()
        if self.kind == "cell":
            return np.ones(self.packing.n, dtype=bool), self.width * self.height
        lo, hi = np.array(self.box[:2]) + d, np.array(self.box[2:]) - d
        inside = np.all((x >= lo) & (x <= hi), axis=1)
        w, h = hi - lo
        if self.kind == "rectangle":
            return inside, float(w * h)
        rho = np.linalg.norm(x - np.array(self.centre), axis=1)
        if self.kind == "disc":
            R = self.radius - d  # the inner flattened disc: a circle cut at |y| <= h / 2
            half = min(0.5 * h, R)
            area = 2.0 * (half * np.sqrt(R**2 - half**2) + R**2 * np.arcsin(half / R))
            return inside & (rho <= R), float(area)
        return inside & (rho >= self.radius + d), float(w * h - np.pi * (self.radius + d) ** 2)

    def scaled(self, factor: float) -> "Specimen":
        """The specimen with every length multiplied by ``factor``."""
        return Specimen(self.packing.scaled(factor), self.kind, tuple(factor * b for b in self.box),
                        factor * self.radius, tuple(factor * c for c in self.centre), dict(self.recipe),
                        tuple(factor * o for o in self.offsets))

    def save(self, path: str | Path) -> None:
        """Write the specimen as ``.npz`` (centres, radii, cut and recipe; exact bits)."""
        np.savez(Path(path), x=self.packing.x, r=self.packing.r, box=np.array(self.box),
                 radius=self.radius, centre=np.array(self.centre), kind=self.kind,
                 recipe=json.dumps(self.recipe, sort_keys=True), offsets=np.array(self.offsets))


def load_specimen(path: str | Path) -> Specimen:
    """Read a :class:`Specimen` written by :meth:`Specimen.save`."""
    path = Path(path)
    try:
        with np.load(path) as data:
            return Specimen(Packing(data["x"], data["r"]), str(data["kind"]), tuple(data["box"]),
                            float(data["radius"]), tuple(data["centre"]), json.loads(str(data["recipe"])),
                            tuple(data["offsets"]) if "offsets" in data else (0.0, 0.0, 0.0))
    except (OSError, KeyError, ValueError) as err:
        raise InvalidGeometryError(f"{path}: not a saved specimen ({err})") from None


def cell_specimen(n: int, bond_gap: float, seed: int = 0, fraction: float = 0.82, min_bonds: int = 3) -> Specimen:
    """The periodic packing of ``n`` disks itself (square cell), disks with fewer than
    ``min_bonds`` bonds removed (3: a disk on 2 bonds is not held in the plane): the
    material's periodic cell for homogenised E and nu."""
    packing, cell = random_periodic_cell(n, fraction, dispersity=DISPERSITY, seed=seed)
    held = remove_floating(packing, bond_gap, min_bonds, cell=cell)
    recipe = dict(kind="cell", n=n, bond_gap=bond_gap, seed=seed, fraction=fraction, min_bonds=min_bonds)
    return Specimen(held, "cell", (0.0, 0.0, *cell), recipe=recipe)


def rectangle_specimen(n: int, bond_gap: float, aspect: float = 2.0, seed: int = 0, fraction: float = 0.82,
                       min_bonds: int = 2) -> Specimen:
    """A ``W x aspect W`` rectangle: a periodic packing of ``n`` disks in that box,
    unwrapped (every centre inside it), the disks the box lines cut kept whole; disks
    with fewer than ``min_bonds`` bonds removed."""
    packing, cell = random_periodic_cell(n, fraction, aspect=aspect, dispersity=DISPERSITY, seed=seed)
    kept = remove_mechanisms(packing, bond_gap, min_bonds)
    recipe = dict(kind="rectangle", n=n, bond_gap=bond_gap, aspect=aspect, seed=seed, fraction=fraction,
                  min_bonds=min_bonds)
    return Specimen(kept, "rectangle", (0.0, 0.0, *cell), recipe=recipe)


def disc_specimen(n: int, bond_gap: float, flat: float = 0.35, seed: int = 0, fraction: float = 0.82,
                  min_bonds: int = 2) -> Specimen:
    """A Brazilian disc of about ``n`` disks centred at the origin: the centres of a square
    periodic packing that lie inside the circle of radius ``R`` and between the flats
    ``|y| <= R cos(flat)`` (where the surface makes the angle ``flat`` with the vertical),
    disks with fewer than ``min_bonds`` bonds removed. The platens are glued to the disks
    the flats cut."""
    area = np.pi - 2.0 * (flat - np.sin(flat) * np.cos(flat))  # of the flattened disc, in R^2
    box_n = int(round(n * 4.0 / area))
    packing, cell = random_periodic_cell(box_n, fraction, dispersity=DISPERSITY, seed=seed)
    radius, h = 0.5 * cell[0], 0.5 * cell[0] * np.cos(flat)
    x = packing.x - 0.5 * cell
    keep = (np.linalg.norm(x, axis=1) <= radius) & (np.abs(x[:, 1]) <= h)
    kept = remove_mechanisms(Packing(x[keep], packing.r[keep]), bond_gap, min_bonds)
    recipe = dict(kind="disc", n=n, bond_gap=bond_gap, flat=flat, seed=seed, fraction=fraction, min_bonds=min_bonds)
    return Specimen(kept, "disc", (-radius, -h, radius, h), radius=radius, centre=(0.0, 0.0), recipe=recipe)


def elastic_skin(packing: Packing, cell, bond_gap: float) -> np.ndarray:
    """``(d_x, d_y)``: how far inside a centre cut the elastic surface of the material
    lies, for cut lines normal to ``x`` and to ``y`` (mean radii).

    A cut by disk centres keeps a bond only when both its ends are inside. At depth ``y``
    below the cut, the bonds of normal extent ``h = |b . e|`` (branch ``b``, cut normal
    ``e``) survive in the share ``min(1, y / h)``, so the missing stiffness integrates to
    ``E[h] / 2``: the cut acts as a free surface that far inside (``l / pi`` for isotropic
    bonds of length ``l``; about ``0.64`` mean radii here). A face glued to a platen
    mirrors it: the glued disks are rigid, the bonds that leave them are elastic over
    their whole length, so the elastic body starts ``E[h] / 2`` below the glued layer's
    top. The means run over the periodic packing's bonds (gaps up to ``bond_gap``)."""
    bonds = detect_contacts(packing, cell=cell, contact_tol=bond_gap)
    return 0.5 * np.abs(bonds.branch[bonds.mask]).mean(axis=0)


def tunnel_specimen(n: int, hole: float, bond_gap: float, seed: int = 0, fraction: float = 0.82,
                    min_bonds: int = 2) -> Specimen:
    """A square block of about ``n`` disks (the periodic packing's cell, side ``W``) with a
    circular opening of radius ``R = hole W`` at its centre, glued to platens at its
    bottom and top faces, free at its sides and in the opening.

    Every face is cut by disk centres where the material's elastic surface
    (:func:`elastic_skin`) falls on the nominal face: the free sides ``d_x`` outside the
    nominal square, the opening at ``R - (d_x + d_y) / 2``, the glued faces
    ``(1 + GRIP) - d_y`` outside it (a platen grips the disks whose centres lie within
    ``r + GRIP`` of its cut line). The disks outside the cell are its periodic images.
    Without this offset the centre cut makes the opening act larger and the block
    shorter and narrower (the scaled model's invert then reads 20 % low at 5 mm disks,
    ``docs/theory.md``, "Packings and specimens"). Disks with fewer than ``min_bonds`` bonds are removed.
    ``box`` and ``radius`` are the cut, ``offsets`` how far it lies outside the nominal
    square and opening (:meth:`Specimen.nominal`)."""
    packing, cell = random_periodic_cell(n, fraction, dispersity=DISPERSITY, seed=seed)
    free_x, free_y = elastic_skin(packing, cell, bond_gap)
    gripped, free_hole = (1.0 + GRIP) * packing.r.mean() - free_y, 0.5 * (free_x + free_y)
    images = np.array([[a, b] for a in (-1, 0, 1) for b in (-1, 0, 1)]) * cell
    x = (packing.x[None] + images[:, None]).reshape(-1, 2)
    r = np.tile(packing.r, len(images))
    centre, radius = 0.5 * cell, hole * cell[0] - free_hole
    box = (-free_x, -gripped, cell[0] + free_x, cell[1] + gripped)
    keep = (x[:, 0] >= box[0]) & (x[:, 0] <= box[2]) & (x[:, 1] >= box[1]) & (x[:, 1] <= box[3])
    keep &= np.linalg.norm(x - centre, axis=1) >= radius
    kept = remove_mechanisms(Packing(x[keep], r[keep]), bond_gap, min_bonds)
    recipe = dict(kind="tunnel", n=n, hole=hole, bond_gap=bond_gap, seed=seed, fraction=fraction,
                  min_bonds=min_bonds, skin="elastic")
    return Specimen(kept, "tunnel", box, radius=radius, centre=tuple(centre), recipe=recipe,
                    offsets=(float(free_x), float(gripped), float(free_hole)))
