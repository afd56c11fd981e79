"""Benchmark: compiling the getting-started example's closure over a system, against passing the system as an argument.

``jax.jit(jax.value_and_grad(lambda kn: solve_static(system, ...).displacement[:, 1].sum()))``
closes over ``system``: its arrays become constants of the program. Measured per lattice
size, each in a fresh child process (cold): compile time and run time (forward and
gradient, cold factorisation) of the closure and of the same function taking the system
as an argument, and the number of XLA ``slow_operation_alarm`` lines on stderr (constant
folding that took over 2 s). Writes ``results/closure_compile.json``.
Run: ``python benchmarks/bench_closure_compile.py`` (about 5 minutes).
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).parent
SIZES = [100, 183, 577]  # disks across: 3e4, 1e5, 1e6 DOF


def case(n: int, mode: str) -> dict:
    import jax
    import numpy as np

    import jaxdem as jd
    from jaxdem.solve import solve_static

    packing = jd.triangular_packing(n, n, radius=1e-3)
    topo = jd.detect_contacts(packing, [jd.platen(packing, "bottom"), jd.platen(packing, "top")], contact_tol=1e-6)
    system = jd.spfc_system(topo)
    prescribed = np.zeros((system.n_bodies, 3))
    prescribed[-1, 1] = -1e-6

    def gauge(kn, s):
        return solve_static(s, jd.spfc_params(s, kn, 2.5e8, prescribed=prescribed)).displacement[:, 1].sum()

    if mode == "closure":
        f, args = jax.jit(jax.value_and_grad(lambda kn: gauge(kn, system))), (1e9,)
    else:
        f, args = jax.jit(jax.value_and_grad(gauge)), (1e9, system)
    t0 = time.perf_counter()
    exe = f.lower(*args).compile()
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    jax.block_until_ready(exe(*args))
    return {"disks": n * n, "dof": system.n_dof, "mode": mode, "compile_s": compile_s,
            "run_s": time.perf_counter() - t0}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--case", nargs=2, help=argparse.SUPPRESS)
    parser.add_argument("--sizes", type=int, nargs="+", default=SIZES)
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    if args.case:
        print(json.dumps(case(int(args.case[0]), args.case[1])))
        return
    rows = []
    for n in args.sizes:
        for mode in ("closure", "argument"):
            done = subprocess.run([sys.executable, __file__, "--case", str(n), mode], capture_output=True, text=True,
                                  check=True)
            row = json.loads(done.stdout.strip().splitlines()[-1])
            row["alarms"] = done.stderr.count("slow_operation_alarm")
            rows.append(row)
            print(f"{row['dof']:>9} {mode:>9} compile {row['compile_s']:7.2f} s  run {row['run_s']:7.2f} s  "
                  f"alarms {row['alarms']}", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "closure_compile.json").write_text(json.dumps(
        {"benchmark": "closure_compile", "machine": {"platform": platform.platform()}, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
