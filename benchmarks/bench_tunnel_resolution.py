"""Benchmark: the scaled model's failure predicted at three twin resolutions, and the size
effect it implies.

The main job predicts the scaled model's failure on its coarsest twins (disks of 5 mm mean
radius). Here the material bonded within one mean radius (the law of
``bench_reach_material.py --reach 1``, ``reports/reach_1/result.json``) is
loaded through failure (:class:`~calibration.lab.scaled_model.TunnelFailure`, the
saw-tooth path until the load has fallen 30 % below its peak) on the shipped twins of
every resolution in ``--radii``, 8 packings each. On a finer twin the bond strengths scale
with the disk radius (:meth:`~calibration.lab.material.Material.bonds_at`): the 250-disk
specimens the law was fitted on then have the same strengths at every resolution, so the
twins differ only in how many mean radii wide the block is. Per twin: the first crack's
load, place and zone, the load at each zone's first crack, the order of the zones, the
peak, the bonds broken at the peak, the events and the run time. Per resolution: ensemble
means with standard errors, nominal (load over width) and against the lab's strengths
(sidewall onset: the elastic tangential stress there over the UCS,
:func:`~calibration.lab.block_stress.stress_factors`). Across resolutions:
``mean = A (width / r)^(-beta)`` fitted to the first-crack and peak loads
(:func:`~jaxdem.stochastic.statistics.size_effect_fit`). Writes
``results/tunnel_resolution.{json,png}`` after every twin and resumes from the JSON. Run:
``python benchmarks/bench_tunnel_resolution.py [--radii 5e-3 3.5e-3 2.5e-3] [--seeds 8]``.
``--material main_job`` runs the main job's material (bonds within 1.6 mean radii, the law
of ``reports/main_job/result.json``) and writes ``results/tunnel_resolution_main_job.*``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from calibration.fitting.labdata import load_lab
from calibration.jobs.main_job import GRANITE
from calibration.lab.block_stress import stress_factors
from calibration.lab.material import LAB
from calibration.lab.scaled_model import ZONES, Tunnel, TunnelFailure, failure_record, tunnel_twin
from jaxdem.stochastic.statistics import mean_and_spread, size_effect_fit

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from bench_reach_material import REACH_1  # noqa: E402
from plots import loglog_curves  # noqa: E402

# per --material: the material, the report whose law it runs, the result file
MATERIALS = {"reach_1": (REACH_1, "reach_1", HERE / "results" / "tunnel_resolution.json"),
             "main_job": (GRANITE, "main_job", HERE / "results" / "tunnel_resolution_main_job.json")}


def run_twin(tunnel, material, radius, seed, law) -> dict:
    """One twin of ``material`` through failure at ``law`` with its bonds scaled to ``radius``."""
    twin, origin = tunnel_twin(tunnel, radius, seed, material.bond_gap, material.fraction)
    tensile, cohesion = material.bonds_at(radius, law["tensile"], law["cohesion"])
    t0 = time.perf_counter()
    test = TunnelFailure(tunnel, twin, material.bond_reach, material.closing_gap)
    record = failure_record(test, test.run(law["kn"], law["kt"], tensile, cohesion, law["tan_phi"]))
    return {"seed": seed, "origin": origin, "disks": int(twin.packing.n), "seconds": time.perf_counter() - t0,
            **{k: record[k] for k in ("first_crack", "zone_load", "order", "events", "cracked_fraction",
                                      "bracketed")},
            "peak": record["peak"]["load"]}


def resolution_summary(radius, runs, tunnel, lab) -> dict:
    """Ensemble means and standard errors of one resolution's twins (loads in N, nominal in Pa)."""
    width = tunnel.width * tunnel.thickness

    def stat(values):  # a zone no twin cracked in before its peak: n = 0, NaN
        if len(values) < 2:
            mean, std, se = (float(values[0]) if values else np.nan), 0.0, 0.0
        else:
            mean, std, se = mean_and_spread(np.asarray(values, float))
        return {"mean": float(mean), "std": float(std), "se": float(se), "n": len(values)}

    side = [r["zone_load"]["sidewall"] for r in runs if "sidewall" in r["zone_load"]]
    sidewall = stress_factors(tunnel.width, tunnel.radius, lab["nu"])[1]
    return {"radius": radius, "twins": len(runs), "width_over_radius": tunnel.width / radius,
            "disks": stat([r["disks"] for r in runs]),
            "first_crack_load": stat([r["first_crack"]["load"] for r in runs]),
            "peak_load": stat([r["peak"] for r in runs]),
            "first_crack_nominal": stat([r["first_crack"]["load"] / width for r in runs]),
            "peak_nominal": stat([r["peak"] / width for r in runs]),
            "peak_over_ucs": stat([r["peak"] / width / lab["UCS"] for r in runs]),
            "sidewall_onset_over_ucs": stat([sidewall * s / width / lab["UCS"] for s in side]),
            "zone_first_crack_nominal": {z: stat([r["zone_load"][z] / width for r in runs if z in r["zone_load"]])
                                         for z in ZONES},
            "first_crack_zone": {z: sum(r["first_crack"]["zone"] == z for r in runs) for z in ZONES},
            "observed_order": sum(r["order"][: len(ZONES)] == list(ZONES) for r in runs),
            "cracked_fraction": stat([r["cracked_fraction"] for r in runs]),
            "events": stat([r["events"] for r in runs]),
            "seconds": stat([r["seconds"] for r in runs])}


