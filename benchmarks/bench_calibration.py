"""Benchmark: gradient-based fitting against a gradient-free baseline on the same targets.

Targets: the closed-form moduli (E2, nu2) of the triangular lattice for known
(k_n, k_t); model: the periodic SPFC cell (4 x 4); start a factor 10 off in both
springs. Compared in the same run: Levenberg-Marquardt and L-BFGS (jaxdem
gradients, one adjoint per residual / per loss) against SciPy Nelder-Mead on the
same loss in the same log parameters. Reported: model evaluations (forward runs;
a gradient counts as one more) and wall time to reach a relative parameter error
of 1e-6, compile time separate.

Writes ``results/calibration.json`` and ``results/calibration.png``.
Run: ``python benchmarks/bench_calibration.py``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import scipy.optimize

import jaxdem as jd
from calibration.fit import fit
from calibration.parameters import Parameter, ParameterSet
from calibration.virtual_lab import lattice_elastic_test
from jaxdem.geometry.lattice import triangular_periodic_cell
from jaxdem.models.homogenize import lattice_moduli

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from plots import loglog_curves  # noqa: E402

KN, KT = 2.0e9, 0.6e9


def main():
    packing, cell = triangular_periodic_cell(4, 4)
    test = lattice_elastic_test(jd.detect_contacts(packing, cell=cell))
    target = jnp.array(lattice_moduli(KN, KT))

    def residuals(p):
        return (test(p["kn"], p["kt"]) - target) / (1e-3 * jnp.abs(target))

    start = ParameterSet((Parameter("kn", 10 * KN), Parameter("kt", KT / 10)))
    rows = []
    for method in ("levenberg_marquardt", "lbfgs"):
        fit(residuals, start, method=method, max_steps=2, progress=False)  # compile
        t0 = time.perf_counter()
        result = fit(residuals, start, method=method, max_steps=200, progress=False)
        wall = time.perf_counter() - t0
        error = max(abs(result.values["kn"] / KN - 1), abs(result.values["kt"] / KT - 1))
        rows.append({"method": method, "evaluations": result.evaluations, "steps": result.steps, "wall_s": wall,
                     "error": error, "curve": [(h["step"], h["loss"]) for h in result.history]})
    loss = jax.jit(lambda z: 0.5 * jnp.sum(residuals({"kn": jnp.exp(z[0]), "kt": jnp.exp(z[1])}) ** 2))
    loss(jnp.log(jnp.array([KN, KT])))  # compile
    trace = []

    def counted(z):
        value = float(loss(jnp.asarray(z)))
        trace.append((len(trace) + 1, value, float(max(abs(np.exp(z[0]) / KN - 1), abs(np.exp(z[1]) / KT - 1)))))
        return value

    t0 = time.perf_counter()
    scipy.optimize.minimize(counted, np.log([10 * KN, KT / 10]), method="Nelder-Mead",
                            options={"xatol": 1e-10, "fatol": 1e-20, "maxfev": 4000})
    wall = time.perf_counter() - t0
    reached = next((n for n, _, e in trace if e < 1e-6), None)
    rows.append({"method": "nelder-mead", "evaluations": reached or len(trace), "total_evaluations": len(trace),
                 "wall_s": wall * (reached or len(trace)) / len(trace), "error": min(e for _, _, e in trace),
                 "curve": [(n, v) for n, v, _ in trace]})
    print(f"{'method':>20} {'evaluations to 1e-6':>20} {'wall s':>8} {'final error':>12}")
    for row in rows:
        print(f"{row['method']:>20} {row['evaluations']:>20} {row['wall_s']:>8.2f} {row['error']:>12.2e}")
    out = HERE / "results"
    out.mkdir(exist_ok=True)
    (out / "calibration.json").write_text(json.dumps({"benchmark": "lattice_spring_fit", "rows": rows}, indent=2))
    curves = {row["method"]: [(max(n, 1), max(v, 1e-30)) for n, v in row["curve"]] for row in rows}
    loglog_curves(curves, out / "calibration.png", "step (optimisers) / evaluation (Nelder-Mead)", "loss",
                  "Lattice spring fit: loss history")
    print(f"wrote {out / 'calibration.json'} and calibration.png")


if __name__ == "__main__":
    main()
