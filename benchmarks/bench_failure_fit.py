"""Benchmark: the design card's fit on the scaled model's failure record, by gradients.

The record is that of the main job bonded within one mean radius
(``bench_reach_material.py --reach 1``, ``reports/reach_1/result.json``: the mean first-crack
and peak loads of its 8 twins at the calibrated law, their standard errors its
uncertainty). From a start away from the calibrated law, Levenberg-Marquardt steps fit
``log N+`` and ``tan phi`` to it: each evaluation loads every twin through failure at the
current law (:func:`calibration.jobs.main_job.predict_failure`: the saw-tooth path, then
the two loads and their Jacobian from one adjoint solve each at the record's state). The
cohesion stays at its calibrated value: both loads have ``d / d log c = 0`` there (every
break up to the peak is tensile), so the record cannot identify it. Per evaluation: the
law, the mean loads, their scaled residuals, the loss and the time. Writes
``results/failure_fit.json``. Run: ``python benchmarks/bench_failure_fit.py [--start 1.25 0.65]
[--evaluations 5]`` (``--start``: N+ as a multiple of the calibrated one, and tan phi).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from calibration.fitting.labdata import load_lab
from calibration.jobs.main_job import predict_failure
from calibration.lab.material import LAB
from calibration.lab.scaled_model import Tunnel, tunnel_twin
from jaxdem.stochastic.statistics import mean_and_spread

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from bench_reach_material import REACH_1  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument("--start", type=float, nargs=2, default=[1.25, 0.65])
    parser.add_argument("--evaluations", type=int, default=5)
    args = parser.parse_args(argv)
    shipped = json.loads((HERE.parent / "reports" / "reach_1" / "result.json").read_text())
    law = shipped["law"]
    loads = np.array([[r["first_crack"]["load"], r["peak"]["load"]] for r in shipped["failure"]])
    target = loads.mean(axis=0)
    sigma = np.array([mean_and_spread(loads[:, k])[2] for k in range(2)])
    tunnel = Tunnel.of_record(next(t for t in load_lab(LAB) if t.type == "gauges"))
    material = REACH_1
    twins = {material.twins[0]: {"specimens": [tunnel_twin(tunnel, material.twins[0], seed, material.bond_gap,
                                                           material.fraction)[0] for seed in material.twin_seeds]}}
    calibrated = np.array([np.log(law["tensile"]), law["tan_phi"]])

    def evaluate(theta):
        t0 = time.perf_counter()
        stage = predict_failure(tunnel, twins, material, (law["kn"], law["kt"], float(np.exp(theta[0])),
                                                          law["cohesion"], float(theta[1])))
        mean = np.array([[r["first_crack"]["load"], r["peak"]["load"]] for r in stage["records"]]).mean(axis=0)
        jac = stage["jacobian"].mean(axis=0)[:, [0, 2]]  # d loads / d (log N+, tan phi)
        r = (mean - target) / sigma
        row = {"log_tensile_offset": float(theta[0] - calibrated[0]), "tensile": float(np.exp(theta[0])),
               "tan_phi": float(theta[1]), "first_crack_load": float(mean[0]), "peak_load": float(mean[1]),
               "scaled_residuals": r.tolist(), "loss": float(0.5 * r @ r), "seconds": time.perf_counter() - t0}
        print(json.dumps(row), flush=True)
        return row, r, jac / sigma[:, None]

    theta = np.array([calibrated[0] + np.log(args.start[0]), args.start[1]])
    history, damping = [], 1e-3
    row, r, J = evaluate(theta)
    history.append(row)
    while len(history) < args.evaluations and row["loss"] > 1e-4:
        A = J.T @ J
        step = -np.linalg.solve(A + damping * np.diag(np.diag(A)), J.T @ r)
        if theta[1] + step[1] < 0.0:  # a step past tan phi = 0 is cut to half the way there
            step *= 0.5 * theta[1] / -step[1]
        trial_row, trial_r, trial_J = evaluate(theta + step)
        history.append(trial_row)
        if trial_row["loss"] < row["loss"]:
            theta, row, r, J, damping = theta + step, trial_row, trial_r, trial_J, damping / 10.0
        else:  # a rejected step (the loads are piecewise smooth): a much shorter one next
            damping = max(10.0 * damping, 1.0)
    fisher = J.T @ J
    result = {"target": {"first_crack_load": float(target[0]), "peak_load": float(target[1]),
                         "standard_errors": sigma.tolist()},
              "calibrated": {"tensile": law["tensile"], "tan_phi": law["tan_phi"], "cohesion": law["cohesion"]},
              "start": {"tensile": float(law["tensile"] * args.start[0]), "tan_phi": args.start[1]},
              "fitted": {"tensile": float(np.exp(theta[0])), "tan_phi": float(theta[1]),
                         "tensile_relative_error": float(np.exp(theta[0]) / law["tensile"] - 1.0),
                         "tan_phi_error": float(theta[1] - law["tan_phi"]),
                         "std_log_tensile": float(np.sqrt(np.linalg.inv(fisher)[0, 0])),
                         "std_tan_phi": float(np.sqrt(np.linalg.inv(fisher)[1, 1]))},
              "evaluations": history}
    (HERE / "results" / "failure_fit.json").write_text(json.dumps(result, indent=1))
    print(json.dumps(result["fitted"], indent=1))


if __name__ == "__main__":
    main()
