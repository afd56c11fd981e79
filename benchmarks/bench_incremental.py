"""Benchmark: the incremental solver on SPFC Brazilian discs (tests/fracture_cases.py).

1. Newton iterations and time per increment against the assembly size (7 to 19 disks
   across), smoothed law (w = 0.02) with Newton, against the hard law with the
   paper's secant iteration, in the same run; compile time separate.
2. Error against run time of the first-crack tensile strength: smoothed laws
   (w = 0.1 ... 0.001) and increments (20 ... 160) against the hard law on the finest
   path.

Writes ``results/incremental.json`` and ``results/incremental.png``.
Run: ``python benchmarks/bench_incremental.py``.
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
from jaxdem.solve.incremental import run_spfc

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE.parent / "tests"))
from fracture_cases import first_broken, spfc_brazilian  # noqa: E402


def timed(system, law, path, solver, repeat):
    t0 = time.perf_counter()
    r = jax.block_until_ready(run_spfc(system, law, path, solver=solver))
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = jax.block_until_ready(run_spfc(system, law, path, solver=solver))
        times.append(time.perf_counter() - t0)
    run = float(np.median(times))
    return r, max(first - run, 0.0), run


def strength(r, system, diameter):
    _, step = first_broken(r)
    load = -float(np.asarray(r.reaction)[step - 1, -1, 1])
    return 2 * load / (np.pi * diameter) / (1e-3 / 2.0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[7, 11, 15, 19])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    rows = []
    print(f"{'solver':>8} {'across':>6} {'disks':>6} {'compile s':>9} {'s/incr':>8} {'iter/incr':>9}")
    for across in args.sizes:
        system, law, path, _, diameter = spfc_brazilian(across, steps=60, squeeze=8e-3 * across)
        for solver, width in (("newton", 0.02), ("secant", 0.0)):
            law_w = _bonds_like(law, width)
            r, compile_s, run_s = timed(system, law_w, path, solver, args.repeat)
            steps = path.load.shape[0]
            row = {"solver": solver, "width": width, "across": across, "disks": system.n_disks,
                   "compile_s": compile_s, "s_per_increment": run_s / steps,
                   "iterations_per_increment": float(np.mean(np.asarray(r.iterations))),
                   "converged": bool(np.asarray(r.converged).all()), "strength": strength(r, system, diameter)}
            rows.append(row)
            print(f"{solver:>8} {across:>6} {system.n_disks:>6} {compile_s:>9.2f} {row['s_per_increment']:>8.4f} "
                  f"{row['iterations_per_increment']:>9.2f}")
    across = 11
    system, law, path, _, diameter = spfc_brazilian(across, steps=320, squeeze=8e-3 * across)
    reference = strength(run_spfc(system, _bonds_like(law, 0.0), path, solver="secant"), system, diameter)
    pareto = []
    print(f"reference first-crack strength (hard, 320 increments): {reference:.4f}")
    print(f"{'width':>7} {'steps':>6} {'run s':>8} {'error':>9}")
    for width in (1e-1, 1e-2, 1e-3):
        for steps in (20, 40, 80, 160):
            system, law, path, _, diameter = spfc_brazilian(across, steps=steps, squeeze=8e-3 * across)
            r, _, run_s = timed(system, _bonds_like(law, width), path, "newton", 1)
            error = abs(strength(r, system, diameter) / reference - 1.0)
            pareto.append({"width": width, "steps": steps, "run_s": run_s, "error": error})
            print(f"{width:>7.0e} {steps:>6} {run_s:>8.3f} {error:>9.2e}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "incremental.json").write_text(json.dumps(
        {"benchmark": "spfc_brazilian_incremental", "sizes": rows, "reference_strength": reference,
         "error_vs_time": pareto}, indent=2))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for solver in ("newton", "secant"):
        pts = [(r["disks"], r["s_per_increment"]) for r in rows if r["solver"] == solver]
        ax1.loglog(*zip(*pts), "o-", label=solver)
    ax1.set_xlabel("disks")
    ax1.set_ylabel("s per increment")
    ax1.legend()
    for width in (1e-1, 1e-2, 1e-3):
        pts = [(p["run_s"], max(p["error"], 1e-6)) for p in pareto if p["width"] == width]
        ax2.loglog(*zip(*pts), "o-", label=f"w = {width:g}")
    ax2.set_xlabel("run time [s]")
    ax2.set_ylabel("first-crack strength error")
    ax2.legend()
    fig.savefig(args.out / "incremental.png", dpi=120, bbox_inches="tight")
    print(f"wrote {args.out / 'incremental.json'} and incremental.png")


def _bonds_like(law, width):
    import equinox as eqx
    import jax.numpy as jnp

    return eqx.tree_at(lambda p: p.width, law, jnp.asarray(width, dtype=jnp.float64))


if __name__ == "__main__":
    main()
