"""Benchmark: FHEM error against run time on the Kirsch plate (quarter plate, hole radius R).

For 2 to 16 cells per radius, every cell of :data:`jaxdem.elements.ELEMENTS`: compile time, median
cold run time of the jitted solve, and the rms error of ``sigma_xx`` on the
ligament interfaces beyond ``2 R`` against the P2 continuum of the same plate
(``tests/kirsch.py``, refined until converged). P2 FEM run times (mesh, assembly,
solve) for the same plate are listed for comparison; their error is that of the
peak stress against the finest FEM.

Writes ``results/fhem_kirsch.json`` and ``results/fhem_kirsch.png``.
Run: ``python benchmarks/bench_fhem_kirsch.py``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax
import numpy as np

import jaxdem  # noqa: F401  (float64)
from jaxdem.elements import ELEMENTS
from jaxdem.linalg.cholesky import clear_cache
from jaxdem.solve.fhem_static import solve_fhem_static

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
from plots import loglog_curves  # noqa: E402
from kirsch import S, fhem_kirsch, kirsch_fem  # noqa: E402


def fhem_run(per_radius, element, repeat, ref_refine):
    mesh, system, params, (index, points, half) = fhem_kirsch(per_radius, int(8 * per_radius / np.sqrt(3)), element)
    t0 = time.perf_counter()
    exe = jax.jit(lambda s, p: solve_fhem_static(s, p).interface_traction).lower(system, params).compile()
    compile_s = time.perf_counter() - t0
    times = []
    for _ in range(repeat):
        clear_cache()
        t0 = time.perf_counter()
        traction = jax.block_until_ready(exe(system, params))
        times.append(time.perf_counter() - t0)
    fem, _, _ = kirsch_fem(mesh.width, mesh.height, points, half, refine=ref_refine)
    away = points[:, 1] > 2.0
    error = float(np.sqrt(np.mean((np.asarray(traction)[index, 0][away] - fem[away]) ** 2)) / S)
    return {"method": f"fhem-{element}", "per_radius": per_radius, "cells": mesh.n_cells, "dof": 2 * system.n_nodes,
            "area_error": mesh.area_error, "compile_s": compile_s, "run_s": float(np.median(times)), "error": error}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--per-radius", type=int, nargs="+", default=[2, 4, 8, 16])
    parser.add_argument("--fem-refine", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--ref-refine", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    rows = [fhem_run(m, el, args.repeat, args.ref_refine) for el in ELEMENTS for m in args.per_radius]
    width = height = 8.0  # a plate of about the same size, 8 R
    scf_ref = kirsch_fem(width, height, np.zeros((0, 2)), 0.0, refine=args.ref_refine)[1]
    for refine in args.fem_refine:
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            _, scf, dof = kirsch_fem(width, height, np.zeros((0, 2)), 0.0, refine=refine)
            times.append(time.perf_counter() - t0)
        rows.append({"method": "fem-p2", "refine": refine, "dof": dof, "run_s": float(np.median(times)),
                     "error": abs(scf / scf_ref - 1.0), "scf": scf / S})
    print(f"{'method':>9} {'size':>5} {'dof':>7} {'compile s':>10} {'run s':>9} {'error':>10}")
    for row in rows:
        size = row.get("per_radius", row.get("refine"))
        print(f"{row['method']:>9} {size:>5} {row['dof']:>7} {row.get('compile_s', 0.0):>10.3f} "
              f"{row['run_s']:>9.4f} {row['error']:>10.3e}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "fhem_kirsch.json").write_text(json.dumps({"benchmark": "fhem_kirsch_error_vs_time",
                                                           "scf_reference": scf_ref / S, "rows": rows}, indent=2))
    curves = {m + (" (peak stress)" if m == "fem-p2" else " (ligament rms)"):
              [(r["run_s"], r["error"]) for r in rows if r["method"] == m] for m in [f"fhem-{e}" for e in ELEMENTS] + ["fem-p2"]}
    loglog_curves(curves, args.out / "fhem_kirsch.png", "run time [s] (median, compile excluded)", "relative error",
                  "Kirsch plate: error against run time")
    print(f"wrote {args.out / 'fhem_kirsch.json'} and fhem_kirsch.png")


if __name__ == "__main__":
    main()
