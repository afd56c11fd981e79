"""Rebuild the random packings that the tests use (``python tests/data/make_packings.py``
from the repository root). Random packings are chaotic in round-off: a rebuild on another
CPU gives other disks from the same seed, so the tests load these files
(``tests/helpers.py``: :func:`shipped_packing`, :func:`shipped_cell`) instead of
regenerating, and test the generator itself by statistics (``tests/test_geometry.py``)."""

from pathlib import Path

import jaxdem as jd
from jaxdem.geometry import random_disc, random_packing, random_periodic_cell, random_specimen, remove_floating

HERE = Path(__file__).parent
WALLS = [(150, 8), (100, 9), (120, 4), (80, 2), (150, 6), (120, 3)]  # random_with_platens(n, seed)
DISCS = [(80, s, 0.15) for s in range(6)] + [(60, 2, 0.05)]  # random_disc(n, seed, bond_gap)
SPECIMENS = [(60, 2, 0.05)]  # random_specimen(n, seed, bond_gap)
CELLS = [(200, 1)]  # random_periodic_cell(n, seed)


def main():
    for n, seed in WALLS:
        packing = remove_floating(random_packing(n, fraction=0.80, seed=seed), contact_tol=0.05, min_contacts=2)
        jd.geometry.write_csv(packing, HERE / f"walls-n{n}-seed{seed}.csv")
    for n, seed, gap in DISCS:
        jd.geometry.write_csv(random_disc(n, seed=seed, bond_gap=gap), HERE / f"disc-n{n}-gap{gap:g}-seed{seed}.csv")
    for n, seed, gap in SPECIMENS:
        jd.geometry.write_csv(random_specimen(n, seed=seed, bond_gap=gap),
                              HERE / f"specimen-n{n}-gap{gap:g}-seed{seed}.csv")
    for n, seed in CELLS:
        packing, cell = random_periodic_cell(n, seed=seed)
        jd.geometry.Specimen(packing, "cell", (0.0, 0.0, *cell), recipe={"n": n, "seed": seed}).save(
            HERE / f"cell-n{n}-seed{seed}.npz")


if __name__ == "__main__":
    main()
