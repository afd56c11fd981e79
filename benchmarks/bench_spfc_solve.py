"""Benchmark: SPFC static solve on regular lattices, ~1e3 to ~3e5 DOF.

For each size it times, in the same run and on the same matrix:

- jaxdem forward solve inside ``jit`` with the default CPU backend (CHOLMOD via
  cholespy) and with KLU (klujax): compile time and run time;
- jaxdem forward + reverse-mode gradient of a gauge w.r.t. every contact ``k_n``
  (one adjoint solve; the Cholesky backend reuses its factor): compile and run time;
- jaxdem Jacobi-CG (the GPU path) on CPU, up to ``--cg-max`` DOF;
- SciPy SuperLU (``splu``, COLAMD) factor + solve of the reduced matrix;
- CHOLMOD (scikit-sparse, supernodal Cholesky, AMD/METIS) factor + solve, if installed.

Reported: medians of ``--repeat`` runs, ratios to CHOLMOD (or SuperLU), the
equilibrium residual and the difference to the SuperLU answer, and the fitted
growth exponent of each timing with N. Results go to ``results/spfc_solve.json``
and ``results/spfc_solve.png``.

Run: ``python benchmarks/bench_spfc_solve.py`` (``--sizes 18 40`` for a quick look).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse.linalg as spla

import jaxdem as jd
from jaxdem.solve import solve_static
from jaxdem.linalg.cholesky import clear_cache

HERE = Path(__file__).parent


def lattice_problem(n):
    packing = jd.triangular_packing(n, n, radius=1e-3)
    topo = jd.detect_contacts(packing, [jd.platen(packing, "bottom"), jd.platen(packing, "top")])
    system = jd.spfc_system(topo)
    prescribed = np.zeros((system.n_bodies, 3))
    prescribed[-1, 1] = -1e-6
    params = jd.spfc_params(system, 1e9, 2.5e8, prescribed=prescribed)
    return system, params


def reduced_matrix(system, params):
    """The exact matrix and right-hand side that solve_static hands to KLU (host copy)."""
    free = np.asarray(system.free)
    k = np.stack([np.asarray(params.kn), np.asarray(params.kt)], 1) / float(np.mean(params.kn))
    values = np.asarray(system.pattern.assemble(system.stiffness_blocks(jnp.asarray(k))))
    rows, cols = np.asarray(system.pattern.rows), np.asarray(system.pattern.cols)
    K = system.pattern.to_scipy(values).tocsr()
    u_p = np.where(free, 0.0, (np.asarray(params.prescribed) / np.asarray(system.dof_scale())).reshape(-1))
    rhs = np.where(free, -(K @ u_p), u_p)
    keep = free[rows] & free[cols]
    A = system.pattern.to_scipy(np.where(keep, values, 0.0) + np.where((rows == cols) & ~free[rows], 1.0, 0.0))
    return A.tocsc(), rhs, free


def median_time(fn, repeat):
    """Median wall time of ``fn()``; the factor cache is cleared before every call so
    that each run factorises (cold solves, as in a calibration step with new values)."""
    times = []
    for _ in range(repeat):
        clear_cache()
        t0 = time.perf_counter()
        out = fn()
        jax.block_until_ready(out)
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def compiled(fn, *args):
    t0 = time.perf_counter()
    exe = jax.jit(fn).lower(*args).compile()
    return exe, time.perf_counter() - t0


def time_method(system, params, method, repeat, row, tag):
    """Compile and run times of the forward solve and of forward + gradient."""
    # the system is an argument, not a closure constant, so compile time does not grow with it
    fwd = lambda s, p: solve_static(s, p, method).displacement  # noqa: E731
    exe, row[f"compile_forward_{tag}_s"] = compiled(fwd, system, params)
    row[f"forward_{tag}_s"], U = median_time(lambda: exe(system, params), repeat)
    weights = jnp.linspace(-1.0, 1.0, U.size).reshape(U.shape)

    def gauge(kn, s, p):
        return jnp.sum(weights * solve_static(s, jd.spfc_params(s, kn, p.kt, prescribed=p.prescribed), method).displacement)

    exe_g, row[f"compile_grad_{tag}_s"] = compiled(jax.value_and_grad(gauge), params.kn, system, params)
    row[f"forward_grad_{tag}_s"], _ = median_time(lambda: exe_g(params.kn, system, params), repeat)
    return U


def bench(n, repeat, cg_max, klu_max):
    system, params = lattice_problem(n)
    row = {"n_disks": n * n, "dof": system.n_dof, "nnz": system.pattern.nnz}
    U = time_method(system, params, "cholesky", repeat, row, "cholesky")
    row["residual"] = float(jax.jit(lambda s, p: solve_static(s, p, "cholesky").residual)(system, params))
    if system.n_dof <= klu_max:
        U_klu = time_method(system, params, "direct", repeat, row, "klu")
        row["klu_vs_cholesky_rel_diff"] = float(jnp.linalg.norm(U_klu - U) / jnp.linalg.norm(U))

    A, rhs, free = reduced_matrix(system, params)
    row["superlu_s"], x_lu = median_time(lambda: spla.splu(A).solve(rhs), repeat)
    u = np.asarray(U / system.dof_scale()).reshape(-1)
    row["cholesky_vs_superlu_rel_diff"] = float(np.linalg.norm(u - x_lu) / np.linalg.norm(x_lu))
    try:
        from sksparse.cholmod import cholesky

        row["cholmod_s"], _ = median_time(lambda: cholesky(A)(rhs), repeat)
    except ImportError:
        row["cholmod_s"] = None
    if system.n_dof <= cg_max:
        cg = lambda s, p: solve_static(s, p, "cg").displacement  # noqa: E731
        exe_cg, row["compile_cg_s"] = compiled(cg, system, params)
        row["cg_s"], U_cg = median_time(lambda: exe_cg(system, params), max(1, repeat // 2))
        row["cg_vs_direct_rel_diff"] = float(jnp.linalg.norm(U_cg - U) / jnp.linalg.norm(U))
    ref = row["cholmod_s"] or row["superlu_s"]
    row["forward_over_reference"] = row["forward_cholesky_s"] / ref
    row["grad_over_forward"] = row["forward_grad_cholesky_s"] / row["forward_cholesky_s"]
    return row


def growth(rows, key):
    pts = [(r["dof"], r[key]) for r in rows if r.get(key) and r["dof"] >= 1e4]
    if len(pts) < 2:
        return None
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[18, 40, 80, 150, 220, 317])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--cg-max", type=int, default=70000, help="largest DOF for the CG run")
    parser.add_argument("--klu-max", type=int, default=150000, help="largest DOF for the KLU runs")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    rows = []
    cols = ["dof", "compile_forward_cholesky_s", "forward_cholesky_s", "forward_grad_cholesky_s",
            "forward_klu_s", "forward_grad_klu_s", "superlu_s", "cholmod_s", "cg_s",
            "forward_over_reference", "grad_over_forward", "residual"]
    print(" ".join(f"{c.replace('forward', 'fwd').replace('_cholesky', '_chol')[:14]:>14}" for c in cols))
    for n in args.sizes:
        row = bench(n, args.repeat, args.cg_max, args.klu_max)
        rows.append(row)
        print(" ".join(f"{row.get(c) if row.get(c) is not None else float('nan'):14.4g}" for c in cols), flush=True)
    exponents = {k: growth(rows, k) for k in ("forward_cholesky_s", "forward_grad_cholesky_s", "forward_klu_s",
                                              "superlu_s", "cholmod_s")}
    print("growth exponents (t ~ N^p, N >= 1e4):", exponents)
    result = {
        "benchmark": "spfc_static_solve_lattice",
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "jax": jax.__version__, "backend": jax.default_backend(), "devices": len(jax.devices())},
        "rows": rows, "growth_exponents": exponents,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "spfc_solve.json").write_text(json.dumps(result, indent=2))
    plot(rows, args.out / "spfc_solve.png")
    print(f"wrote {args.out / 'spfc_solve.json'} and spfc_solve.png")


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    dof = [r["dof"] for r in rows]
    for key, label in [("forward_cholesky_s", "jaxdem forward (cholesky, default)"),
                       ("forward_grad_cholesky_s", "jaxdem forward + gradient (cholesky)"),
                       ("forward_klu_s", "jaxdem forward (KLU)"), ("forward_grad_klu_s", "jaxdem forward + gradient (KLU)"),
                       ("compile_forward_cholesky_s", "jaxdem compile (forward)"), ("superlu_s", "SciPy SuperLU"),
                       ("cholmod_s", "CHOLMOD (scikit-sparse)"), ("cg_s", "jaxdem Jacobi-CG (CPU)")]:
        pts = [(d, r[key]) for d, r in zip(dof, rows) if r.get(key)]
        if pts:
            ax.loglog(*zip(*pts), "o-", label=label)
    ax.set_xlabel("DOF")
    ax.set_ylabel("time [s] (median)")
    ax.set_title("SPFC static solve, triangular lattice between platens")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120, bbox_inches="tight")


if __name__ == "__main__":
    main()
