"""Benchmark: the design card's fit on the scaled model's failure record, by gradients.

The record (``--target``) is a material's own (``own``: the mean first-crack and peak loads
of its 8 twins at the calibrated law of its shipped report, their standard errors its
uncertainty), or the lab file's reference (``reference``: the FHEM's record of the same
block, its first-crack and peak loads with their standard errors over meshes). From a
start away from the calibrated law, Levenberg-Marquardt steps fit two of ``log N+``, ``log c``
and ``tan phi`` to it: each evaluation loads every twin through failure at the current law
(:func:`calibration.jobs.main_job.predict_failure`: the saw-tooth path, then the two loads
and their Jacobian from one adjoint solve each at the record's state). Two loads fix at
most two parameters; the third stays at its calibrated value. Per material:

- ``reach_1`` (bonds within one mean radius, ``reports/reach_1/result.json``): ``log N+``
  and ``tan phi``. The cohesion cannot be identified there: both loads have
  ``d / d log c = 0`` (every break up to the peak is tensile).
- ``main_job`` (bonds within 1.6 mean radii, ``reports/main_job/result.json``): ``log N+``
  and ``log c``, with ``tan phi`` at its fixed 0.5 (the record's Fisher information has its
  zero eigenvalue along a combination of ``log c`` and ``tan phi``).

Per evaluation: the law, the mean loads, their scaled residuals, the loss and the time.
Against the reference, the fitted law's UCS and direct tensile strength on the material's
fitted rectangles (:func:`calibration.jobs.main_job.strength_ensembles`) against the
calibrated law's: what the lab's strengths say against what the block's record says.
Writes ``results/failure_fit.json`` (``reach_1``) or ``results/failure_fit_main_job.json``
(``_reference`` added against the reference). Run: ``python benchmarks/bench_failure_fit.py
[--material reach_1] [--target own] [--start 1.25 1.0 0.65] [--evaluations 5]``
(``--start``: N+ and c as multiples of the calibrated ones, and tan phi; a parameter not
fitted keeps its calibrated value).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from calibration.fitting.labdata import load_lab
from calibration.jobs.main_job import GRANITE, predict_failure, strength_ensembles
from calibration.lab.material import LAB
from calibration.lab.scaled_model import Tunnel, tunnel_twin
from jaxdem.stochastic.statistics import mean_and_spread

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from bench_reach_material import REACH_1  # noqa: E402


# per --material: the material, its report, the fitted parameters (indices into
# (log N+, log c, tan phi)), the default start and the result file
MATERIALS = {"reach_1": (REACH_1, "reach_1", (0, 2), (1.25, 1.0, 0.65), HERE / "results" / "failure_fit.json"),
             "main_job": (GRANITE, "main_job", (0, 1), (1.25, 0.8, 0.5),
                          HERE / "results" / "failure_fit_main_job.json")}
NAMES = ("tensile", "cohesion", "tan_phi")


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument("--material", choices=sorted(MATERIALS), default="reach_1")
    parser.add_argument("--start", type=float, nargs=3, default=None)
    parser.add_argument("--evaluations", type=int, default=5)
    parser.add_argument("--target", choices=("own", "reference"), default="own")
    args = parser.parse_args(argv)
    material, report, free, start, out = MATERIALS[args.material]
    start = np.array(args.start or start)
    shipped = json.loads((HERE.parent / "reports" / report / "result.json").read_text())
    law = shipped["law"]
    lab = load_lab(LAB)
    if args.target == "own":
        loads = np.array([[r["first_crack"]["load"], r["peak"]["load"]] for r in shipped["failure"]])
        target = loads.mean(axis=0)
        sigma = np.array([mean_and_spread(loads[:, k])[2] for k in range(2)])
    else:
        reference = next((t for t in lab if t.type == "failure"), None)
        if reference is None:
            parser.error(f"--target reference: {LAB} has no test of type 'failure' (make_lab.py --failure writes it)")
        target = np.array([reference.results[k] for k in ("first_crack", "peak")])
        sigma = target * np.array([reference.uncertainty[k] for k in ("first_crack", "peak")])
        out = out.with_name(out.stem + "_reference.json")
    tunnel = Tunnel.of_record(next(t for t in lab if t.type == "gauges"))
    twins = {material.twins[0]: {"specimens": [tunnel_twin(tunnel, material.twins[0], seed, material.bond_gap,
                                                           material.fraction)[0] for seed in material.twin_seeds]}}
    calibrated = np.array([np.log(law["tensile"]), np.log(law["cohesion"]), law["tan_phi"]])
    free = list(free)

    def evaluate(theta):
        t0 = time.perf_counter()
        stage = predict_failure(tunnel, twins, material, (law["kn"], law["kt"], float(np.exp(theta[0])),
                                                          float(np.exp(theta[1])), float(theta[2])))
        mean = np.array([[r["first_crack"]["load"], r["peak"]["load"]] for r in stage["records"]]).mean(axis=0)
        jac = stage["jacobian"].mean(axis=0)[:, free]
        r = (mean - target) / sigma
        row = {"log_tensile_offset": float(theta[0] - calibrated[0]),
               "log_cohesion_offset": float(theta[1] - calibrated[1]),
               "tensile": float(np.exp(theta[0])), "cohesion": float(np.exp(theta[1])), "tan_phi": float(theta[2]),
               "first_crack_load": float(mean[0]), "peak_load": float(mean[1]),
               "scaled_residuals": r.tolist(), "loss": float(0.5 * r @ r), "seconds": time.perf_counter() - t0}
        print(json.dumps(row), flush=True)
        return row, r, jac / sigma[:, None]

    theta = np.array([calibrated[0] + np.log(start[0]), calibrated[1] + np.log(start[1]), start[2]])
    history, damping = [], 1e-3
    row, r, J = evaluate(theta)
    history.append(row)
    while len(history) < args.evaluations and row["loss"] > 1e-4:
        A = J.T @ J
        step = np.zeros(3)
        step[free] = -np.linalg.solve(A + damping * np.diag(np.diag(A)), J.T @ r)
        if theta[2] + step[2] < 0.0:  # a step past tan phi = 0 is cut to half the way there
            step *= 0.5 * theta[2] / -step[2]
        trial_row, trial_r, trial_J = evaluate(theta + step)
        history.append(trial_row)
        if trial_row["loss"] < row["loss"]:
            theta, row, r, J, damping = theta + step, trial_row, trial_r, trial_J, damping / 10.0
        else:  # a rejected step (the loads are piecewise smooth): a much shorter one next
            damping = max(10.0 * damping, 1.0)
    covariance = np.linalg.inv(J.T @ J)  # of the free parameters, from the record's standard errors
    fitted = {}
    for k, i in enumerate(free):
        name = NAMES[i]
        if i < 2:  # fitted in log
            fitted.update({name: float(np.exp(theta[i])),
                           f"{name}_relative_error": float(np.exp(theta[i] - calibrated[i]) - 1.0),
                           f"std_log_{name}": float(np.sqrt(covariance[k, k]))})
        else:
            fitted.update({name: float(theta[i]), f"{name}_error": float(theta[i] - calibrated[i]),
                           f"std_{name}": float(np.sqrt(covariance[k, k]))})
    result = {"material": args.material, "target_record": args.target,
              "fitted_parameters": [NAMES[i] for i in free],
              "target": {"first_crack_load": float(target[0]), "peak_load": float(target[1]),
                         "standard_errors": sigma.tolist()},
              "calibrated": {name: law[name] for name in NAMES},
              "start": {"tensile": float(law["tensile"] * start[0]), "cohesion": float(law["cohesion"] * start[1]),
                        "tan_phi": float(start[2])},
              "fitted": fitted, "evaluations": history}
    if args.target == "reference":
        result["strengths"] = strengths(material, law, theta)
    out.write_text(json.dumps(result, indent=1))
    print(json.dumps(result["fitted"], indent=1))


def strengths(material, law, theta) -> dict:
    """The ensemble mean UCS and direct tensile strength (Pa, with standard errors) of the
    material's fitted rectangles at its calibrated law and at the fitted ``theta``."""
    rectangles, _ = material.strength_specimens("rectangle")
    ensembles = strength_ensembles(material, rectangles)
    out = {}
    for name, bonds in (("calibrated", (law["tensile"], law["cohesion"], law["tan_phi"])),
                        ("fitted", (float(np.exp(theta[0])), float(np.exp(theta[1])), float(theta[2])))):
        out[name] = {}
        for test, ensemble in ensembles.items():
            mean, _, se = mean_and_spread(np.asarray(ensemble(law["kn"], law["kt"], *bonds)))
            out[name][test] = {"mean": float(mean), "se": float(se)}
        print(name, json.dumps(out[name]), flush=True)
    return out


if __name__ == "__main__":
    main()
