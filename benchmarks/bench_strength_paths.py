"""Benchmark: the strengths of the bonds-across-gaps material, on two paths, on the same
specimens and law.

- **saw-tooth** (the main job's): the hard brittle law event by event
  (:func:`~jaxdem.solve.brittle_peak.search` with ``open_only``), the peak's
  value and gradient from one adjoint solve
  (:class:`~calibration.lab.strength.StrengthEnsemble`): the ensemble means of the UCS and
  the direct tensile strength with their gradients in ``N+`` and ``c``, first call
  (compile and search) and a second call at another law (search only);
- **located peak** (the incremental hard law, Newton, the platen path re-centred on the
  peak: :meth:`~calibration.lab.virtual_lab.PlatenTest.located_peak`, with
  ``--located-rising`` increments below its fine window, default 480, where the
  refinement below has settled) on the first ``--located`` members of the UCS ensemble,
  for their time and their peaks against the saw-tooth's;
- **increment refinement** (``refinement``): on the first ``--refine-members`` UCS
  rectangles of ``--refine-disks`` disks, the located peak of the hard law (``width = 0``)
  with ``--rising`` increments below the fine window, and of the smoothed law
  (``width = 0.05``) with the most, against the saw-tooth peak of the same rectangle. A
  brittle material cracks progressively before its UCS peak (about 100 breaks in a
  120-disk rectangle): an increment that crosses many breaks at once breaks them together
  instead of one after another, so the incremental peak depends on the increment until
  the increments resolve the breaks.

Default: 8 packings of 500-disk rectangles, the law of the main job bonded within one mean radius
(``bench_reach_material.py --reach 1``, ``reports/reach_1/result.json``). Writes ``results/strength_paths.json``. Run:
``python benchmarks/bench_strength_paths.py [--disks 500] [--located 2] [--located-rising 480]
[--refine-disks 120] [--refine-members 8] [--rising 6 30 120 480] [--refinement-only]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from calibration.lab.material import Material
from calibration.lab.strength import StrengthEnsemble
from calibration.lab.virtual_lab import ensemble_tests, uniaxial_test

HERE = Path(__file__).parent


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument("--disks", type=int, default=500)
    parser.add_argument("--located", type=int, default=2)
    parser.add_argument("--located-rising", type=int, default=480)
    parser.add_argument("--refine-disks", type=int, default=120)
    parser.add_argument("--refine-members", type=int, default=8)
    parser.add_argument("--rising", type=int, nargs="+", default=[6, 30, 120, 480])
    parser.add_argument("--refinement-only", action="store_true", help="rerun the refinement, keep the rest")
    args = parser.parse_args(argv)
    law = json.loads((HERE.parent / "reports" / "reach_1" / "result.json").read_text())["law"]
    path = HERE / "results" / "strength_paths.json"
    if args.refinement_only:
        result = json.loads(path.read_text())
        result["refinement"] = refinement(Material(), law, args.refine_disks, args.refine_members, args.rising)
        path.write_text(json.dumps(result, indent=1))
        print(json.dumps(result["refinement"]["summary"], indent=1))
        return
    kn, kt, tensile, cohesion, tan_phi = (law[k] for k in ("kn", "kt", "tensile", "cohesion", "tan_phi"))
    reach, closing = law["reach"], law["closing_gap"]
    material = Material()
    rectangles, _ = material.strength_specimens("rectangle", args.disks)
    result = {"disks": args.disks, "packings": len(rectangles), "law": law, "saw_tooth": {}, "located": {}}

    t0 = time.perf_counter()
    ensembles = {name: StrengthEnsemble(rectangles, kind, reach, 3000, closing_gap=closing * material.mean_radius)
                 for name, kind in (("UCS", "uniaxial"), ("DTS", "tension"))}
    result["saw_tooth"]["build_s"] = time.perf_counter() - t0

    def means(t, c):
        return jnp.stack([jnp.mean(e(kn, kt, t, c, tan_phi)) for e in ensembles.values()])

    jacobian = jax.jit(jax.jacrev(means, argnums=(0, 1)))
    for call, scale in (("first", 1.0), ("second", 1.01)):
        t0 = time.perf_counter()
        jac = jax.block_until_ready(jacobian(tensile * scale, cohesion * scale))
        result["saw_tooth"][f"{call}_call_s"] = time.perf_counter() - t0
    members = {name: np.asarray(e(kn, kt, tensile, cohesion, tan_phi)) for name, e in ensembles.items()}
    result["saw_tooth"].update({"UCS_Pa": members["UCS"].tolist(), "DTS_Pa": members["DTS"].tolist(),
                                "jacobian": np.asarray(jac).tolist()})
    print(f"saw-tooth: means and Jacobian of 2 x {len(rectangles)} x {args.disks} disks: first call "
          f"{result['saw_tooth']['first_call_s']:.1f} s, second {result['saw_tooth']['second_call_s']:.1f} s; "
          f"UCS {members['UCS'].mean() / 1e6:.1f} MPa, DTS {members['DTS'].mean() / 1e6:.2f} MPa", flush=True)

    tests = ensemble_tests(rectangles[: args.located], uniaxial_test, reach, span_gaps=True, width=0.0,
                           rising=args.located_rising)
    peaks, seconds = [], []
    for k, test in enumerate(tests):
        t0 = time.perf_counter()
        peaks.append(float(test.located_peak(kn, kt, tensile, cohesion, tan_phi)[0]))
        seconds.append(time.perf_counter() - t0)
        print(f"located peak {k}: {peaks[-1] / 1e6:.1f} MPa in {seconds[-1]:.0f} s (saw-tooth "
              f"{members['UCS'][k] / 1e6:.1f} MPa)", flush=True)
    per_member = result["saw_tooth"]["second_call_s"] / (2 * len(rectangles))
    result["located"] = {"width": 0.0, "rising": args.located_rising, "UCS_Pa": peaks, "seconds": seconds,
                         "saw_tooth_over_located": (members["UCS"][: len(peaks)] / np.array(peaks)).tolist(),
                         "time_ratio_per_member": float(np.mean(seconds) / per_member)}
    result["refinement"] = refinement(material, law, args.refine_disks, args.refine_members, args.rising)
    path.write_text(json.dumps(result, indent=1))
    print(json.dumps({"located": result["located"], "refinement": result["refinement"]["summary"]}, indent=1))


def refinement(material, law, disks, members, risings) -> dict:
    """The located incremental UCS peak against the increments of its rising path (module
    docstring), per member, with the saw-tooth peak of the same rectangle."""
    kn, kt, tensile, cohesion, tan_phi = (law[k] for k in ("kn", "kt", "tensile", "cohesion", "tan_phi"))
    rectangles, _ = material.strength_specimens("rectangle", disks, tuple(range(members)))
    saw = np.asarray(StrengthEnsemble(rectangles, "uniaxial", law["reach"], 3000,
                                      closing_gap=law["closing_gap"] * material.mean_radius)(kn, kt, tensile, cohesion,
                                                                                            tan_phi))
    runs = []
    for width, rising in [(0.0, r) for r in risings] + [(0.05, max(risings))]:
        tests = ensemble_tests(rectangles, uniaxial_test, law["reach"], span_gaps=True, width=width, rising=rising)
        for k, test in enumerate(tests):
            t0 = time.perf_counter()
            peak = float(test.located_peak(kn, kt, tensile, cohesion, tan_phi)[0])
            runs.append({"member": k, "width": width, "rising": rising, "UCS_Pa": peak,
                         "saw_tooth_over_located": float(saw[k] / peak), "seconds": time.perf_counter() - t0})
            print(f"refinement: member {k}, width {width}, {rising} rising increments: located {peak / 1e6:.1f} MPa, "
                  f"saw-tooth {saw[k] / 1e6:.1f} MPa ({runs[-1]['seconds']:.0f} s)", flush=True)
    summary = []
    for width, rising in dict.fromkeys((r["width"], r["rising"]) for r in runs):
        ratio = np.array([r["saw_tooth_over_located"] for r in runs if (r["width"], r["rising"]) == (width, rising)])
        summary.append({"width": width, "rising": rising, "members": ratio.size,
                        "saw_tooth_over_located_mean": float(ratio.mean()),
                        "saw_tooth_over_located_std": float(ratio.std(ddof=1)) if ratio.size > 1 else 0.0,
                        "within_2_percent": int(np.sum(np.abs(ratio - 1.0) <= 0.02))})
    return {"disks": disks, "saw_tooth_UCS_Pa": saw.tolist(), "summary": summary, "runs": runs}


if __name__ == "__main__":
    main()
