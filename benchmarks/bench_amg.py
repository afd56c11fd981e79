"""Benchmark: the linear solvers of a static solve on the same matrices, and the cost model of ``"auto"``.

``cholesky`` (CHOLMOD through cholespy), ``amg`` (smoothed-aggregation AMG) and ``auto``
(:func:`jaxdem.linalg.linear.default_method`) from 10^3 to 10^6 DOF, three families:

- ``lattice``: SPFC with rotations, a triangular lattice between platens
  (``bench_spfc_solve.py``'s problem);
- ``random``: SPFC with rotations, the shipped random periodic cell of 3 000 bonded disks
  tiled ``k x k`` (:func:`tiled_random`), clamped at the bottom, pressed at the top;
- ``fhem``: a square block of hexagonal Trefftz cells, clamped at the bottom, pressed at
  the top (:func:`fhem_problem`).

With scikit-sparse installed (the ``bench`` extra) each cholespy row also times CHOLMOD
on the same matrix with its default policy and with supernodal AMD alone: cholespy runs
CHOLMOD with postordering off, which costs its supernodes.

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

Growth exponents ``t ~ N^p`` are fitted over N >= 10^4, and per family the cost model
(:func:`cost_model`) that ``"auto"`` reads. Results: ``results/amg.json`` and
``results/amg.png``. Run: ``python benchmarks/bench_amg.py`` (``--quick`` for two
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
LATTICE = [18, 32, 58, 100, 183, 317, 448, 577]  # disks across: 1e3 ... 1e6 DOF
RANDOM = [1, 2, 4, 6, 11]  # tiles of the 3 000-disk cell across: 1e4 ... 1e6 DOF
FHEM = [12, 24, 48, 96, 192, 384]  # hexagons across a square block: 1e3 ... 1e6 DOF (Trefftz cells)
METHODS = ("cholesky", "amg", "auto")


def problem(family, size):
    """SPFC system and parameters: the top platen pressed down by 1e-6 mean radii."""
    import jaxdem as jd

    if family == "fhem":
        return fhem_problem(size)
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


def fhem_problem(cells):
    """A square block of ``cells`` hexagons across (Trefftz cells, plane strain, granite's
    E and nu): the bottom face clamped, the top face pressed down by ``1e-6 a``."""
    from jaxdem.geometry.honeycomb import honeycomb_rectangle
    from jaxdem.models.fhem import edge_nodes, fhem_params, fhem_system

    rows = max(1, int(round(cells * np.sqrt(3.0) / 1.5)))
    mesh = honeycomb_rectangle(cells, rows, 1.0)
    nodes = mesh.edge_cell.size
    fixed = np.zeros((nodes, 2), dtype=bool)
    bottom, top = (edge_nodes(mesh.external[mesh.face == f], 1) for f in ("bottom", "top"))
    fixed[bottom] = True
    fixed[top, 1] = True
    system = fhem_system(mesh, "trefftz", fixed=fixed)
    prescribed = np.zeros((nodes, 2))
    prescribed[top, 1] = -1e-6
    return system, fhem_params(system, 69e9, 0.26, prescribed=prescribed)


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
    from jaxdem.linalg import amg, cholesky
    from jaxdem.linalg.linear import default_method
    from jaxdem.solve import attach_amg, system_matrix
    from jaxdem.models.fhem import fhem_params
    from jaxdem.solve.fhem_static import solve_fhem_static
    from jaxdem.solve.static import reduce_to_free, scaled_problem, solve_static

    t0 = time.perf_counter()
    system, params = problem(family, size)
    fhem = family == "fhem"
    row = {"family": family, "size": size, "method": method, "dof": system.n_dof, "nnz": system.pattern.nnz,
           "block": system.pattern.block, "build_s": time.perf_counter() - t0}
    if method == "auto":
        row["chosen"] = default_method(True, system.pattern)
    base = rss_mb()
    values = reduce_to_free(system.pattern, system_matrix(system, params), system.free)
    A = system.pattern.to_scipy(values).tocsr()
    if fhem:
        b = np.ones(system.n_dof)
    else:
        prob = scaled_problem(system, params)
        b = np.asarray(jnp.where(system.free, prob.load - system.pattern.matvec(prob.values, prob.u_presc),
                                 prob.u_presc))
    if method == "amg_jax":
        t0 = time.perf_counter()
        system = attach_amg(system, params)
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
    elif method == "cholesky":
        rows_, cols_ = np.asarray(system.pattern.rows), np.asarray(system.pattern.cols)
        t0 = time.perf_counter()
        cholesky._solve_columns(rows_, cols_, np.asarray(values), b[:, None])
        row["factor_solve_s"] = time.perf_counter() - t0
        row.update(cholmod_reference(A, b))
    del A

    def clear():
        cholesky.clear_cache()
        amg.clear_cache()

    solve = solve_fhem_static if fhem else solve_static
    fwd = jax.jit(lambda s, p: solve(s, p, method))
    t0 = time.perf_counter()
    exe = fwd.lower(system, params).compile()
    row["compile_s"] = time.perf_counter() - t0
    clear()
    t0 = time.perf_counter()
    sol = jax.block_until_ready(exe(system, params))
    row["forward_s"] = time.perf_counter() - t0
    row["residual"] = float(sol.residual) if hasattr(sol, "residual") else None
    U = np.asarray(sol.displacement)
    weights = jnp.linspace(-1.0, 1.0, U.size).reshape(U.shape)

    def gauge(theta, s, p):
        if fhem:
            q = fhem_params(s, theta, p.nu, alpha=p.alpha, prescribed=p.prescribed)
        else:
            q = jd.spfc_params(s, theta, p.kt, prescribed=p.prescribed)
        return jnp.sum(weights * solve(s, q, method).displacement)

    theta = params.E if fhem else params.kn
    grad = jax.jit(jax.value_and_grad(gauge)).lower(theta, system, params).compile()
    clear()
    t0 = time.perf_counter()
    jax.block_until_ready(grad(theta, system, params))
    row["forward_grad_s"] = time.perf_counter() - t0
    if method in ("amg", "amg_jax"):  # the hierarchy kept (host) or attached (device)
        t0 = time.perf_counter()
        jax.block_until_ready(grad(theta * 1.01, system, params))
        row["forward_grad_warm_s"] = time.perf_counter() - t0
        row["setups"], row["reused"] = amg.stats["setups"], amg.stats["reused"]
    row["peak_rss_above_problem_mb"] = rss_mb() - base
    np.save(out.with_suffix(".npy"), U)
    out.write_text(json.dumps(row))


def cholmod_reference(A, b) -> dict:
    """CHOLMOD through scikit-sparse on the same matrix (factorisation and one solve), when
    it is installed (the ``bench`` extra): its default policy, and supernodal with AMD
    alone. jaxdem's cholespy runs CHOLMOD with postordering off."""
    try:
        from sksparse.cholmod import cholesky as cholmod
    except ImportError:
        return {}
    A = A.tocsc()
    out = {}
    for key, options in (("cholmod_default_s", {}), ("cholmod_amd_s", {"ordering_method": "amd", "mode": "supernodal"})):
        t0 = time.perf_counter()
        cholmod(A, **options)(b)
        out[key] = time.perf_counter() - t0
    return out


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
    parser.add_argument("--fhem", type=int, nargs="*", default=FHEM)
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
        args.lattice, args.random, args.fhem = [58, 100], [1, 2], [12, 24]
    rows = []
    cols = ["dof", "setup_s", "pcg_s", "iterations", "factor_solve_s", "forward_s", "forward_grad_s",
            "forward_grad_warm_s", "cholmod_default_s", "cholmod_amd_s", "amg_vs_cholmod"]
    print(f"{'family':>8} {'method':>9} " + " ".join(f"{c[:13]:>13}" for c in cols))
    for family, sizes in (("lattice", args.lattice), ("random", args.random), ("fhem", args.fhem)):
        for size in sizes:
            found = {}
            for method in sorted(args.methods, key=lambda m: m == "cholesky"):  # CHOLMOD last: its size is known
                if method == "cholesky" and found and next(iter(found.values()))[0]["dof"] > args.cholesky_max:
                    continue
                found[method] = child(family, size, method)
            for method in ("amg", "amg_jax", "auto"):
                if "cholesky" in found and method in found:
                    (row, U), (ref_row, ref) = found[method], found["cholesky"]
                    row["amg_vs_cholmod"] = float(np.linalg.norm(U - ref) / np.linalg.norm(ref))
                    row["forward_over_cholmod"] = row["forward_s"] / ref_row["forward_s"]
                    row["grad_over_cholmod"] = row["forward_grad_s"] / ref_row["forward_grad_s"]
            for method, (row, _) in found.items():
                rows.append(row)
                print(f"{family:>8} {method:>9} " + " ".join(
                    f"{row.get(c) if row.get(c) is not None else float('nan'):13.4g}" for c in cols)
                    + (f"  -> {row['chosen']}" if "chosen" in row else ""), flush=True)
    exponents = {f"{family}/{method}/{key}": growth([r for r in rows if r["family"] == family and r["method"] == method], key)
                 for family in ("lattice", "random", "fhem") for method in args.methods
                 for key in ("forward_s", "forward_grad_s", "setup_s", "pcg_s", "factor_solve_s")}
    exponents = {k: v for k, v in exponents.items() if v is not None}
    print("growth exponents (t ~ N^p, N >= 1e4):", json.dumps(exponents, indent=1))
    import jax

    result = {"benchmark": "amg_vs_cholmod_spfc",
              "machine": {"platform": platform.platform(), "processor": platform.processor(), "jax": jax.__version__},
              "rows": rows, "growth_exponents": exponents, "cost_model": cost_model(rows)}
    args.out.mkdir(parents=True, exist_ok=True)
    name = f"amg{'_' + args.tag if args.tag else ''}"
    (args.out / f"{name}.json").write_text(json.dumps(result, indent=2))
    plot(rows, args.out / f"{name}.png")
    print(f"wrote {args.out / name}.json and {name}.png")


