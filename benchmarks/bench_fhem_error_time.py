"""Benchmark: FHEM error against run time (the user's request), cantilever in plane strain.

Cantilever ``16 sqrt(3) x 6`` (clamped at ``x = 0``, uniform end shear), mean tip
deflection. Compared in the same run:

- FHEM with every cell of :data:`jaxdem.elements.ELEMENTS` (hybrid-Trefftz, VEM at the
  default ``tau``, the paper's BEM cell and its consistent variants), 4 to 32 rows of cells through
  the depth: compile time and median run time of the jitted solve;
- P2 finite elements (scikit-fem) on refined meshes, the continuum reference;
  the finest one (``--ref-refine``) defines the error of all the others.

Writes ``results/fhem_error_time.json`` and a Pareto plot
``results/fhem_error_time.png``. Run: ``python benchmarks/bench_fhem_error_time.py``.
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
from cantilever import E, HEIGHT, LENGTH, NU, TRACTION, cantilever_fem, cantilever_tip, fhem_cantilever  # noqa: E402


def fhem_run(rows, element, repeat):
    system, params, tip = fhem_cantilever(rows, element)
    t0 = time.perf_counter()
    exe = jax.jit(lambda s, p: solve_fhem_static(s, p).displacement).lower(system, params).compile()
    compile_s = time.perf_counter() - t0
    times = []
    for _ in range(repeat):
        clear_cache()  # cold solves: every run factorises
        t0 = time.perf_counter()
        U = jax.block_until_ready(exe(system, params))
        times.append(time.perf_counter() - t0)
    return {"method": f"fhem-{element}", "rows": rows, "cells": int(sum(d.shape[0] for d in system.group_dofs)),
            "dof": 2 * system.n_nodes, "compile_s": compile_s, "run_s": float(np.median(times)), "tip": tip(U)}


def fem_run(refine, repeat):
    """P2 FEM: mesh, assembly and sparse solve all timed (SciPy's default direct solver)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        tip, dof = cantilever_fem(LENGTH, HEIGHT, E, NU, TRACTION, refine=refine)
        times.append(time.perf_counter() - t0)
    return {"method": "fem-p2", "refine": refine, "dof": dof, "run_s": float(np.median(times)), "tip": tip}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rows", type=int, nargs="+", default=[4, 8, 16, 32])
    parser.add_argument("--fem-refine", type=int, nargs="+", default=[2, 3, 4])
    parser.add_argument("--ref-refine", type=int, default=5)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    reference = cantilever_tip(LENGTH, HEIGHT, E, NU, TRACTION, refine=args.ref_refine)
    rows = [fem_run(r, args.repeat) for r in args.fem_refine]
    rows += [fhem_run(r, el, args.repeat) for el in ELEMENTS for r in args.rows]
    print(f"reference tip deflection (P2, refine {args.ref_refine}): {reference:.6f}")
    print(f"{'method':>9} {'size':>6} {'dof':>7} {'compile s':>10} {'run s':>9} {'error':>10}")
    for row in rows:
        row["error"] = abs(row["tip"] / reference - 1.0)
        size = row.get("rows", row.get("refine"))
        print(f"{row['method']:>9} {size:>6} {row.get('dof', 0):>7} {row.get('compile_s', 0.0):>10.3f} "
              f"{row['run_s']:>9.4f} {row['error']:>10.3e}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "fhem_error_time.json").write_text(json.dumps(
        {"benchmark": "fhem_cantilever_error_vs_time", "reference_tip": reference, "rows": rows}, indent=2))
    curves = {m: [(r["run_s"], r["error"]) for r in rows if r["method"] == m] for m in ["fem-p2"] + [f"fhem-{e}" for e in ELEMENTS]}
    loglog_curves(curves, args.out / "fhem_error_time.png", "run time [s] (median, compile excluded)",
                  "relative error of the tip deflection", "Cantilever: error against run time")
    print(f"wrote {args.out / 'fhem_error_time.json'} and fhem_error_time.png")


if __name__ == "__main__":
    main()
