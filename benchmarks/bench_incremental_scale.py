"""Benchmark: incremental runs at scale, time per increment against the linear solver.

On the random specimens of ``bench_amg.py`` (the shipped 3 000-disk periodic cell tiled
``k x k``, clamped at the bottom, pressed at the top), up to ~27 000 disks, 8
displacement increments into cracking, two solvers:

- ``secant``: the paper's secant iteration with the hard brittle law (tension cut-off,
  Mohr-Coulomb, residual friction). Its secant stiffness is symmetric positive
  definite, so its solves may use KLU (``linear="direct"``, the solver before this
  benchmark), CHOLMOD or AMG (the hierarchy kept across iterations and increments
  while it serves); the tangent predictor uses KLU, or GMRES on the AMG hierarchy with
  ``"amg"``.
- ``newton``: Newton on the smoothed law (band ``WIDTH``); its tangent is
  non-symmetric (friction), so KLU or AMG's GMRES (``"amg"``) solve it.

Compile time is separate; the answers are compared (largest DOF difference to KLU's,
relative).

Writes ``results/incremental_scale.json`` (rows of cases not rerun are kept). Run:
``python benchmarks/bench_incremental_scale.py [--solvers secant] [--tiles 1 2 3]``.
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

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from bench_amg import tiled_random  # noqa: E402

import jaxdem as jd  # noqa: E402
from jaxdem.contact.bond import bond_params  # noqa: E402
from jaxdem.linalg import amg  # noqa: E402
from jaxdem.solve.incremental import LoadPath, run_spfc  # noqa: E402

STEPS = 8
WIDTH = 0.05  # the smoothed law's band (Newton)


def specimen(k, width=0.0):
    topo, fixed, top = tiled_random(k)
    system = jd.spfc_system(topo, fixed=fixed)
    height = float(np.ptp(np.asarray(system.centre)[:, 1]))
    presc = np.zeros((STEPS, system.n_bodies, 3))
    presc[:, top, 1] = -np.linspace(1.0, STEPS, STEPS)[:, None] * 2.5e-4 * height
    law = bond_params(system.n_contacts, kn=1.0, kt=0.25, tensile=2e-3, cohesion=4e-3, tan_phi=0.5, width=width)
    return system, law, LoadPath(jnp.zeros_like(jnp.asarray(presc)), jnp.asarray(presc))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tiles", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--linear", nargs="+", default=["direct", "cholesky", "amg"])
    parser.add_argument("--solvers", nargs="+", default=["secant", "newton"], choices=["secant", "newton"])
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    store = args.out / "incremental_scale.json"
    rerun = {(k, solver, linear) for k in args.tiles for solver in args.solvers for linear in args.linear}
    rows = [r for r in (json.loads(store.read_text())["rows"] if store.exists() else [])
            if (r["tiles"], r["solver"], r["linear"]) not in rerun]  # rows not rerun are kept
    print(f"{'disks':>7} {'dof':>7} {'solver':>7} {'linear':>9} {'compile s':>9} {'s/incr':>8} {'iter/incr':>9} "
          f"{'vs KLU':>9}")
    for k, solver in ((k, solver) for k in args.tiles for solver in args.solvers):
        system, law, path = specimen(k, WIDTH if solver == "newton" else 0.0)
        reference = None
        for linear in args.linear:
            if solver == "newton" and linear == "cholesky":
                continue  # the tangent is non-symmetric
            run = jax.jit(lambda s, l, p, m=linear, v=solver: run_spfc(s, l, p, solver=v, linear=m))
            t0 = time.perf_counter()
            exe = run.lower(system, law, path).compile()
            compile_s = time.perf_counter() - t0
            amg.clear_cache()
            t0 = time.perf_counter()
            r = jax.block_until_ready(exe(system, law, path))
            run_s = time.perf_counter() - t0
            U = np.asarray(r.U)
            reference = U if reference is None else reference
            row = {"tiles": k, "disks": system.n_disks, "dof": system.n_dof, "solver": solver, "linear": linear,
                   "compile_s": compile_s,
                   "s_per_increment": run_s / STEPS, "iterations_per_increment": float(np.mean(np.asarray(r.iterations))),
                   "converged": bool(np.asarray(r.converged).all()),
                   "broken_bonds": int(np.sum(np.asarray(r.intact)[-1] < 0.5)),
                   "vs_klu": float(np.abs(U - reference).max() / np.abs(reference).max())}
            if linear == "amg":
                row["amg_setups"] = amg.stats["setups"]
                row["amg_solves"] = amg.stats["solves"]
            rows.append(row)
            print(f"{row['disks']:>7} {row['dof']:>7} {solver:>7} {linear:>9} {compile_s:>9.2f} "
                  f"{row['s_per_increment']:>8.3f} "
                  f"{row['iterations_per_increment']:>9.1f} {row['vs_klu']:>9.1e}", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    rows.sort(key=lambda r: (r["tiles"], r["solver"] == "newton"))
    store.write_text(json.dumps({"benchmark": "incremental_at_scale", "steps": STEPS, "newton_width": WIDTH,
                                "rows": rows}, indent=2))
    print(f"wrote {store}")


if __name__ == "__main__":
    main()
