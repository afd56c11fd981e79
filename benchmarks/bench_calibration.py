"""Benchmark: gradient-based fitting against a gradient-free baseline on the same targets.

Case 1, two parameters: the closed-form moduli (E2, nu2) of the triangular lattice for
known (k_n, k_t); model: the periodic SPFC cell (4 x 4); start a factor 10 off.
Case 2, four parameters: a scaled model with gauges and a load cell
(``calibration.lab.virtual_lab.gauge_test``, 8 x 8 block) made of two zones (top and bottom
half) with their own (k_n, k_t); exact synthetic readings; start 2.5-3.3x off. Compared in the same run: Levenberg-Marquardt and L-BFGS (jaxdem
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
from calibration.fitting.optimise import fit
from calibration.fitting.parameters import Parameter, ParameterSet
from calibration.lab.virtual_lab import gauge_test, periodic_elastic_test
from jaxdem.geometry.lattice import triangular_periodic_cell
from jaxdem.solve.homogenize import lattice_moduli

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from plots import loglog_curves  # noqa: E402

KN, KT = 2.0e9, 0.6e9


def _compare(residuals, start, truth, label):
    """LM and L-BFGS (jaxdem gradients) against Nelder-Mead on one problem: evaluations and
    wall time to a relative parameter error of 1e-6."""
    names = list(truth)

    def error(values):
        return max(abs(float(values[k]) / truth[k] - 1) for k in names)

    rows = []
    for method in ("levenberg_marquardt", "lbfgs"):
        fit(residuals, start, method=method, max_steps=2, progress=False)  # compile
        t0 = time.perf_counter()
        result = fit(residuals, start, method=method, max_steps=300, progress=False)
        rows.append({"case": label, "method": method, "evaluations": result.evaluations, "steps": result.steps,
                     "wall_s": time.perf_counter() - t0, "error": error(result.values),
                     "curve": [(h["step"], h["loss"]) for h in result.history]})
    loss = jax.jit(lambda z: 0.5 * jnp.sum(residuals({k: jnp.exp(z[i]) for i, k in enumerate(names)}) ** 2))
    z0 = np.asarray(start.initial())
    loss(jnp.asarray(z0))  # compile
    trace = []

    def counted(z):
        value = float(loss(jnp.asarray(z)))
        trace.append((len(trace) + 1, value, error({k: np.exp(z[i]) for i, k in enumerate(names)})))
        return value

    t0 = time.perf_counter()
    scipy.optimize.minimize(counted, z0, method="Nelder-Mead",
                            options={"xatol": 1e-12, "fatol": 1e-30, "maxfev": 20000, "adaptive": True})
    wall = time.perf_counter() - t0
    reached = next((n for n, _, e in trace if e < 1e-6), None)
    rows.append({"case": label, "method": "nelder-mead", "evaluations": reached or len(trace),
                 "total_evaluations": len(trace), "wall_s": wall * (reached or len(trace)) / len(trace),
                 "error": min(e for _, _, e in trace), "curve": [(n, v) for n, v, _ in trace]})
    return rows


def main():
    packing, cell = triangular_periodic_cell(4, 4)
    test = periodic_elastic_test(jd.detect_contacts(packing, cell=cell))
    target = jnp.array(lattice_moduli(KN, KT))
    rows = _compare(lambda p: (test(p["kn"], p["kt"]) - target) / (1e-3 * jnp.abs(target)),
                    ParameterSet((Parameter("kn", 10 * KN), Parameter("kt", KT / 10))), {"kn": KN, "kt": KT},
                    "lattice, 2 parameters")
    run, _ = gauge_test(nx=8, ny=8)
    block = jd.triangular_packing(8, 8)
    topology = jd.detect_contacts(block, [jd.platen(block, "bottom"), jd.platen(block, "top")])
    top = jnp.asarray(topology.point[:, 1] > np.median(block.x[:, 1]))

    def zoned(p):
        return run(jnp.where(top, p["kn_top"], p["kn_bottom"]), jnp.where(top, p["kt_top"], p["kt_bottom"]))

    truth = {"kn_top": 1.0, "kt_top": 0.3, "kn_bottom": 2.0, "kt_bottom": 0.8}
    readings = np.asarray(zoned(truth))
    sigma = 1e-3 * np.abs(readings).max()
    start = ParameterSet(tuple(Parameter(k, v * f) for (k, v), f in zip(truth.items(), (3.0, 0.3, 0.4, 2.5))))
    rows += _compare(lambda p: (zoned(p) - readings) / sigma, start, truth, "scaled model, 4 parameters")
    print(f"{'case':>28} {'method':>20} {'evaluations to 1e-6':>20} {'wall s':>8} {'final error':>12}")
    for row in rows:
        print(f"{row['case']:>28} {row['method']:>20} {row['evaluations']:>20} {row['wall_s']:>8.2f} "
              f"{row['error']:>12.2e}")
    out = HERE / "results"
    out.mkdir(exist_ok=True)
    (out / "calibration.json").write_text(json.dumps({"benchmark": "gradient_vs_gradient_free", "rows": rows},
                                                     indent=2))
    curves = {f"{row['method']} ({row['case']})": [(max(n, 1), max(v, 1e-30)) for n, v in row["curve"]]
              for row in rows}
    loglog_curves(curves, out / "calibration.png", "step (optimisers) / evaluation (Nelder-Mead)", "loss",
                  "Spring fits: loss history")
    print(f"wrote {out / 'calibration.json'} and calibration.png")


if __name__ == "__main__":
    main()
