"""Rebuild the shipped specimens in ``packings/``: every periodic cell, UCS rectangle,
Brazilian disc and scaled-model twin that the main job (``calibration.jobs.main_job``, its full
and small materials) and the RVE study (``calibration.studies.rve``) use. Run from the repository
root: ``python calibration/examples/granite/make_packings.py [--rebuild]`` (by default
only the files not shipped yet).

Random packings are chaotic in round-off, so a rebuild on another CPU is another sample
of the same material, not the same disks: the shipped files are what the manual's
numbers come from, and ``tests/test_material.py`` compares rebuilds with them by their
statistics."""

from pathlib import Path

from calibration.jobs.main_job import SMALL, Material
from calibration.lab.material import PACKINGS, specimen, specimen_file
from calibration.lab.scaled_model import twin_disks
from calibration.studies.rve import CELL_SIZES, STRENGTH_SIZES


def wanted():
    """``(kind, n, seed, bond_gap, fraction, shape)`` of every shipped specimen."""
    from make_lab import TUNNEL

    full = Material()
    for material in (full, SMALL):
        for seed in material.seeds:
            yield "cell", material.cell, seed, material.bond_gap, material.fraction, {}
            yield "rectangle", material.specimen, seed, material.bond_gap, material.fraction, {}
            yield "disc", material.disc, seed, material.bond_gap, material.fraction, {}
        for seed in material.twin_seeds:
            for radius in material.twins:
                yield ("tunnel", twin_disks(TUNNEL, radius, material.fraction), seed, material.bond_gap,
                       material.fraction, {"hole": TUNNEL.radius / TUNNEL.width})
    for seed in full.seeds:
        for n in CELL_SIZES:
            yield "cell", n, seed, full.bond_gap, full.fraction, {}
        for n in STRENGTH_SIZES:
            yield "rectangle", n, seed, full.bond_gap, full.fraction, {}
            yield "disc", n, seed, full.bond_gap, full.fraction, {}


def main(rebuild: bool = False):
    """Build the wanted specimens that are not shipped yet (all of them with ``rebuild``:
    ``--rebuild``; then the manual's numbers come from other samples)."""
    PACKINGS.mkdir(exist_ok=True)
    done = set()
    for kind, n, seed, gap, fraction, shape in wanted():
        name = specimen_file(kind, n, seed, gap, fraction)
        if name in done or (not rebuild and (PACKINGS / name).exists()):
            continue
        done.add(name)
        cut, _ = specimen(kind, n, seed, gap, fraction, folder=Path("/nonexistent"), **shape)
        cut.save(PACKINGS / name)
        print(f"{name}: {cut.packing.n} disks")


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    main(rebuild="--rebuild" in sys.argv)
