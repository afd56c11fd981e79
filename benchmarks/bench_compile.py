"""Benchmark: what XLA's compilation of an incremental path costs, and what CPU flags change.

The program is :func:`jaxdem.solve.run_spfc` on the three-disk chain of the tests (20
increments, smoothed law, Newton), forward and with its gradient in ``k_n``: the size of
the program, not of the system, sets its compile time, and most of the test suite's time
is such compiles. Each variant runs in its own process (XLA reads its flags once), and
its results (``U`` and the gradient) are compared bitwise with the default's.

Variants: XLA's defaults; LLVM optimisation levels 0 and 1
(``--xla_backend_optimization_level``); the legacy kernel emitters instead of the MLIR
fusion emitters (``--xla_cpu_use_fusion_emitters=false``). Per variant: compile wall and
CPU seconds, forward and gradient, median of ``--repeat`` processes. Writes
``results/compile.json``. Run: ``python benchmarks/bench_compile.py [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
VARIANTS = {
    "default": "",
    "llvm O0": "--xla_backend_optimization_level=0",
    "llvm O1": "--xla_backend_optimization_level=1",
    "legacy emitters": "--xla_cpu_use_fusion_emitters=false",
}


def _cpu_seconds():
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def measure(out: Path) -> None:
    """One process: compile the forward and the gradient program, run both, save the
    results next to ``out`` and the times in it."""
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    sys.path.insert(0, str(HERE.parent / "tests"))
    from contact_cases import chain

    from jaxdem.contact import bond_params
    from jaxdem.solve.incremental import run_spfc

    system, path = chain(steps=20)

    def law(kn):
        return bond_params(2, kn=kn, kt=0.5, tensile=jnp.array([1.0, 1.2]) * 1e-3, cohesion=2e-3, tan_phi=0.5,
                           width=0.05)

    def forward(kn):
        return run_spfc(system, law(kn), path).U

    programs = {"forward": forward, "gradient": jax.grad(lambda kn: forward(kn).sum())}
    times, values = {}, []
    for name, fn in programs.items():
        lowered = jax.jit(fn).lower(1.0)
        wall, cpu = time.perf_counter(), _cpu_seconds()
        compiled = lowered.compile()
        times[name] = {"wall_s": time.perf_counter() - wall, "cpu_s": _cpu_seconds() - cpu}
        values.append(np.ravel(np.asarray(compiled(1.0))))
    np.save(out.with_suffix(".npy"), np.concatenate(values))
    out.write_text(json.dumps(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--measure", type=Path, help=argparse.SUPPRESS)  # one child process
    args = parser.parse_args()
    if args.measure:
        measure(args.measure)
        return
    work = HERE / "results" / "compile_runs"
    work.mkdir(parents=True, exist_ok=True)
    rows = {}
    for variant, flags in VARIANTS.items():
        runs = []
        for k in range(args.repeat):
            out = work / f"{variant.replace(' ', '_')}_{k}.json"
            subprocess.run([sys.executable, __file__, "--measure", str(out)], check=True,
                           env={**os.environ, "XLA_FLAGS": flags})
            runs.append(json.loads(out.read_text()))
        reference = np.load(work / "default_0.npy")
        same = bool(np.array_equal(np.load(work / f"{variant.replace(' ', '_')}_0.npy"), reference))
        rows[variant] = {"flags": flags, "bitwise_equal_to_default": same, **{
            name: {key: float(np.median([r[name][key] for r in runs])) for key in ("wall_s", "cpu_s")}
            for name in ("forward", "gradient")}}
        print(f"{variant:16s} forward {rows[variant]['forward']['wall_s']:6.2f} s  "
              f"gradient {rows[variant]['gradient']['wall_s']:6.2f} s  bitwise equal: {same}", flush=True)
    for f in work.iterdir():
        f.unlink()
    work.rmdir()
    (HERE / "results" / "compile.json").write_text(json.dumps(
        {"program": "run_spfc, three-disk chain, 20 increments, width 0.05, Newton",
         "repeat": args.repeat, "variants": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
