"""Benchmark: the scaled model's failure record from the FHEM saw-tooth path.

The scaled block (300 mm square, 1 m slice, opening of radius 50 mm, glued platens: the
bottom held, the top moved down) on random convex cells around the opening
(:func:`jaxdem.geometry.voronoi.voronoi_mesh`), Trefftz cells with the lab's E and nu,
interfaces with a fracture energy run as an energy-regularised saw-tooth
(:func:`jaxdem.solve.sawtooth.fhem_saw_tooth`) until the load at the end of a
cascade has fallen 30 % below its peak. Per mesh: the first event's load and place, the
peak load, the load at which the first interface in each zone cracks through (roof and
floor: within 30 degrees of the vertical and 1.5 R of the centre; sidewalls: within 30
degrees of the horizontal and 1.5 R; remote: beyond 1.5 R), the order of those zones, the
gauges (crown and invert u_y, convergence) at the first event and at the peak, the path
a displacement-controlled platen records (travel, load and gauges at every event the
platen moved to reach), the cracks at the peak, and the run time. Per refinement:
ensemble means with standard errors; the error of the mean peak against the finest
refinement against the time per mesh (table and ``results/fhem_tunnel_failure_error_time.png``);
the crack maps at the peak of mesh 0 (``results/fhem_tunnel_failure_cracks.png``). With
``--ucs``, the law's own UCS on random cells (50 mm by 100 mm, glued platens) at the
finest refinement's cell size, over the same number of meshes: the sidewall's failure
read as its elastic tangential stress
(:func:`~calibration.lab.block_stress.stress_factors` times the nominal stress)
over that UCS. Writes ``results/fhem_tunnel_failure.json`` (or ``--out``; the figures are
named after it). Run:
``python benchmarks/bench_fhem_tunnel_failure.py [--cells-per-radius 4 6 8] [--meshes 8] [--ucs]``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from calibration.lab.block_stress import stress_factors
from calibration.lab.fhem import ALPHA, InterfaceLaw, fhem_uniaxial, saw_tooth_strength
from calibration.lab.fhem_tunnel import fhem_block, fhem_failure_record, zones_cracked_through
from calibration.lab.scaled_model import Tunnel
from jaxdem.contact.bond import bond_params
from jaxdem.models.fhem import fhem_params

HERE = Path(__file__).parent
E, NU = 69e9, 0.26  # Lac du Bonnet's E and nu
LAW = {"tensile": 10e6, "cohesion": 20e6, "tan_phi": 1.0, "fracture_energy": 100.0}
WIDTH, RADIUS, SQUEEZE = 0.3, 0.05, 1e-4  # m; SQUEEZE is the unit platen motion
TUNNEL = Tunnel(WIDTH, RADIUS, SQUEEZE, 1, 1.0)
TEETH = 10
UCS_WIDTH = 0.05  # m, the UCS specimen's width (twice as high)


def scaled_block(cells_per_radius, seed, law=LAW):
    """``(mesh, system, params, law, top, probes)`` of the scaled block on random cells
    (:func:`calibration.lab.fhem_tunnel.fhem_block`), its interfaces with ``law``
    (:func:`~jaxdem.contact.bond.bond_params` keywords) on the penalty."""
    mesh, system, top, probes = fhem_block(TUNNEL, cells_per_radius, seed)
    k = ALPHA * E * cells_per_radius / RADIUS
    law = bond_params(system.spring_dofs.shape[0], kn=k, kt=k, shear_breaks=False, **law)
    return mesh, system, fhem_params(system, E, NU, alpha=ALPHA), law, top, probes


def failure_record(cells_per_radius, seed, teeth=TEETH):
    """``(row, (mesh, saw_tooth_record))`` of one mesh: the reference's record
    (:func:`~calibration.lab.fhem_tunnel.fhem_failure_record`) as this benchmark's row, with
    the zones cracked through before the stop instead of before the peak."""
    rec, (mesh, r) = fhem_failure_record(TUNNEL, cells_per_radius, seed, E, NU, InterfaceLaw(**LAW), teeth)
    mid = mesh.edge_mid[mesh.interfaces[:, 0]]
    place = lambda xy: [round(float(np.hypot(*xy) / RADIUS), 2),  # noqa: E731
                        round(float(np.degrees(np.arctan2(xy[1], xy[0]))))]
    zone_load, order = zones_cracked_through(mid, r, TUNNEL, teeth)
    on = np.flatnonzero(r.on_path)
    rounded = lambda v: [float(f"{x:.6g}") for x in v]  # noqa: E731
    path = {"squeeze": rounded(r.multiplier[on] * SQUEEZE), "load": rounded(r.load[on])}
    path.update({g: rounded(r.gauges[on, k]) for k, g in enumerate(("crown_uy", "invert_uy", "convergence"))})
    first = rec["first_crack"]
    return {"cells_per_radius": cells_per_radius, "seed": seed, "teeth": teeth, "cells": rec["cells"],
            "interfaces": rec["interfaces"], "events": rec["events"], "unsettled_events": rec["unsettled"]["events"],
            "bracketed": rec["bracketed"], "first_crack_load": first["load"],
            "first_crack_place": [round(first["r_over_R"], 2), round(first["angle"])],
            "first_crack_mode": first["mode"],
            "peak_load": rec["peak"]["load"], "peak_squeeze": rec["peak"]["travel"],
            "zone_load": zone_load, "order": order,
            "gauges_first_crack": r.gauges[0].tolist(), "gauges_peak": rec["peak"]["gauges"],
            "cracked_at_peak": [place(xy) for xy in mid[np.flatnonzero(r.cracked)] - WIDTH / 2],
            "path": path, "mesh_seconds": rec["seconds"]["mesh"], "seconds": rec["seconds"]["run"]}, (mesh, r)


def ucs(a, seed, teeth=TEETH):
    """The law's UCS (Pa) and the stress at its first event on random cells of size ``a``."""
    test = fhem_uniaxial(UCS_WIDTH / (np.sqrt(3.0) * a), a=a, mesh="voronoi", seed=seed)
    strength, first, _ = saw_tooth_strength(test, E, NU, InterfaceLaw(**LAW), teeth=teeth)
    return float(strength), float(first)


