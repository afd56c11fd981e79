"""Benchmark: how the scaled model's reference failure record moves with the granite's
fracture toughness, its least known input.

The reference (``calibration/examples/granite/make_lab.py --failure``) takes the
interfaces' fracture energy from the lab file's ``KIC`` (an estimate, +-30 %) as
``G = KIC^2 / E``. Here ``G`` is scaled by each ``--factors`` value (0.5 and 2 bracket
``KIC`` +-30 %: 0.49 and 1.69), the interfaces' ``T`` and ``c`` are fitted again to the lab's
direct tensile strength and UCS exactly as the reference's are (the lab's rectangle at 5 mm
cells, 8 meshes, :func:`~calibration.jobs.fhem_fit.fit_fhem_softening`), and the block runs
to failure on ``--meshes`` meshes at ``--cells-per-radius``. The shipped record at the same
refinement is the factor-1 row. Per factor: the fitted law, its fit's strengths, the
first-crack and peak loads (mean +- standard error over the meshes), the sidewalls, the
first cracks' zones and the time. Writes ``results/fhem_reference_toughness.json``. Run:
``python benchmarks/bench_fhem_reference_toughness.py [--factors 0.5 2] [--meshes 8] [--cells-per-radius 8]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from calibration.fitting.labdata import load_lab
from calibration.jobs.fhem_fit import fit_fhem_softening
from calibration.lab.fhem import InterfaceLaw, fhem_uniaxial
from calibration.lab.fhem_tunnel import failure_summary, fhem_failure_record, spread
from calibration.lab.material import LAB
from calibration.lab.scaled_model import Tunnel

HERE = Path(__file__).parent
SHIPPED = HERE.parent / "calibration" / "examples" / "granite" / "tunnel_failure.json"  # the shipped reference


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--factors", type=float, nargs="+", default=[0.5, 2.0])
    parser.add_argument("--meshes", type=int, default=8)
    parser.add_argument("--cells-per-radius", type=int, default=8)
    parser.add_argument("--out", type=Path, default=HERE / "results" / "fhem_reference_toughness.json")
    args = parser.parse_args()
    results = {k: v for t in load_lab(LAB) for k, v in t.results.items()}
    shipped = json.loads(SHIPPED.read_text())
    inputs, law = shipped["inputs"], InterfaceLaw(**shipped["law"])
    E, nu, teeth, tunnel = inputs["E"], inputs["nu"], inputs["teeth"], Tunnel()
    width = next(t for t in load_lab(LAB) if t.type == "uniaxial").specimen["width"]
    a = shipped["fit"]["cell_size"]
    rectangles = [fhem_uniaxial(width / (np.sqrt(3.0) * a), a=a, mesh="voronoi", seed=s) for s in range(args.meshes)]
    rows = [{"factor": 1.0, "law": shipped["law"], "fit": shipped["fit"]["strengths"],
             "summary": next(s for s in shipped["summary"] if s["cells_per_radius"] == args.cells_per_radius)}]
    for factor in args.factors:
        t0 = time.perf_counter()
        start = InterfaceLaw(law.tensile, law.cohesion, law.tan_phi, factor * law.fracture_energy)
        fitted, strengths, iterations = fit_fhem_softening(rectangles, E, nu, results["UCS"], results["DTS"], start,
                                                           teeth)
        t1 = time.perf_counter()
        records = [fhem_failure_record(tunnel, args.cells_per_radius, seed, E, nu, fitted, teeth)[0]
                   for seed in range(args.meshes)]
        for r in records:  # the paths are in the shipped record; here only the loads and places
            r.pop("path"), r.pop("cracks")
        rows.append({"factor": factor, "law": vars(fitted), "iterations": iterations,
                     "fit": {k: spread(v) for k, v in strengths.items()}, "summary": failure_summary(records)[0],
                     "records": records, "seconds": {"fit": t1 - t0, "records": time.perf_counter() - t1}})
        s, mpa = rows[-1]["summary"], 1e-6 / (tunnel.width * tunnel.thickness)  # N -> MPa nominal
        print(f"G x {factor:g}: T {fitted.tensile / 1e6:.2f}, c {fitted.cohesion / 1e6:.2f} MPa ({iterations} "
              f"iterations); first crack {s['first_crack']['mean'] * mpa:.2f} +- {s['first_crack']['se'] * mpa:.2f}, "
              f"peak {s['peak']['mean'] * mpa:.1f} +- {s['peak']['se'] * mpa:.1f} MPa nominal; "
              f"{t1 - t0:.0f} + {time.perf_counter() - t1:.0f} s", flush=True)
        args.out.write_text(json.dumps({"cells_per_radius": args.cells_per_radius, "meshes": args.meshes,
                                        "rows": rows}, indent=1) + "\n")
    print("wrote", args.out)


if __name__ == "__main__":
    main()