def size_effect(summaries, key) -> dict:
    """``beta`` of ``mean = A (width / r)^(-beta)`` over the resolutions, with its standard error."""
    done = [s for s in summaries if s["twins"] > 1]
    if len(done) < 2:
        return {}
    fit = size_effect_fit([s["width_over_radius"] for s in done], [s[key]["mean"] for s in done],
                          [s[key]["se"] for s in done])
    return {"exponent": fit.exponent, "exponent_se": fit.exponent_se, "amplitude": fit.amplitude}


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument("--radii", type=float, nargs="+", default=[5e-3, 3.5e-3, 2.5e-3])
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--material", choices=sorted(MATERIALS), default="reach_1")
    args = parser.parse_args(argv)
    material, report, result = MATERIALS[args.material]
    law = json.loads((HERE.parent / "reports" / report / "result.json").read_text())["law"]
    tests = load_lab(LAB)
    tunnel = Tunnel.of_record(next(t for t in tests if t.type == "gauges"))
    lab = {k: v for t in tests for k, v in t.results.items() if k in ("nu", "UCS", "DTS", "BTS")}
    stored = json.loads(result.read_text()) if result.exists() else {}
    runs = stored.get("runs", {}) if stored.get("law") == law else {}
    for radius in args.radii:
        done = runs.setdefault(f"{radius:g}", [])
        for seed in range(args.seeds):
            if any(r["seed"] == seed for r in done):
                continue
            done.append(run_twin(tunnel, material, radius, seed, law))
            r = done[-1]
            print(f"r = {radius * 1e3:g} mm, seed {seed}: {r['disks']} disks, first crack "
                  f"{r['first_crack']['load'] / 1e3:.0f} kN ({r['first_crack']['zone']}), peak {r['peak'] / 1e3:.0f} kN, "
                  f"{r['events']} events, {r['seconds']:.0f} s", flush=True)
            write(result, material, law, lab, tunnel, runs, args.radii)
    write(result, material, law, lab, tunnel, runs, args.radii)


def write(result_path, material, law, lab, tunnel, runs, radii) -> None:
    summaries = [resolution_summary(r, runs[f"{r:g}"], tunnel, lab) for r in radii if runs.get(f"{r:g}")]
    result = {"law": law, "lab": lab, "bond_scaling": "N+ and c proportional to the mean disk radius",
              "summary": summaries,
              "size_effect": {k: size_effect(summaries, k) for k in ("first_crack_load", "peak_load")},
              "runs": runs}
    result_path.write_text(json.dumps(result, indent=1))
    curves = {name: [(s["width_over_radius"], s[key]["mean"] / 1e6) for s in summaries]
              for name, key in (("first crack", "first_crack_nominal"), ("peak", "peak_nominal"))}
    curves["sidewall's first crack"] = [(s["width_over_radius"], s["zone_first_crack_nominal"]["sidewall"]["mean"] / 1e6)
                                        for s in summaries]
    loglog_curves(curves,
                  result_path.with_suffix(".png"), "block width / mean disk radius", "nominal stress (MPa)",
                  f"scaled model through failure (bonds within {material.reach:g} mean radii): twin resolution")


if __name__ == "__main__":
    main()
