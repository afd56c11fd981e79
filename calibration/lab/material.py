"""The bonded-disk material of the main job and its specimens, shipped as data.

One material is one packing procedure (:mod:`jaxdem.geometry.specimens`: a periodic
random packing of disks with uniform radii ``1 +- 0.3``, jammed at area fraction
``fraction``, cut by disk centres, bonds across gaps up to ``bond_gap`` mean radii) and
one set of bond values. The periodic cell (E, nu), the UCS rectangle, the Brazilian disc
and the scaled-model twin are all cut from packings made that way, so they share the
interior coordination and density (``report.md`` shows them side by side).

Random packings are chaotic in round-off: a rebuild on another CPU is another sample.
So the specimens that the main job and its tests use are shipped in
``calibration/examples/granite/packings/`` (``make_packings.py`` there rebuilds them),
each with the recipe it was made from; :func:`specimen` loads the shipped file whose
recipe matches, and builds (and says so) only what is not shipped.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

import jaxdem as jd
from calibration.lab.virtual_lab import specimen_span
from jaxdem.geometry import cell_specimen, disc_specimen, load_specimen, rectangle_specimen, tunnel_specimen

GRANITE = Path(__file__).parents[1] / "examples" / "granite"
LAB = GRANITE / "lab.toml"  # the shipped lab file of Lac du Bonnet granite
PACKINGS = GRANITE / "packings"
RATIO_SCAN = (0.1, 0.3, 1.0)  # N+ / c tried for the start of the strength fit
CONTACT_BOND_LAW = (9.2424e10, 3.2019e10, 1.9862e5, 4.5384e5, 0.5)  # k_n, k_t (N/m), N+, c (N), tan phi: the
# contact-bond material (bonds only where the cut puts disks in contact) fitted to the granite's E, nu, UCS and BTS
# read at their peaks: E and nu reached, UCS/BTS 3.2 at best. The solver and strength benchmarks' law.


def specimen(kind: str, n: int, seed: int, bond_gap: float, fraction: float, folder: Path = PACKINGS,
             **shape) -> tuple[jd.geometry.Specimen, str]:
    """``(specimen, origin)``: the ``kind`` specimen (``"cell"``, ``"rectangle"``,
    ``"disc"``, ``"tunnel"``; ``shape``: the builder's other arguments) of ``n`` disks and ``seed``, in
    mean radii. ``origin`` is ``"shipped"`` when ``folder`` holds it with the same recipe,
    else ``"built"`` (a new sample on this CPU)."""
    builders = {"cell": cell_specimen, "rectangle": rectangle_specimen, "disc": disc_specimen,
                "tunnel": tunnel_specimen}
    if kind not in builders:
        raise ValueError(f"unknown specimen kind {kind!r}; use one of {sorted(builders)}")
    path = Path(folder) / specimen_file(kind, n, seed, bond_gap, fraction)
    if path.exists():
        shipped = load_specimen(path)
        wanted = dict(shipped.recipe, n=n, seed=seed, bond_gap=bond_gap, fraction=fraction, **shape)
        if shipped.recipe == wanted:
            return shipped, "shipped"
    return builders[kind](n, bond_gap=bond_gap, seed=seed, fraction=fraction, **shape), "built"


def specimen_file(kind, n, seed, bond_gap, fraction) -> str:
    """The file name of a shipped specimen."""
    return f"{kind}-n{n}-gap{bond_gap:g}-phi{fraction:g}-seed{seed}.npz"


@dataclass(frozen=True)
class Material:
    """The bonded-disk material (module docstring): disks of ``mean_radius`` (m), cut from
    packings whose contacts are the pairs within ``bond_gap`` mean radii, bonded to every
    neighbour within ``reach`` mean radii (``None``: ``bond_gap``, contact bonds only; a
    larger reach bonds across gaps, YADE's interaction range), a broken bond across a gap
    wider than ``closing_gap`` mean radii open for good (its surfaces do not meet under a
    test's strains), friction ``tan_phi`` (of the bonds' Mohr-Coulomb line and of closed
    cracks); ``cell``, ``specimen`` and ``disc`` are the disk counts of the periodic cell
    and of the strength rectangle (height 2 widths: UCS and direct tension) and Brazilian
    disc, ``seeds`` the packings of the strength ensembles (the strengths are matched in
    the mean over them); ``ratios``: the ``N+ / c`` scanned for the start of the strength
    fit; ``twins``: the mean disk radii (m) of the scaled model's twins, coarsest first,
    and ``twin_seeds`` their packings; ``checks``: the disk counts of larger rectangles on
    which the fitted bonds' UCS and tensile strength are read again (whether the fitted
    specimen stands for larger ones)."""

    mean_radius: float = 5e-3
    bond_gap: float = 0.15
    tan_phi: float = 0.5
    fraction: float = 0.82
    cell: int = 3000
    specimen: int = 1000
    disc: int = 1000
    seeds: tuple = tuple(range(8))
    ratios: tuple = RATIO_SCAN
    twins: tuple = (5e-3, 3.5e-3, 2.5e-3)
    twin_seeds: tuple = tuple(range(16))
    reach: float | None = None
    closing_gap: float = 0.05
    checks: tuple = ()

    @property
    def bond_reach(self) -> float:
        """The largest gap bonded (mean radii)."""
        return self.bond_gap if self.reach is None else self.reach

    def width_over_radius(self, rectangles) -> float:
        """The mean loaded width of ``rectangles`` in mean radii."""
        return float(np.mean([specimen_span(r) for r in rectangles])) / self.mean_radius

    def bonds_at(self, mean_radius: float, tensile: float, cohesion: float) -> tuple[float, float]:
        """``(N+, c)`` of this material's bonds on disks of ``mean_radius`` (m) instead of
        :attr:`mean_radius`: both scale with the radius, since a bond's stress scale is its
        strength over its disk's cross-section ``2 r t`` (a specimen of as many disks then has
        the same strengths); the springs are scale-free in 2D."""
        scale = mean_radius / self.mean_radius
        return tensile * scale, cohesion * scale

    def periodic_cell(self, seed: int | None = None, reach: float | None = None, n: int | None = None):
        """``(topology, origin)``: the contact topology of the periodic cell of ``n`` disks
        (default ``cell``; mean radius 1; the moduli are scale-free), of the first seed
        unless ``seed`` is given, bonded across gaps up to ``reach`` mean radii (default
        :attr:`bond_reach`)."""
        cell, origin = specimen("cell", n or self.cell, self.seeds[0] if seed is None else seed, self.bond_gap,
                                self.fraction)
        reach = self.bond_reach if reach is None else reach
        return jd.detect_contacts(cell.packing, cell=cell.cell, contact_tol=reach), origin

    def strength_specimens(self, kind: str, n: int | None = None, seeds=None):
        """``(specimens, origins)``: the UCS rectangles (``kind = "rectangle"``) or Brazilian
        discs (``"disc"``) of every seed, in m."""
        n = n or (self.specimen if kind == "rectangle" else self.disc)
        made = [specimen(kind, n, seed, self.bond_gap, self.fraction) for seed in (seeds or self.seeds)]
        return [s.scaled(self.mean_radius) for s, _ in made], [o for _, o in made]


def specimen_statistics(material: Material, specimens: dict) -> dict:
    """``{name: packing_statistics}`` of the named specimens (:class:`~jaxdem.geometry.specimens.Specimen` objects; the interior
    from :meth:`~jaxdem.geometry.Specimen.interior`)."""
    return {name: jd.geometry.packing_statistics(s.packing, material.bond_gap, cell=s.cell, interior=s.interior())
            for name, s in specimens.items()}

