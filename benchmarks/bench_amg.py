"""Benchmark: smoothed-aggregation AMG (``method="amg"``) against CHOLMOD on the same matrices.

SPFC with rotations, 10^4 to 10^6 DOF, two families:

- ``lattice``: a triangular lattice between platens (``bench_spfc_solve.py``'s problem);
- ``random``: the shipped random periodic cell of 3 000 bonded disks tiled ``k x k``
  (:func:`tiled_random`), clamped at the bottom, pressed at the top.

Every (family, size, method) runs in a fresh child process, so that its peak memory
(``ru_maxrss`` above the level after the problem is built) and its cold timings are its
own. Measured per case:

- host level, on the reduced matrix the solve sees: AMG set-up time, PCG time and
  iterations, levels and operator complexity; CHOLMOD (cholespy) factor + solve;
- ``--methods amg_jax``: the JAX V-cycle CG (the GPU path) on CPU, its hierarchy
  attached once (``setup_s``);
- jaxdem, jitted: compile time, forward solve (cold: no cached factor or hierarchy),
  forward + reverse-mode gradient of a gauge w.r.t. every contact ``k_n`` (cold), and
  for AMG the same again with the hierarchy kept (a calibration step, a realisation);
- the AMG answer against CHOLMOD's (relative difference of the displacements) and the
  equilibrium residual.

Growth exponents ``t ~ N^p`` are fitted over N >= 10^4. Results: ``results/amg.json``
and ``results/amg.png``. Run: ``python benchmarks/bench_amg.py`` (``--quick`` for two
small sizes).
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
LATTICE = [58, 100, 183, 317, 448, 577]  # disks across: 1e4 ... 1e6 DOF
RANDOM = [1, 2, 4, 6, 11]  # tiles of the 3 000-disk cell across: 1e4 ... 1e6 DOF
METHODS = ("cholesky", "amg")


def problem(family, size):
    """SPFC system and parameters: the top platen pressed down by 1e-6 mean radii."""
    import jaxdem as jd

    if family == "lattice":
        packing = jd.triangular_packing(size, size, radius=1e-3)
        topo = jd.detect_contacts(packing, [jd.platen(packing, "bottom"), jd.platen(packing, "top")])
        system = jd.spfc_system(topo)
        prescribed = np.zeros((system.n_bodies, 3))
        prescribed[-1, 1] = -1e-6 * system.length
    else:
        topo, fixed, top = tiled_random(size)
        system = jd.spfc_system(topo, fixed=fixed)
        prescribed = np.zeros((system.n_bodies, 3))
        prescribed[top, 1] = -1e-6 * system.length
    return system, jd.spfc_params(system, 1e9, 2.5e8, prescribed=prescribed)


def tiled_random(k):
    """The shipped random periodic cell of ~3 000 bonded disks (the main job's material,
    no mechanisms) tiled ``k x k``: a random contact network of ``~9 000 k^2`` DOF without
    regenerating a packing. The disks of the bottom band (two mean radii) are clamped,
    those of the top band pressed down; disks left with fewer than 3 bonds at the open
    sides are dropped. Returns ``(topology, fixed mask, top-band disk indices)``."""
    import jaxdem as jd

    cell = jd.geometry.load_specimen(HERE.parent / "calibration/examples/granite/packings"
                                     / "cell-n3000-gap0.15-phi0.82-seed0.npz")
    x, r, (w, h) = cell.packing.x, cell.packing.r, cell.box[2:]
    shifts = np.array([(i * w, j * h) for i in range(k) for j in range(k)])
    packing = jd.Packing((x[None] + shifts[:, None]).reshape(-1, 2), np.tile(r, len(shifts)))
    packing = jd.geometry.remove_floating(packing, 0.15, 3)
    topo = jd.detect_contacts(packing, contact_tol=0.15)
    y, band = packing.x[:, 1], 2.0 * float(np.mean(packing.r))
    fixed = np.zeros((packing.n, 3), dtype=bool)
    bottom, top = y < y.min() + band, y > y.max() - band
    fixed[bottom | top] = True
    return topo, fixed, np.flatnonzero(top)


def rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_case(family, size, method, out):
    """One case in this process (the child); writes its row and displacements to ``out``."""
    import jax
    import jax.numpy as jnp

    import jaxdem as jd
    from jaxdem.solve import amg, cholesky
    from jaxdem.solve.static import reduce_to_free, scaled_problem, solve_static

    t0 = time.perf_counter()
    system, params = problem(family, size)
    row = {"family": family, "size": size, "method": method, "dof": system.n_dof, "nnz": system.pattern.nnz,
           "build_s": time.perf_counter() - t0}
    base = rss_mb()
    prob = scaled_problem(system, params)
    values = reduce_to_free(system.pattern, prob.values, system.free)
    A = system.pattern.to_scipy(values).tocsr()
    b = np.asarray(jnp.where(system.free, prob.load - system.pattern.matvec(prob.values, prob.u_presc), prob.u_presc))
    if method == "amg_jax":
        t0 = time.perf_counter()
        system = amg.attach_amg(system, params)
        row["setup_s"] = time.perf_counter() - t0
    elif method == "amg":
        t0 = time.perf_counter()
        cycle = amg.VCycle(amg.setup_hierarchy(A, np.asarray(system.pattern.near_null), system.pattern.block))
        row["setup_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        _, row["iterations"], row["converged"] = amg._pcg(cycle, A, b, amg.default_tol(values.dtype), 1000)
        row["pcg_s"] = time.perf_counter() - t0
        row["levels"], row["operator_complexity"] = len(cycle.levels) + 1, cycle.operator_complexity
        del cycle
    else:
        rows_, cols_ = np.asarray(system.pattern.rows), np.asarray(system.pattern.cols)
        t0 = time.perf_counter()
        cholesky._solve_columns(rows_, cols_, np.asarray(values), b[:, None])
        row["factor_solve_s"] = time.perf_counter() - t0
        cholesky.clear_cache()
    del A
    clear = cholesky.clear_cache if method == "cholesky" else amg.clear_cache

    fwd = jax.jit(lambda s, p: solve_static(s, p, method))
    t0 = time.perf_counter()
    exe = fwd.lower(system, params).compile()
    row["compile_s"] = time.perf_counter() - t0
    clear()
    t0 = time.perf_counter()
    sol = jax.block_until_ready(exe(system, params))
    row["forward_s"] = time.perf_counter() - t0
    row["residual"] = float(sol.residual)
    U = np.asarray(sol.displacement)
    weights = jnp.linspace(-1.0, 1.0, U.size).reshape(U.shape)

    def gauge(kn, s, p):
        q = jd.spfc_params(s, kn, p.kt, prescribed=p.prescribed)
        return jnp.sum(weights * solve_static(s, q, method).displacement)

    grad = jax.jit(jax.value_and_grad(gauge)).lower(params.kn, system, params).compile()
    clear()
    t0 = time.perf_counter()
    jax.block_until_ready(grad(params.kn, system, params))
    row["forward_grad_s"] = time.perf_counter() - t0
    if method != "cholesky":  # the hierarchy kept (host) or attached (device)
        t0 = time.perf_counter()
        jax.block_until_ready(grad(params.kn * 1.01, system, params))
        row["forward_grad_warm_s"] = time.perf_counter() - t0
        row["setups"], row["reused"] = amg.stats["setups"], amg.stats["reused"]
    row["peak_rss_above_problem_mb"] = rss_mb() - base
    np.save(out.with_suffix(".npy"), U)
    out.write_text(json.dumps(row))


def child(family, size, method):
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "row.json"
        subprocess.run([sys.executable, __file__, "--case", family, str(size), method, str(out)], check=True)
        return json.loads(out.read_text()), np.load(out.with_suffix(".npy"))


def growth(rows, key):
    pts = [(r["dof"], r[key]) for r in rows if r.get(key) and r["dof"] >= 1e4]
    if len(pts) < 2:
        return None
    return float(np.polyfit(np.log([p[0] for p in pts]), np.log([p[1] for p in pts]), 1)[0])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--case", nargs=4, help=argparse.SUPPRESS)
    parser.add_argument("--lattice", type=int, nargs="*", default=LATTICE)
    parser.add_argument("--random", type=int, nargs="*", default=RANDOM)
    parser.add_argument("--cholesky-max", type=float, default=1.1e6, help="largest DOF for the CHOLMOD runs")
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS + ("amg_jax",))
    parser.add_argument("--tag", default="", help="suffix of the output files")
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    if args.case:
        family, size, method, out = args.case
        return run_case(family, int(size), method, Path(out))
    if args.quick:
        args.lattice, args.random = [58, 100], [1, 2]
    rows = []
    cols = ["dof", "setup_s", "pcg_s", "iterations", "factor_solve_s", "forward_s", "forward_grad_s",
            "forward_grad_warm_s", "peak_rss_above_problem_mb", "amg_vs_cholmod"]
    print(f"{'family':>8} {'method':>9} " + " ".join(f"{c[:13]:>13}" for c in cols))
    for family, sizes in (("lattice", args.lattice), ("random", args.random)):
        for size in sizes:
            found = {}
            for method in args.methods:
                if method == "cholesky" and found and next(iter(found.values()))[0]["dof"] > args.cholesky_max:
                    continue
                found[method] = child(family, size, method)
            for method in ("amg", "amg_jax"):
                if "cholesky" in found and method in found:
                    (row, U), (ref_row, ref) = found[method], found["cholesky"]
                    row["amg_vs_cholmod"] = float(np.linalg.norm(U - ref) / np.linalg.norm(ref))
                    row["forward_over_cholmod"] = row["forward_s"] / ref_row["forward_s"]
                    row["grad_over_cholmod"] = row["forward_grad_s"] / ref_row["forward_grad_s"]
            for method, (row, _) in found.items():
                rows.append(row)
                print(f"{family:>8} {method:>9} " + " ".join(
                    f"{row.get(c) if row.get(c) is not None else float('nan'):13.4g}" for c in cols), flush=True)
    exponents = {f"{family}/{method}/{key}": growth([r for r in rows if r["family"] == family and r["method"] == method], key)
                 for family in ("lattice", "random") for method in args.methods
                 for key in ("forward_s", "forward_grad_s", "setup_s", "pcg_s", "factor_solve_s")}
    exponents = {k: v for k, v in exponents.items() if v is not None}
    print("growth exponents (t ~ N^p, N >= 1e4):", json.dumps(exponents, indent=1))
    import jax

    result = {"benchmark": "amg_vs_cholmod_spfc",
              "machine": {"platform": platform.platform(), "processor": platform.processor(), "jax": jax.__version__},
              "rows": rows, "growth_exponents": exponents}
    args.out.mkdir(parents=True, exist_ok=True)
    name = f"amg{'_' + args.tag if args.tag else ''}"
    (args.out / f"{name}.json").write_text(json.dumps(result, indent=2))
    plot(rows, args.out / f"{name}.png")
    print(f"wrote {args.out / name}.json and {name}.png")


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    for ax, family in zip(axes, ("lattice", "random")):
        for method, key, label in [("cholesky", "forward_s", "CHOLMOD forward"),
                                   ("cholesky", "forward_grad_s", "CHOLMOD forward + gradient"),
                                   ("amg", "forward_s", "AMG forward (with set-up)"),
                                   ("amg", "forward_grad_s", "AMG forward + gradient (with set-up)"),
                                   ("amg", "forward_grad_warm_s", "AMG forward + gradient (hierarchy kept)"),
                                   ("amg", "setup_s", "AMG set-up alone"),
                                   ("amg_jax", "forward_grad_warm_s", "JAX V-cycle CG forward + gradient")]:
            pts = [(r["dof"], r[key]) for r in rows if r["family"] == family and r["method"] == method and r.get(key)]
            if pts:
                ax.loglog(*zip(*pts), "o-" if method == "amg" else "s--", label=label)
        ax.set_title(f"SPFC with rotations, {family}")
        ax.set_xlabel("DOF")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("time [s], 2 cores")
    axes[0].legend(fontsize=8)
    fig.savefig(path, dpi=120, bbox_inches="tight")


if __name__ == "__main__":
    main()