def cost_model(rows) -> dict:
    """Per family, ``t = a N^p`` fitted in log-log to the cold forward-plus-gradient times of
    ``cholesky`` and ``amg`` (``N >= 3e3``), and the DOF where the two lines cross: what
    :data:`jaxdem.linalg.linear.COST_MODEL` holds."""
    model = {}
    for family in sorted({r["family"] for r in rows}):
        fits = {}
        for method in ("cholesky", "amg"):
            pts = [(r["dof"], r["forward_grad_s"]) for r in rows
                   if r["family"] == family and r["method"] == method and r["dof"] >= 3e3]
            if len(pts) >= 2:
                p, log_a = np.polyfit(np.log([d for d, _ in pts]), np.log([s for _, s in pts]), 1)
                fits[method] = {"a": float(np.exp(log_a)), "p": float(p)}
        if len(fits) == 2:
            (c, a) = fits["cholesky"], fits["amg"]
            cross = (a["a"] / c["a"]) ** (1.0 / (c["p"] - a["p"])) if c["p"] != a["p"] else float("inf")
            dens = [r["nnz"] / r["dof"] for r in rows if r["family"] == family]
            block = next(r["block"] for r in rows if r["family"] == family)
            model[family] = {"block": block, "nnz_per_dof": float(np.median(dens)), **{f"{m}_{k}": v
                             for m, f in fits.items() for k, v in f.items()}, "crossover_dof": float(cross)}
    return model


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(16, 4.5), sharey=True)
    for ax, family in zip(axes, ("lattice", "random", "fhem")):
        for method, key, label in [("cholesky", "forward_s", "CHOLMOD forward"),
                                   ("cholesky", "forward_grad_s", "CHOLMOD forward + gradient"),
                                   ("amg", "forward_s", "AMG forward (with set-up)"),
                                   ("amg", "forward_grad_s", "AMG forward + gradient (with set-up)"),
                                   ("amg", "forward_grad_warm_s", "AMG forward + gradient (hierarchy kept)"),
                                   ("amg", "setup_s", "AMG set-up alone"),
                                   ("amg_jax", "forward_grad_warm_s", "JAX V-cycle CG forward + gradient"),
                                   ("auto", "forward_grad_s", '"auto" forward + gradient')]:
            pts = [(r["dof"], r[key]) for r in rows if r["family"] == family and r["method"] == method and r.get(key)]
            if pts:
                ax.loglog(*zip(*pts), "o-" if method == "amg" else "s--", label=label)
        ax.set_title("FHEM, Trefftz cells" if family == "fhem" else f"SPFC with rotations, {family}")
        ax.set_xlabel("DOF")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("time [s], 2 cores")
    axes[0].legend(fontsize=8)
    fig.savefig(path, dpi=120, bbox_inches="tight")


if __name__ == "__main__":
    main()