def _se(v):
    v = np.asarray(v, dtype=np.float64)
    return float(v.std(ddof=1) / np.sqrt(v.size)) if v.size > 1 else float("nan")


def _summary(rows):
    out = []
    for cpr in sorted({r["cells_per_radius"] for r in rows}):
        sel = [r for r in rows if r["cells_per_radius"] == cpr]
        first, peak = (np.array([r[k] for r in sel]) for k in ("first_crack_load", "peak_load"))
        side = np.array([r["zone_load"]["sidewall"] for r in sel if "sidewall" in r["zone_load"]])
        orders = [r["order"] for r in sel]
        out.append({"cells_per_radius": cpr, "meshes": len(sel), "first_crack_load": float(first.mean()),
                    "first_crack_se": _se(first), "peak_load": float(peak.mean()), "peak_se": _se(peak),
                    "sidewall_load": float(side.mean()) if side.size else None, "sidewall_se": _se(side),
                    "sidewall_meshes": int(side.size),
                    "roof_floor_first": sum(o[:1] == ["roof/floor"] for o in orders),
                    "observed_order": sum(o == ["roof/floor", "sidewall", "remote"] for o in orders),
                    "seconds": float(np.mean([r["seconds"] for r in sel]))})
    finest, finest_se = out[-1]["peak_load"], out[-1]["peak_se"]
    for row in out:
        row["peak_error"] = (row["peak_load"] - finest) / finest
        row["peak_error_se"] = float(np.hypot(row["peak_se"], finest_se) / finest)
    return out


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def error_figure(summary, out: Path):
    """The mean peak's error against the finest refinement (with the standard error of the
    difference) against the run time per mesh."""
    plt = _plt()
    coarser = summary[:-1]
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.errorbar([r["seconds"] for r in coarser], [100 * r["peak_error"] for r in coarser],
                yerr=[100 * r["peak_error_se"] for r in coarser], fmt="o-", capsize=3)
    for r in coarser:
        ax.annotate(f" {r['cells_per_radius']} cells/R", (r["seconds"], 100 * r["peak_error"]))
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("saw-tooth run per mesh (s)")
    ax.set_ylabel(f"mean peak against {summary[-1]['cells_per_radius']} cells/R (%)")
    ax.set_title(f"scaled block: peak error against run time ({summary[-1]['meshes']} meshes each)")
    ax.grid(True, which="both", alpha=0.3)
    fig.savefig(out.with_name(out.stem + "_error_time.png"), dpi=120, bbox_inches="tight")
    plt.close(fig)


