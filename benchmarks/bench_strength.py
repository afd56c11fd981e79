"""Benchmark: exact brittle strength tests against today's smoothed path.

For UCS rectangles and Brazilian discs of the main job's material (the shipped specimens
of ``calibration/examples/granite/packings``, seed 0 and the eight-seed ensembles), at
the main job's springs and bonds, in the same run:

- ``sla``: :class:`calibration.lab.strength.StrengthEnsemble` (the saw-tooth search
  with Coulomb friction on closed cracks, peak and gradient from one solve): UCS + BTS
  and their Jacobian in the five law parameters, one packing and the eight-packing
  ensemble (the mean's Jacobian); compile time separate, run time the median of
  ``--repeat``;
- ``smoothed``: today's :class:`calibration.lab.virtual_lab.PlatenEnsemble` (incremental
  Newton, smoothed bonds ``w = 0.05``, platen path located first, untimed), the same
  Jacobian, one packing, up to ``--reference-max`` disks;
- ``hard``: the incremental hard law (``w = 0``, the paper's secant iteration) on a path
  resolved to 0.2 % of the peak strain, value only, up to ``--exact-max`` disks: the
  reference the SLA's exactness is measured against (its own error is one increment).

Writes ``results/strength.json`` and ``results/strength.png`` (run time against disks).
Run: ``python benchmarks/bench_strength.py [--sizes 120 500 1000 2000 4000]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import jaxdem  # noqa: F401  (float64)
from calibration.lab.material import Material
from calibration.lab.strength import StrengthEnsemble
from calibration.lab.virtual_lab import PlatenEnsemble, brazilian_test, uniaxial_test
from jaxdem.solve import brittle_peak
from jaxdem.linalg import cholesky
from jaxdem.studies import error_time

HERE = Path(__file__).parent
LAW = (9.242e10, 3.202e10, 4.8e5, 8.4e5, 0.5)  # the main job's springs and bonds (N/m, N/m, N, N, -)
TESTS = (("UCS", "rectangle", "uniaxial", uniaxial_test), ("BTS", "disc", "brazilian", brazilian_test))


def cold():
    """Every run cold: no cached factor or search (within one run the value and the
    Jacobian share the search, as in a fit step)."""
    brittle_peak.clear_cache()
    cholesky.clear_cache()


def sla_row(material, n, seeds, repeat):
    ensembles = [StrengthEnsemble(material.strength_specimens(kind, n, seeds)[0], name, material.bond_gap)
                 for _, kind, name, _ in TESTS]
    jac = jax.jit(jax.jacrev(lambda p: jnp.stack([jnp.mean(e(*p)) for e in ensembles])))
    p = jnp.asarray(LAW)
    value, compile_s, run_s = error_time.timed(lambda: (jnp.stack([jnp.mean(e(*p)) for e in ensembles]), jac(p)),
                                               repeat, clear=cold)
    info = [e.info(*p) for e in ensembles]
    return {"value": np.asarray(value[0]).tolist(), "compile_s": compile_s, "run_s": run_s,
            "breaks_to_peak": [np.asarray(i.breaks).tolist() for i in info],
            "bracketed": bool(all(np.asarray(i.bracketed).all() for i in info)),
            "settled": bool(all(np.asarray(i.settled).all() for i in info))}


def smoothed_row(material, n, repeat):
    ensembles = [PlatenEnsemble(material.strength_specimens(kind, n, (0,))[0], make, material.bond_gap, width=0.05,
                                resolution=0.01).locate(*LAW) for _, kind, _, make in TESTS]
    fn = jax.jit(lambda p: jnp.stack([jnp.mean(e.strengths(*p)) for e in ensembles]))
    jac = jax.jit(jax.jacrev(fn))
    p = jnp.asarray(LAW)
    value, compile_s, run_s = error_time.timed(lambda: (fn(p), jac(p)), repeat, clear=cold)
    return {"value": np.asarray(value[0]).tolist(), "compile_s": compile_s, "run_s": run_s}


def hard_row(material, n):
    values, seconds = [], 0.0
    for _, kind, _, make in TESTS:
        (specimen,), _ = material.strength_specimens(kind, n, (0,))
        t0 = time.perf_counter()
        test = make(specimen, width=0.0, bond_gap=material.bond_gap, resolution=0.002).locate(*LAW)
        result = test(*LAW)
        values.append(float(test.strength(result)))
        seconds += time.perf_counter() - t0
        if not test.bracketed(result):
            raise RuntimeError(f"hard-law reference of {n} disks not bracketed")
    return {"value": values, "run_s": seconds}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[120, 500, 1000, 2000, 4000])
    parser.add_argument("--reference-max", type=int, default=1000)
    parser.add_argument("--exact-max", type=int, default=250)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    material = Material()
    rows = []
    print(f"{'disks':>6} {'path':>16} {'compile s':>9} {'run s':>8} {'UCS (N/m)':>11} {'BTS (N/m)':>11}")
    for n in args.sizes:
        row = {"disks": n, "sla_one": sla_row(material, n, (0,), args.repeat),
               "sla_ensemble": sla_row(material, n, material.seeds, args.repeat)}
        if n <= args.reference_max:
            row["smoothed_one"] = smoothed_row(material, n, 1)
        if n <= args.exact_max:
            row["hard_one"] = hard_row(material, n)
        rows.append(row)
        for path in ("sla_one", "sla_ensemble", "smoothed_one", "hard_one"):
            if path in row:
                r = row[path]
                print(f"{n:>6} {path:>16} {r.get('compile_s', float('nan')):>9.2f} {r['run_s']:>8.3f} "
                      f"{r['value'][0]:>11.4e} {r['value'][1]:>11.4e}", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "strength.json").write_text(json.dumps({"benchmark": "brittle_strength", "law": LAW, "rows": rows},
                                                       indent=2))
    from plots import loglog_curves

    labels = {"sla_one": "SLA + gradient, 1 packing", "sla_ensemble": "SLA + gradient, 8 packings",
              "smoothed_one": "smoothed incremental + gradient, 1 packing", "hard_one": "hard incremental, value only"}
    curves = {label: [(r["disks"], r[path]["run_s"]) for r in rows if path in r] for path, label in labels.items()}
    loglog_curves({k: v for k, v in curves.items() if v}, args.out / "strength.png", "disks per specimen",
                  "run time, UCS + BTS [s]", "Strength tests: run time (compile excluded)")
    print(f"wrote {args.out / 'strength.json'} and strength.png")


if __name__ == "__main__":
    main()
