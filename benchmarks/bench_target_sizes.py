"""Benchmark: the four-target fit's law on other specimen sizes (``calibration.jobs.targets``).

Reads a law from a ``result.json`` of ``python -m calibration targets`` and reads the UCS
(located peak, glued platens) and the BTS (the Brazilian disc's first crack, sliding
platens) on the shipped rectangles and discs of each ``--disks`` size, 8 packings each:
whether UCS/BTS and the strengths hold with size. Writes ``results/target_sizes.json``
(one entry per size, added to the file). Run:
``python benchmarks/bench_target_sizes.py [--law reports/targets/result.json] [--disks 120 500]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from calibration.jobs.targets import TargetFit, TargetSetup

HERE = Path(__file__).parent


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--law", type=Path, default=HERE.parent / "reports" / "targets" / "result.json")
    parser.add_argument("--disks", type=int, nargs="+", default=[120, 500])
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    fitted = json.loads(args.law.read_text())
    law = tuple(fitted["law"].values())
    path = args.out / "target_sizes.json"
    found = json.loads(path.read_text()) if path.exists() else {"law": fitted["law"], "sizes": {}}
    if found["law"] != fitted["law"]:
        found = {"law": fitted["law"], "sizes": {}}
    for n in args.disks:
        t0 = time.perf_counter()
        reading = TargetFit(TargetSetup(reach=fitted["setup"]["reach"], disks=n)).evaluate(*law)
        ucs, bts = np.asarray(reading["UCS"]), np.asarray(reading["BTS"])
        found["sizes"][str(n)] = {**reading, "UCS mean": ucs.mean(), "UCS std": ucs.std(ddof=1), "BTS mean": bts.mean(),
                                  "BTS std": bts.std(ddof=1), "ratio": ucs.mean() / bts.mean(),
                                  "run_s": time.perf_counter() - t0}
        print(f"{n} disks: UCS {ucs.mean() / 1e6:.1f} +- {ucs.std(ddof=1) / 1e6:.1f} MPa (bracketed "
              f"{sum(reading['UCS bracketed'])}/{ucs.size}), BTS first crack {bts.mean() / 1e6:.2f} +- "
              f"{bts.std(ddof=1) / 1e6:.2f} MPa, UCS/BTS {ucs.mean() / bts.mean():.2f}, "
              f"{found['sizes'][str(n)]['run_s']:.0f} s", flush=True)
        args.out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(found, indent=1))


if __name__ == "__main__":
    main()