def crack_figure(maps, out: Path):
    """The interfaces cracked through at the peak, one panel per refinement."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(maps), figsize=(3.6 * len(maps), 3.8), squeeze=False)
    for ax, (cpr, (mesh, r)) in zip(axes[0], maps.items()):
        tangent = mesh.edge_normal @ np.array([[0.0, 1.0], [-1.0, 0.0]])
        edges = np.concatenate([mesh.interfaces[:, 0], mesh.external])
        half = 0.5 * mesh.edge_length[edges, None] * tangent[edges]
        ends = np.stack([mesh.edge_mid[edges] - half, mesh.edge_mid[edges] + half], axis=1) * 1e3
        ni = mesh.interfaces.shape[0]
        for drawn, style in ((slice(None, ni), dict(color="0.85", lw=0.4)), (slice(ni, None), dict(color="k", lw=0.8)),
                             (np.flatnonzero(r.cracked), dict(color="crimson", lw=1.4))):
            ax.plot(ends[drawn, :, 0].T, ends[drawn, :, 1].T, **style)
        ax.set_aspect("equal")
        ax.axis("off")
        ax.set_title(f"{cpr} cells/R: {r.peak_load / WIDTH / 1e6:.0f} MPa", fontsize=9)
    fig.suptitle("interfaces cracked through at the peak (mesh 0)")
    fig.savefig(out.with_name(out.stem + "_cracks.png"), dpi=120, bbox_inches="tight")
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells-per-radius", type=int, nargs="+", default=[4, 6, 8])
    parser.add_argument("--meshes", type=int, default=8)
    parser.add_argument("--teeth", type=int, default=TEETH)
    parser.add_argument("--ucs", action="store_true", help="also the law's UCS at the finest cell size")
    parser.add_argument("--out", type=Path, default=HERE / "results" / "fhem_tunnel_failure.json")
    args = parser.parse_args()
    rows, maps, result = [], {}, {"law": LAW, "E": E, "nu": NU, "alpha": ALPHA, "teeth": args.teeth}
    for cpr in args.cells_per_radius:
        for seed in range(args.meshes):
            row, run = failure_record(cpr, seed, args.teeth)
            rows.append(row)
            if seed == 0:
                maps[cpr] = run
            print(f"{cpr} cells/R mesh {seed}: first {row['first_crack_load'] / WIDTH / 1e6:.1f} MPa at "
                  f"{row['first_crack_place']}, peak {row['peak_load'] / WIDTH / 1e6:.1f} MPa, order "
                  f"{row['order']}, {row['events']} events ({row['unsettled_events']} unsettled), "
                  f"{row['seconds']} s", flush=True)
            result.update(summary=_summary(rows), meshes=rows)
            args.out.write_text(json.dumps(result, indent=1) + "\n")
    if args.ucs:
        a = RADIUS / args.cells_per_radius[-1]
        runs = [ucs(a, seed, args.teeth) for seed in range(args.meshes)]
        strengths = np.array([u for u, _ in runs])
        side = result["summary"][-1]["sidewall_load"]
        result["ucs"] = {"cell_size": a, "meshes": args.meshes, "ucs": float(strengths.mean()),
                         "ucs_se": _se(strengths), "first_event": float(np.mean([f for _, f in runs])),
                         "sidewall_hoop_over_ucs": None if side is None
                         else stress_factors(WIDTH, RADIUS, NU)[1] * side / WIDTH / float(strengths.mean())}
        print(f"UCS at a = {a * 1e3:.2f} mm: {strengths.mean() / 1e6:.1f} +- {_se(strengths) / 1e6:.1f} MPa; "
              f"sidewall hoop / UCS {result['ucs']['sidewall_hoop_over_ucs']}", flush=True)
        args.out.write_text(json.dumps(result, indent=1) + "\n")
    error_figure(result["summary"], args.out)
    crack_figure(maps, args.out)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
