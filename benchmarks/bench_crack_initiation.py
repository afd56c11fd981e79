"""Benchmark: crack initiation in the UCS test of the main job's material, read several ways.

For each rectangle size of ``--sizes`` (the main job's 8 packings, its law from
``reports/main_job/result.json``) the UCS record through its peak with the lateral strain
gauge (:func:`~calibration.jobs.main_job.gauged_ucs_test`, the main job's), and per rectangle: the
first bond break, the departure reading of the main job
(:func:`~calibration.lab.crack_initiation.lateral_strain_initiation`) at every departure
of ``--departures`` (the main job's among them), the chord reading (the point of the path furthest below the straight
line from the origin to the peak's point), the share of the breaks up to the peak that
come below 0.3 of it, and the record's peak; all over the record's peak. Ensemble means
and standard deviations. Writes ``results/crack_initiation.json``.
Run: ``python benchmarks/bench_crack_initiation.py [--sizes 250 500]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from calibration.jobs.main_job import GRANITE, gauged_ucs_test
from calibration.lab.crack_initiation import DEPARTURE, lateral_strain_initiation

HERE = Path(__file__).parent
RESULT = HERE / "results" / "crack_initiation.json"


def chord_reading(stress, lateral) -> float:
    """The stress, over the last (the peak's), of the path's point furthest below the chord
    from the origin to the peak's point."""
    below = stress / stress[-1] * lateral[-1] - lateral
    return float(stress[int(np.argmax(below))] / stress[-1])


def rectangle_readings(rectangle, law, departures) -> dict:
    test, gauge = gauged_ucs_test(GRANITE, rectangle)
    t0 = time.perf_counter()
    record = test.record(*law, probes=gauge)
    seconds = time.perf_counter() - t0
    spl = float(test.stress_per_load)
    reading = lateral_strain_initiation(record, spl)
    stress, lateral = reading["path"]["stress"], reading["path"]["lateral"]
    low = np.flatnonzero(record.on_path[: record.peak + 1])[stress < 0.3 * stress[-1]]
    return {"peak": reading["peak"], "first_break": reading["first_crack_ratio"],
            "departure": {f"{d:g}": lateral_strain_initiation(record, spl, d)["ratio"] for d in departures},
            "chord": chord_reading(stress, lateral),
            "breaks_below_0.3_peak": float((low[-1] + 1) / (record.peak + 1)) if low.size else 0.0,
            "lateral_at_peak_over_elastic": float(lateral[-1] / (lateral[0] / stress[0] * stress[-1])),
            "unsettled_to_peak": int(record.unsettled[: record.peak + 1].sum()), "events": int(record.load.size),
            "seconds": seconds}


def summary(rows, key) -> dict:
    values = np.array([key(r) for r in rows])
    return {"mean": float(values.mean()), "std": float(values.std(ddof=1)), "members": values.tolist()}


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument("--sizes", type=int, nargs="+", default=[250, 500])
    parser.add_argument("--departures", type=float, nargs="+", default=[0.02, 0.05, 0.1, 0.25])
    args = parser.parse_args(argv)
    departures = sorted(set(args.departures) | {DEPARTURE})  # the main job's among them
    shipped = json.loads((HERE.parent / "reports" / "main_job" / "result.json").read_text())["law"]
    law = tuple(shipped[k] for k in ("kn", "kt", "tensile", "cohesion", "tan_phi"))
    result = {"law": shipped, "sizes": {}}
    for n in args.sizes:
        rectangles, _ = GRANITE.strength_specimens("rectangle", n=n)
        rows = [rectangle_readings(r, law, departures) for r in rectangles]
        out = {"rectangles": rows, "first_break": summary(rows, lambda r: r["first_break"]),
               "chord": summary(rows, lambda r: r["chord"]),
               "breaks_below_0.3_peak": summary(rows, lambda r: r["breaks_below_0.3_peak"]),
               "peak": summary(rows, lambda r: r["peak"])}
        for d in departures:
            out[f"departure {d:g}"] = summary(rows, lambda r, d=d: r["departure"][f"{d:g}"])
        result["sizes"][str(n)] = out
        main = out[f"departure {DEPARTURE:g}"]
        print(f"{n} disks: first break {out['first_break']['mean']:.3f}, departure {DEPARTURE:g} "
              f"{main['mean']:.3f} +- {main['std']:.3f}, chord "
              f"{out['chord']['mean']:.3f} +- {out['chord']['std']:.3f}", flush=True)
        RESULT.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
