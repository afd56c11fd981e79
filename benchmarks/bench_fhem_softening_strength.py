"""Benchmark: the spread of FHEM strengths over random meshes, brittle against softening.

A strength-only (brittle) interface law makes a specimen's strength depend on the mesh:
the energy a crack dissipates shrinks with the cell size, and a few interfaces set the
peak. This benchmark reads the UCS (50 mm by 100 mm, glued platens) and the Brazilian
strength (a 50 mm disc, sliding platens) on random cells
(:func:`jaxdem.geometry.voronoi.voronoi_mesh`) of several sizes, ``--meshes`` meshes each,
with the interface law of ``bench_fhem_tunnel_failure.py`` as it is (softening: an
energy-regularised saw-tooth) and without its fracture energy (brittle: one tooth), both
read at the test's peak on the saw-tooth path
(:func:`calibration.lab.fhem.saw_tooth_strength`). Per cell size and law: mean, standard
deviation and coefficient of variation of each strength over the meshes, and the mean run
time per test. Writes ``results/fhem_softening_strength.json``. Run:
``python benchmarks/bench_fhem_softening_strength.py [--cells 4 6 8] [--meshes 8]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from bench_fhem_tunnel_failure import ALPHA, LAW, NU, TEETH, E

from calibration.lab.fhem import InterfaceLaw, fhem_brazilian, fhem_uniaxial, saw_tooth_strength

HERE = Path(__file__).parent
WIDTH = 0.05  # m: the UCS specimen's width and the disc's diameter


def strength(kind, cells, seed, softening):
    """``(strength, first event, seconds)`` (Pa, Pa, s) of one test on ``cells`` cells across."""
    a = WIDTH / (np.sqrt(3.0) * cells)
    test = (fhem_uniaxial(cells, a=a, mesh="voronoi", seed=seed) if kind == "UCS" else
            fhem_brazilian(cells, a=a, platens="sliding", mesh="voronoi", seed=seed))
    law = InterfaceLaw(**(LAW if softening else dict(LAW, fracture_energy=None)))
    t0 = time.perf_counter()
    peak, first, _ = saw_tooth_strength(test, E, NU, law, teeth=TEETH)
    return float(peak), float(first), time.perf_counter() - t0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, nargs="+", default=[4, 6, 8])
    parser.add_argument("--meshes", type=int, default=8)
    parser.add_argument("--out", type=Path, default=HERE / "results" / "fhem_softening_strength.json")
    args = parser.parse_args()
    rows = []
    for cells in args.cells:
        for softening in (True, False):
            for kind in ("UCS", "BTS"):
                runs = np.array([strength(kind, cells, seed, softening) for seed in range(args.meshes)])
                peak = runs[:, 0]
                rows.append({"cells": cells, "law": "softening" if softening else "brittle", "test": kind,
                             "meshes": args.meshes, "mean": float(peak.mean()), "sd": float(peak.std(ddof=1)),
                             "cv": float(peak.std(ddof=1) / peak.mean()), "first_event": float(runs[:, 1].mean()),
                             "seconds": float(runs[:, 2].mean()), "strengths": peak.tolist()})
                r = rows[-1]
                print(f"{cells} cells, {r['law']}, {kind}: {r['mean'] / 1e6:.1f} +- {r['sd'] / 1e6:.1f} MPa "
                      f"(cv {r['cv']:.2f}; first event {r['first_event'] / 1e6:.1f}), {r['seconds']:.1f} s",
                      flush=True)
                args.out.write_text(json.dumps({"law": LAW, "E": E, "nu": NU, "alpha": ALPHA, "teeth": TEETH,
                                                "width": WIDTH, "rows": rows}, indent=1) + "\n")
    print("wrote", args.out)


if __name__ == "__main__":
    main()
