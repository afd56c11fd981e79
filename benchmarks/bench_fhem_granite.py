"""Benchmark: Lac du Bonnet granite as an FHEM on random cells (E, nu, UCS and BTS).

The FHEM's cells carry the lab's E and nu, so its elastic targets hold by construction;
its strengths live in the interfaces (:mod:`calibration.lab.fhem`). On random convex
cells (``mesh="voronoi"``) with ``c / tan phi`` below ``T``, UCS/BTS rises with the
interfaces' friction alone (``results/fhem_strength.json``, "voronoi_summary"), so
:func:`calibration.jobs.fhem_fit.fit_fhem_friction` finds the ``tan phi`` that gives the
lab's UCS/BTS as the ratio of the mean strengths over ``--meshes`` meshes, and ``T`` and
``c`` from its BTS. The fitted law is then run on every mesh (the spread), on meshes
of ``--check-cells`` cells (is the specimen representative?) and in biaxial tests at
``--confinements`` (fractions of the lab's UCS) between sliding platens (under a
confinement the glued corners crack and can leave a side cell without support), whose
envelope gives the material's friction angle and Hoek-Brown ``m_i``
(:func:`calibration.studies.envelope.mohr_coulomb`, :func:`~calibration.studies.envelope.hoek_brown`)
against the rock's; a mesh whose test converges in no increment is counted, not
averaged. ``--tan-phi`` skips the fit: T and c then come from one evaluation there.

The UCS rectangle has glued platens; the Brazilian disc ``--bts-platens`` (default
sliding: the split halves part, so the peak is the splitting load).

Writes ``results/fhem_granite.json``. Run:
``python benchmarks/bench_fhem_granite.py [--cells 8] [--meshes 8] [--c-over-t 1] [--check-cells 12]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from calibration.studies.envelope import hoek_brown, mohr_coulomb
from calibration.jobs.fhem_fit import fit_fhem_friction, mean_ratio
from calibration.lab.fhem import fhem_brazilian, fhem_strength, fhem_uniaxial
from jaxdem.errors import InvalidParameterError

HERE = Path(__file__).parent
E, NU, UCS, BTS = 69e9, 0.26, 200e6, 9e6  # Lac du Bonnet granite (calibration/examples/granite/lab.toml)
UNCERTAINTY = {"E": 0.01, "UCS": 0.05, "BTS": 0.05}  # relative, as the lab file states
ROCK = {"phi_deg": (50.0, 60.0), "m_i": 28.0}  # Lac du Bonnet's intact envelope (Martin 1997; Hoek-Brown m_i)


def specimens(cells, meshes, bts_platens):
    return ([fhem_uniaxial(cells, mesh="voronoi", seed=s) for s in range(meshes)],
            [fhem_brazilian(cells, mesh="voronoi", seed=s, platens=bts_platens) for s in range(meshes)])


def strengths(tests, tensile, cohesion, tan_phi, confinement=0.0):
    """Per mesh: ``(strength, secant modulus)``, NaN where no increment converged."""
    out = []
    for t in tests:
        try:
            out.append(fhem_strength(t, E, NU, tensile, cohesion, tan_phi, confinement=confinement)[:2])
        except InvalidParameterError:
            out.append((np.nan, np.nan))
    return np.array(out)


def envelope(cells, meshes, law, fractions):
    """``sigma_1`` per mesh at ``sigma_3 = fractions * UCS`` (sliding platens) and the fits
    of its means over the meshes that converged."""
    tests = [fhem_uniaxial(cells, mesh="voronoi", seed=s, platens="sliding") for s in range(meshes)]
    sigma_3 = np.asarray(fractions) * UCS
    sigma_1 = np.array([strengths(tests, *law, confinement=s3)[:, 0] for s3 in sigma_3])
    mean = np.nanmean(sigma_1, axis=1)
    out = {"platens": "sliding", "sigma_3": sigma_3.tolist(), "sigma_1_mean": mean.tolist(),
           "sigma_1_std": np.nanstd(sigma_1, axis=1, ddof=1).tolist(), "sigma_1": sigma_1.tolist(),
           "failed": np.isnan(sigma_1).sum(axis=1).tolist(), "rock": ROCK}
    out["phi_deg"], out["cohesion"], out["sigma_c"] = mohr_coulomb(sigma_3, mean)
    try:
        out["m_i"] = hoek_brown(sigma_3, mean)[0]
    except InvalidParameterError as error:  # the peaks rise faster than the criterion's parabola
        out["m_i"], out["m_i_error"] = None, str(error)
    return out


def _stats(values):
    return {"mean": float(np.nanmean(values)), "std": float(np.nanstd(values, ddof=1)), "values": values.tolist(),
            "failed": int(np.isnan(values).sum())}


def summary(uniaxial, brazilian, law):
    u, b = strengths(uniaxial, *law), strengths(brazilian, *law)
    return {"UCS": _stats(u[:, 0]), "BTS": _stats(b[:, 0]), "modulus": _stats(u[:, 1]),
            "ratio": float(np.nanmean(u[:, 0]) / np.nanmean(b[:, 0])),
            "cells": [t.mesh.n_cells for t in uniaxial[:1] + brazilian[:1]]}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=8)
    parser.add_argument("--meshes", type=int, default=8)
    parser.add_argument("--c-over-t", type=float, default=1.0)
    parser.add_argument("--bts-platens", choices=("glued", "sliding"), default="sliding")
    parser.add_argument("--check-cells", type=int, default=12)
    parser.add_argument("--confinements", type=float, nargs="+", default=[0.0, 0.05, 0.1])
    parser.add_argument("--bracket", type=float, nargs=2, default=[2.5, 3.5], help="of tan phi")
    parser.add_argument("--tol", type=float, default=0.05, help="on UCS/BTS, relative (the lab's 5 %%)")
    parser.add_argument("--tan-phi", type=float, default=None, help="skip the fit")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    uniaxial, brazilian = specimens(args.cells, args.meshes, args.bts_platens)
    path = args.out / "fhem_granite.json"
    stored = json.loads(path.read_text()) if path.exists() else {}
    resumed = args.tan_phi is not None and stored.get("law", {}).get("tan_phi") == args.tan_phi
    t0 = time.perf_counter()
    if resumed:  # the stored fit and its strengths at this tan phi
        tensile, cohesion, tan_phi = (stored["law"][k] for k in ("T", "c", "tan_phi"))
        fit = stored["fit"]
    elif args.tan_phi is None:
        tensile, cohesion, tan_phi, ratio, evaluations = fit_fhem_friction(
            uniaxial, brazilian, E, NU, UCS, BTS, args.c_over_t, bracket=tuple(args.bracket), tol=args.tol,
            log=lambda x, r: print(f"tan phi {x:.4f}: UCS/BTS {r:.3f}  ({time.perf_counter() - t0:.0f} s)",
                                   flush=True))
        fit = {"ratio": ratio, "evaluations": evaluations, "run_s": time.perf_counter() - t0}
    else:
        tan_phi = args.tan_phi
        ratio, per_t = mean_ratio(uniaxial, brazilian, E, NU, BTS, args.c_over_t, tan_phi, False, 1e3)
        tensile = BTS / per_t
        cohesion = args.c_over_t * tensile
        fit = {"ratio": ratio, "evaluations": 1, "run_s": time.perf_counter() - t0}
    law = (tensile, cohesion, tan_phi)
    out = {"lab": {"E": E, "nu": NU, "UCS": UCS, "BTS": BTS, "uncertainty": UNCERTAINTY},
           "options": vars(args) | {"out": str(args.out)},
           "law": {"T": tensile, "c": cohesion, "tan_phi": tan_phi, "phi_deg": float(np.degrees(np.arctan(tan_phi))),
                   "c_over_t": args.c_over_t},
           "fit": fit, "fitted": stored["fitted"] if resumed and "fitted" in stored else summary(uniaxial, brazilian, law)}
    print(json.dumps(out["law"]), json.dumps(out["fit"]), flush=True)
    fitted = out["fitted"]
    model = {"E": fitted["modulus"]["mean"], "UCS": fitted["UCS"]["mean"], "BTS": fitted["BTS"]["mean"]}
    lab = {"E": E, "UCS": UCS, "BTS": BTS}
    out["targets"] = {key: {"model": v, "within": abs(v / lab[key] - 1) <= UNCERTAINTY[key]} for key, v in model.items()}
    out["targets"]["nu"] = {"model": NU, "within": True, "note": "the cells' own nu"}
    args.out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1))
    print(json.dumps(out["fitted"]), json.dumps(out["targets"]), flush=True)
    out["envelope"] = envelope(args.cells, args.meshes, law, args.confinements)
    path.write_text(json.dumps(out, indent=1))
    print(json.dumps(out["envelope"]), flush=True)
    if args.check_cells:
        out["check"] = summary(*specimens(args.check_cells, args.meshes, args.bts_platens), law)
        path.write_text(json.dumps(out, indent=1))
    for key in ("fitted", "check"):
        if key in out:
            r = out[key]
            print(f"{key}: cells {r['cells']}  UCS {r['UCS']['mean'] / 1e6:.1f} +- {r['UCS']['std'] / 1e6:.1f} MPa  "
                  f"BTS {r['BTS']['mean'] / 1e6:.2f} +- {r['BTS']['std'] / 1e6:.2f} MPa  ratio {r['ratio']:.2f}  "
                  f"modulus {r['modulus']['mean'] / E:.4f} E", flush=True)


if __name__ == "__main__":
    main()
