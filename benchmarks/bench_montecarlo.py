"""Benchmark: realisations per second of a Monte Carlo Brazilian strength study.

A lattice disc of ``--across`` disks (50: 2 139 disks, 6 417 DOFs) with Weibull bond
strengths, ``--steps`` bond breaks of sequentially linear analysis per realisation. In
the same run:

1. ``vmap`` chunks through :func:`jaxdem.stochastic.driver.run_study`, with the dense
   flexibility matrix shared by every realisation (the default);
2. a Python loop over the same jitted single-realisation function;
3. the study sharded over 2 forced host devices (a subprocess with ``XLA_FLAGS``);
4. ``vmap`` chunks with two sparse back-substitutions per break instead of the dense
   flexibility;
5. the reference: the damaged assembly refactorised at every break (a loop, few runs);
6. random packings per realisation: an ensemble of ``--ensemble-disks`` random discs
   (packings with a mechanism are named by the ensemble and left out), one factorisation
   per realisation.

Compile time, run time, realisations per second and XLA's memory for one chunk (per
realisation) are recorded. Writes ``results/montecarlo.json`` and ``results/montecarlo.png``.
Run: ``python benchmarks/bench_montecarlo.py`` (about 10 minutes at the default size).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import jax
import numpy as np

import jaxdem as jd
from calibration.lab.strength import brazilian_specimen, specimen_ensemble
from calibration.studies.strength_mc import ensemble_realisation, strength_realisation
from jaxdem.geometry.lattice import lattice_disc
from jaxdem.stochastic.driver import realisation_keys, run_study
from jaxdem.stochastic.fields import Weibull

HERE = Path(__file__).parent
BONDS = dict(kn=1.0, kt=0.25, tan_phi=0.5)


def distributions(m):
    return Weibull(m, 1.0), Weibull(m, 2.0)


def study_row(name, result, note=""):
    per = None if result.memory_bytes is None else result.memory_bytes / result.chunk
    row = {"mode": name, "realisations": result.computed, "chunk": result.chunk, "devices": result.devices,
           "compile_s": result.compile_s, "run_s": result.run_s, "rate": result.rate, "memory_per_realisation": per,
           "note": note}
    if "bracketed" in result.values:
        row["bracketed"] = float(np.mean(result.values["bracketed"]))
        row["strength_mean"] = float(np.mean(result.values["strength"]))
    return row


def sharded(args):
    """Mode 3, run in a subprocess with 2 host devices."""
    spec = brazilian_specimen(lattice_disc(args.across), steps=args.steps)
    realise, shared = strength_realisation(spec, BONDS["kn"], BONDS["kt"], *distributions(args.modulus),
                                           BONDS["tan_phi"])
    result = run_study(realise, args.n, chunk=args.chunk, shared=shared, devices="all", progress=False)
    print(json.dumps(study_row("sharded, 2 host devices", result)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--across", type=int, default=50)
    parser.add_argument("--steps", type=int, default=64)
    parser.add_argument("--modulus", type=float, default=8.0)
    parser.add_argument("--n", type=int, default=64)
    parser.add_argument("--chunk", type=int, default=8)
    parser.add_argument("--ensemble-disks", type=int, default=500)
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--sharded", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.sharded:
        return sharded(args)

    packing = lattice_disc(args.across)
    spec = brazilian_specimen(packing, steps=args.steps)
    dists = distributions(args.modulus)
    rows, info = [], {"disks": packing.n, "dof": spec.system.n_dof, "bonds": spec.n_bonds, "steps": args.steps,
                      "modulus": args.modulus, "cpu_cores": os.cpu_count()}
    t0 = time.perf_counter()
    realise, shared = strength_realisation(spec, BONDS["kn"], BONDS["kt"], *dists, BONDS["tan_phi"])
    jax.block_until_ready(shared)
    info["flexibility_s"] = time.perf_counter() - t0
    info["flexibility_bytes"] = int(shared[-1].nbytes)
    print(f"{packing.n} disks, {spec.system.n_dof} DOFs; flexibility {info['flexibility_s']:.1f} s, "
          f"{info['flexibility_bytes'] / 1e6:.0f} MB")

    rows.append(study_row("vmap, dense flexibility", run_study(realise, args.n, chunk=args.chunk, shared=shared,
                                                               progress=False)))

    keys = realisation_keys(0, args.n)
    one = jax.jit(realise)
    t0 = time.perf_counter()
    jax.block_until_ready(one(keys[0], *shared))
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for k in keys:
        jax.block_until_ready(one(k, *shared))
    run_s = time.perf_counter() - t0
    rows.append({"mode": "Python loop, dense flexibility", "realisations": args.n, "chunk": 1, "devices": 1,
                 "compile_s": compile_s, "run_s": run_s, "rate": args.n / run_s, "memory_per_realisation": None})

    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2")
    out = subprocess.run([sys.executable, __file__, "--sharded", "--across", str(args.across), "--steps",
                          str(args.steps), "--modulus", str(args.modulus), "--n", str(args.n), "--chunk",
                          str(args.chunk)], env=env, capture_output=True, text=True, check=True).stdout
    rows.append(json.loads(out.strip().splitlines()[-1]))

    sparse, on = strength_realisation(spec, BONDS["kn"], BONDS["kt"], *dists, BONDS["tan_phi"], solver="low_rank")
    rows.append(study_row("vmap, back-substitutions", run_study(sparse, args.n, chunk=args.chunk, shared=on,
                                                                progress=False)))

    refactor, on = strength_realisation(spec, BONDS["kn"], BONDS["kt"], *dists, BONDS["tan_phi"], solver="refactor")
    few = max(2, args.n // 16)
    rows.append(study_row("reference: refactor every break", run_study(refactor, few, chunk=1, shared=on,
                                                                       progress=False)))

    packings = [jd.geometry.random_disc(args.ensemble_disks, seed=s, bond_gap=0.15) for s in range(args.n // 4)]
    while True:
        try:
            ensemble = specimen_ensemble(packings, "brazilian", bond_gap=0.15, steps=args.steps)
            break
        except jd.errors.JaxdemError as exc:  # "packing i: ..."
            packings.pop(int(str(exc).split(":")[0].split()[-1]))
    per_packing, on = ensemble_realisation(BONDS["kn"], BONDS["kt"], *dists, BONDS["tan_phi"])
    rows.append(study_row("random packing per realisation (vmap)", run_study(
        per_packing, len(packings), chunk=args.chunk, batched=(ensemble,), shared=on, progress=False),
        note=f"{int(np.mean([p.n for p in packings]))} disks on average"))

    print(f"{'mode':>40} {'compile s':>9} {'real/s':>8} {'MB/real':>8} {'bracketed':>9}")
    for r in rows:
        mem = "" if r.get("memory_per_realisation") is None else f"{r['memory_per_realisation'] / 1e6:.1f}"
        print(f"{r['mode']:>40} {r['compile_s']:9.1f} {r['rate']:8.2f} {mem:>8} {r.get('bracketed', ''):>9}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "montecarlo.json").write_text(json.dumps({"info": info, "rows": rows}, indent=1))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.barh([r["mode"] for r in rows], [r["rate"] for r in rows])
    ax.axvline(10.0, color="k", ls="--", lw=1, label="target 10 / s")
    ax.set_xscale("log")
    ax.set_xlabel(f"realisations per second ({packing.n}-disk Brazilian, {args.steps} breaks, 2 cores)")
    ax.legend()
    fig.savefig(args.out / "montecarlo.png", dpi=120, bbox_inches="tight")
    plt.close(fig)


if __name__ == "__main__":
    main()
