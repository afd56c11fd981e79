"""Benchmark: the FHEM cells on the jagged block, and the cost of a cell.

1. **Jagged block** (``tests/jagged_block.py``: 10 rows of 6 whole hexagons, clamped and
   pulled through the vertical edges of its ends): every element (``"trefftz"``,
   ``"vem"`` at ``tau = 1/4, 1, 4``, ``"bem"``, ``"bem_equilibrated"``,
   ``"bem_projected"``) with ``n = 1, 2, 3`` boundary elements per edge: compile time,
   median cold run time (``jaxdem.studies.error_time.timed``) and the error of the mean pull against the P2 continuum of
   the same polygon (refined ``--ref-refine`` times and Richardson-extrapolated from
   the two finest meshes).
2. **Cost per cell**: the material-free parts of one cell shape (NumPy, once per
   shape) and the stiffness of ``--cells`` cells from them (jitted, vectorised, the
   work per call of a calibration step), per element.

Writes ``results/fhem_cells.json`` and the Pareto plot ``results/fhem_cells.png``.
Run: ``python benchmarks/bench_fhem_cells.py``. The cantilever and Kirsch cases are
``bench_fhem_error_time.py`` and ``bench_fhem_kirsch.py``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import jaxdem  # noqa: F401  (float64)
from jaxdem.elements import ELEMENTS, hexagon_boundary
from jaxdem.solve.fhem_static import solve_fhem_jit
from jaxdem.studies.error_time import timed

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
from plots import loglog_curves  # noqa: E402
from jagged_block import block_fem, fhem_block  # noqa: E402

CELLS = [("trefftz", 1.0), ("vem", 0.25), ("vem", 1.0), ("vem", 4.0), ("bem", 1.0), ("bem_equilibrated", 1.0),
         ("bem_projected", 1.0)]


def label(element, tau):
    return f"vem tau={tau:g}" if element == "vem" else element


def block_run(element, tau, n, repeat, reference):
    system, params, pull = fhem_block(element, n, tau)
    U, compile_s, run_s = timed(lambda: solve_fhem_jit(system, params).displacement, repeat)
    return {"method": label(element, tau), "n": n, "dof": 2 * system.n_nodes, "compile_s": compile_s,
            "run_s": run_s, "error": pull(U) / reference - 1.0}


def cell_cost(element, cells, repeat):
    """Seconds per shape for the parts and per cell for the stiffness (regular hexagon, n = 1)."""
    parts_of, stiffness, _ = ELEMENTS[element]
    t0 = time.perf_counter()
    for _ in range(repeat):
        parts = parts_of(hexagon_boundary(1))
    parts_s = (time.perf_counter() - t0) / repeat
    batch = {k: jnp.broadcast_to(jnp.asarray(v), (cells,) + np.shape(v)) for k, v in parts.items()}
    fn = jax.jit(jax.vmap(lambda p, nu: stiffness(p, 1.0, nu, 1.0), in_axes=(0, None)))
    t0 = time.perf_counter()
    jax.block_until_ready(fn(batch, 0.25))
    compile_s = time.perf_counter() - t0
    times = []
    for k in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(batch, 0.25 + 1e-3 * k))
        times.append(time.perf_counter() - t0)
    return {"element": element, "parts_per_shape_s": parts_s, "compile_s": compile_s,
            "stiffness_per_cell_s": float(np.median(times)) / cells}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--per-edge", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--ref-refine", type=int, default=5)
    parser.add_argument("--cells", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    fine, coarse = block_fem(args.ref_refine)[0], block_fem(args.ref_refine - 1)[0]
    previous = block_fem(args.ref_refine - 2)[0]
    order = np.log2(abs(coarse - previous) / abs(fine - coarse))
    reference = fine + (fine - coarse) / (2.0**order - 1.0)
    print(f"P2 reference: {fine:.8g} (refine {args.ref_refine}), observed order {order:.2f}, "
          f"extrapolated {reference:.8g}")
    rows = [block_run(e, tau, n, args.repeat, reference) for e, tau in CELLS for n in args.per_edge]
    print(f"{'cell':>18} {'n':>2} {'dof':>6} {'compile s':>10} {'run s':>8} {'error':>9}")
    for r in rows:
        print(f"{r['method']:>18} {r['n']:>2} {r['dof']:>6} {r['compile_s']:>10.2f} {r['run_s']:>8.4f} "
              f"{r['error']:>+9.3%}")
    cost = [cell_cost(e, args.cells, args.repeat) for e in ("trefftz", "vem", "bem", "bem_projected")]
    base = {c["element"]: c for c in cost}
    print(f"{'cell':>14} {'parts/shape ms':>15} {'K/cell us':>10} {'vs vem':>7} {'vs bem':>7}")
    for c in cost:
        c["vs_vem"] = c["stiffness_per_cell_s"] / base["vem"]["stiffness_per_cell_s"]
        c["vs_bem"] = c["stiffness_per_cell_s"] / base["bem"]["stiffness_per_cell_s"]
        print(f"{c['element']:>14} {1e3 * c['parts_per_shape_s']:>15.2f} {1e6 * c['stiffness_per_cell_s']:>10.2f} "
              f"{c['vs_vem']:>7.2f} {c['vs_bem']:>7.2f}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "fhem_cells.json").write_text(json.dumps(
        {"benchmark": "fhem_cells", "block_reference": reference, "reference_order": order, "block": rows,
         "cell_cost": cost}, indent=2))
    curves = {label(e, tau): [(r["run_s"], max(abs(r["error"]), 1e-6)) for r in rows if r["method"] == label(e, tau)]
              for e, tau in CELLS}
    loglog_curves(curves, args.out / "fhem_cells.png", "run time [s] (median, cold, compile excluded)",
                  "|relative error| of the mean pull", "Jagged block: error against run time (n = 1, 2, 3)")
    print(f"wrote {args.out / 'fhem_cells.json'} and fhem_cells.png")


if __name__ == "__main__":
    main()
