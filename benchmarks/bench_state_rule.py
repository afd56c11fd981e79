"""Benchmark: the crack-state rule at unsettled events, on the main job's failure stage.

Where holonomic friction on closed cracks admits no consistent set of crack states, the
saw-tooth record goes on from the last state its iteration tried
(:func:`~jaxdem.solve.brittle_peak.saw_tooth_sequence` under a
:class:`~jaxdem.solve.brittle_peak.StateRule`): its first ``bulk`` iterations change every
violating contact at once, the rest one at a time (least index first), ``iterations`` in
all; every record runs under :data:`~jaxdem.solve.brittle_peak.GO_ON`. With no consistent
state there is no unique record past the first unsettled event; this measures how much
the rule moves it and what it costs. For each material of
``--materials`` (the main job's, bonds within 1.6 mean radii, and ``reach_1``, within one;
each at the law of its shipped ``reports/NAME/result.json``) and each rule
``BULK:ITERATIONS`` of ``--rules``, the 8 twins of 5 mm disks
(:class:`~calibration.lab.scaled_model.TunnelFailure`) are run through failure (the record
alone, no Jacobians); per twin the time, the events, the unsettled events (in all and up
to the peak), the first-crack and the peak load; per rule their sums, ensemble means with
standard errors and the peaks against the first rule's. The strength search goes on past
unsettled events under the same rule (the main job's specimens have a closing gap), so
``--parts scan`` also runs the scan of ``N+ / c`` that starts each material's strength
fit (:func:`~calibration.jobs.main_job.fit_strengths`: the 8 fitted rectangles' mean UCS
over mean direct tensile strength at each of ``Material.ratios``, ``N+`` from the lab's
tensile strength) under each rule. Writes ``results/state_rule.json``, keeping the parts it
does not run. Run: ``python benchmarks/bench_state_rule.py [--rules 1:81 10:10 1:41]
[--materials main_job reach_1] [--parts records scan]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from calibration.fitting.labdata import load_lab
from calibration.jobs.main_job import GRANITE, strength_ensembles
from calibration.lab.material import LAB
from calibration.lab.scaled_model import Tunnel, TunnelFailure, failure_record, tunnel_twin
from jaxdem.solve.brittle_peak import GO_ON, StateRule
from jaxdem.stochastic.statistics import mean_and_spread

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from bench_reach_material import REACH_1  # noqa: E402

RESULT = HERE / "results" / "state_rule.json"
MATERIALS = {"main_job": GRANITE, "reach_1": REACH_1}  # the shipped reports whose law each runs at


def run_rule(tests, law, rule: StateRule) -> dict:
    """Every twin of ``tests`` through failure under ``rule`` at its unsettled events."""
    twins = []
    for test in tests:
        t0 = time.perf_counter()
        r = failure_record(test, test.run(*law, rule=rule))
        twins.append({"seconds": time.perf_counter() - t0, "events": r["events"],
                      "unsettled": r["unsettled"]["events"], "unsettled_to_peak": r["unsettled"]["to_peak"],
                      "first_crack_load": r["first_crack"]["load"], "peak_load": r["peak"]["load"]})
        print(f"rule {rule.bulk}:{rule.iterations}: {twins[-1]}", flush=True)
    peak = mean_and_spread(np.array([t["peak_load"] for t in twins]))
    first = mean_and_spread(np.array([t["first_crack_load"] for t in twins]))
    return {"bulk": rule.bulk, "iterations": rule.iterations, "twins": twins,
            "seconds": sum(t["seconds"] for t in twins), "events": sum(t["events"] for t in twins),
            "unsettled": sum(t["unsettled"] for t in twins),
            "unsettled_to_peak": sum(t["unsettled_to_peak"] for t in twins),
            "first_crack_load": first[0], "first_crack_se": first[2], "peak_load": peak[0], "peak_se": peak[2]}


def scan_rule(material, law, n_plus: float, rule: StateRule) -> dict:
    """UCS over direct tensile strength (ensemble means) of ``material``'s fitted rectangles
    at each of its ``ratios`` of ``N+ / c``, ``N+ = n_plus``, the search going on under ``rule``."""
    t0 = time.perf_counter()
    rectangles, _ = material.strength_specimens("rectangle")
    ensembles = strength_ensembles(material, rectangles, rule)
    ratios = []
    for ratio in material.ratios:
        ucs, dts = (np.asarray(e(law[0], law[1], n_plus, n_plus / ratio, law[4])) for e in ensembles.values())
        ratios.append(float(ucs.mean() / dts.mean()))
    print(f"scan under {rule.bulk}:{rule.iterations}: {np.round(ratios, 1)}", flush=True)
    return {"bulk": rule.bulk, "iterations": rule.iterations, "ratios": list(material.ratios),
            "ucs_over_tensile": ratios, "seconds": time.perf_counter() - t0}


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument("--rules", nargs="+", default=[f"{GO_ON.bulk}:{GO_ON.iterations}", "10:10", "1:41"],
                        help="BULK:ITERATIONS, the first the default of the engine")
    parser.add_argument("--materials", nargs="+", choices=sorted(MATERIALS), default=sorted(MATERIALS))
    parser.add_argument("--parts", nargs="+", choices=("records", "scan"), default=["records", "scan"])
    args = parser.parse_args(argv)
    lab = load_lab(LAB)
    tunnel = Tunnel.of_record(next(t for t in lab if t.type == "gauges"))
    n_plus = next(t for t in lab if t.type == "tension").results["DTS"] * 2.0 * GRANITE.mean_radius
    result = json.loads(RESULT.read_text()) if RESULT.exists() else {}
    for name in args.materials:
        material = MATERIALS[name]
        shipped = json.loads((HERE.parent / "reports" / name / "result.json").read_text())["law"]
        law = tuple(shipped[k] for k in ("kn", "kt", "tensile", "cohesion", "tan_phi"))
        stored = result.get(name, {}) if result.get(name, {}).get("law") == shipped else {}
        result[name] = {"law": shipped, "rules": stored.get("rules", []), "scan": stored.get("scan", [])}
        if "scan" in args.parts:
            result[name]["scan"] = [scan_rule(material, law, n_plus, StateRule(*map(int, rule.split(":"))))
                                    for rule in args.rules]
        if "records" not in args.parts:
            continue
        tests = [TunnelFailure(tunnel, tunnel_twin(tunnel, material.twins[0], seed, material.bond_gap,
                                                   material.fraction)[0], material.bond_reach, material.closing_gap)
                 for seed in material.twin_seeds]
        rules = [run_rule(tests, law, StateRule(*map(int, rule.split(":")))) for rule in args.rules]
        first = np.array([t["peak_load"] for t in rules[0]["twins"]])
        for r in rules:
            ratio = np.array([t["peak_load"] for t in r["twins"]]) / first - 1.0
            r["peak_against_first_rule"] = {"mean": float(ratio.mean()), "largest": float(np.abs(ratio).max())}
            print(f"{name}, {r['bulk']}:{r['iterations']}: {r['seconds']:.0f} s, {r['unsettled']} "
                  f"({r['unsettled_to_peak']}) of {r['events']} events unsettled, peak "
                  f"{r['peak_load'] / 1e6:.2f} +- {r['peak_se'] / 1e6:.2f} MN", flush=True)
        result[name]["rules"] = rules
    RESULT.write_text(json.dumps(result, indent=1) + "\n")
    print("wrote", RESULT)


if __name__ == "__main__":
    main()
