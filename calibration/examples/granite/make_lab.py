"""Regenerate the scaled model's records in ``lab.toml``: what the FHEM, as the "lab", makes
of the granite. Run from the repository root:
``python calibration/examples/granite/make_lab.py [--gauges] [--failure] [--meshes 8] [--cells-per-radius 6 8 10]``.

- ``--gauges``: ``tunnel_gauges.csv``, the elastic gauge record of the scaled tunnel model
  (:mod:`calibration.lab.scaled_model`), hybrid-Trefftz cells, 16 per opening radius, plane
  stress, from the granite's E and nu;
- ``--failure``: ``tunnel_failure.json``, ``tunnel_failure.csv`` (the mean load curve),
  ``tunnel_failure.png`` (crack maps) and the ``failure`` test at the end of ``lab.toml``,
  the block's failure record on random cells with softening interfaces
  (:mod:`calibration.lab.fhem_tunnel`). The interfaces' fracture energy is the granite's
  ``G = KIC^2 / E`` (plane stress) from the lab's toughness; their friction is fixed
  (:data:`TAN_PHI`); ``T`` and ``c`` are fitted to the lab's direct tensile strength and UCS
  on the lab's rectangle, meshed at the finest refinement's cell size, over the same number
  of meshes (:func:`~calibration.jobs.fhem_fit.fit_fhem_softening`). The fitted law's
  Brazilian peak (sliding platens) and its strengths at the coarser cell sizes are recorded
  beside it. Then the block runs to failure on ``--meshes`` meshes per refinement. The
  ``failure`` test holds the finest refinement's mean first-crack and peak loads, each with
  its standard error over the meshes as its uncertainty. The JSON is written after every
  mesh and a rerun resumes from it.
"""

import argparse
import json
import tomllib
from pathlib import Path

import numpy as np

from calibration.fitting.labdata import UNITS
from calibration.fitting.report import pyplot
from calibration.jobs.fhem_fit import fit_fhem_softening, softening_strengths
from calibration.lab.fhem import ALPHA, InterfaceLaw, fhem_brazilian, fhem_uniaxial, saw_tooth_strength
from calibration.lab.fhem_tunnel import failure_summary, fhem_failure_record, spread
from calibration.lab.scaled_model import GAUGES, Tunnel, fhem_gauges, mean_curve, platen_curve

HERE = Path(__file__).parent
TUNNEL = Tunnel(width=0.3, radius=0.05, squeeze=1e-4, steps=4, thickness=1.0)
TAN_PHI = 1.0  # the interfaces' friction (45 degrees; granite's envelope near zero confinement is steeper)
TEETH = 10
FAILURE_MARK = "# The scaled model's failure record: written by make_lab.py --failure"


def lab_values() -> dict:
    """The lab's scalar results by key, SI (not load_lab: the records are what we make)."""
    values = {}
    for test in tomllib.loads((HERE / "lab.toml").read_text())["test"]:
        units = test.get("units", {})
        for key, v in test.get("results", {}).items():
            values.setdefault(key, v * UNITS[units.get(key, "-")])
        values.setdefault(f"{test['type']} specimen", test.get("specimen", {}))
    return values


def gauges(lab):
    readings = fhem_gauges(TUNNEL, lab["E"], lab["nu"], cells_per_radius=16)
    rows = ["squeeze," + ",".join(GAUGES)]
    scale = np.array([1e3, 1e3, 1e3, 1e-3])  # m -> mm, N -> kN
    for squeeze, values in zip(TUNNEL.platen_path(), readings):
        rows.append(f"{squeeze * 1e3:.6g}," + ",".join(f"{v:.8g}" for v in values * scale))
    (HERE / "tunnel_gauges.csv").write_text("\n".join(rows) + "\n")


def _rectangles(lab, a, meshes):
    width = lab["uniaxial specimen"]["width"] * UNITS[lab["uniaxial specimen"].get("unit", "m")]
    return [fhem_uniaxial(width / (np.sqrt(3.0) * a), a=a, mesh="voronoi", seed=s) for s in range(meshes)]


def _brazilian(lab, a, meshes, law):
    diameter = lab["brazilian specimen"]["diameter"] * UNITS[lab["brazilian specimen"].get("unit", "m")]
    out = []
    for s in range(meshes):
        disc = fhem_brazilian(diameter / (np.sqrt(3.0) * a), a=a, platens="sliding", mesh="voronoi", seed=s)
        out.append(saw_tooth_strength(disc, lab["E"], lab["nu"], law, teeth=TEETH)[0])
    return out


def write_curve(records):
    """``tunnel_failure.csv``: the mean load-squeeze curve of ``records`` and its std."""
    grid, mean, std = mean_curve([platen_curve(r["path"]["travel"], r["path"]["load"]) for r in records])
    rows = ["squeeze,load,load_sd"] + [f"{x * 1e3:.6g},{m / 1e3:.6g},{s / 1e3:.6g}" for x, m, s in zip(grid, mean, std)]
    (HERE / "tunnel_failure.csv").write_text("\n".join(rows) + "\n")


def crack_figure(records):
    """``tunnel_failure.png``: the interfaces cracked through at the peak, mesh 0 of each
    refinement, on the block's outline."""
    plt = pyplot()
    maps = [r for r in records if r["seed"] == 0]
    fig, axes = plt.subplots(1, len(maps), figsize=(3.4 * len(maps), 3.6), squeeze=False)
    w, c, R = TUNNEL.width * 1e3, TUNNEL.centre * 1e3, TUNNEL.radius * 1e3
    for ax, r in zip(axes[0], maps):
        ax.plot([0, w, w, 0, 0], [0, 0, w, w, 0], color="k", lw=0.8)
        t = np.linspace(0.0, 2.0 * np.pi, 120)
        ax.plot(c[0] + R * np.cos(t), c[1] + R * np.sin(t), color="k", lw=0.8)
        points = np.asarray(r["cracks"]["points"]).reshape(-1, 2) * 1e3
        ax.plot(points[:, 0], points[:, 1], ".", color="crimson", ms=3)
        first = np.asarray(r["first_crack"]["point"]) * 1e3
        ax.plot(*first, "v", color="gold", mec="k", ms=8)
        ax.set_aspect("equal")
        ax.axis("off")
        peak = r["peak"]["load"] / (TUNNEL.width * TUNNEL.thickness)
        ax.set_title(f"{r['cells_per_radius']} cells/R: peak {peak / 1e6:.0f} MPa, {len(points)} cracks", fontsize=9)
    fig.suptitle("FHEM reference: interfaces cracked through at the peak (mesh 0; triangle: the first crack)",
                 fontsize=9)
    fig.savefig(HERE / "tunnel_failure.png", dpi=110, bbox_inches="tight")
    plt.close(fig)


def failure(lab, meshes, refinements):
    """The failure record (module docstring), resumed from ``tunnel_failure.json`` where its
    inputs are these."""
    path = HERE / "tunnel_failure.json"
    G = lab["KIC"] ** 2 / lab["E"]
    inputs = {"E": lab["E"], "nu": lab["nu"], "UCS": lab["UCS"], "DTS": lab["DTS"], "KIC": lab["KIC"],
              "tan_phi": TAN_PHI, "teeth": TEETH, "alpha": ALPHA, "meshes": meshes, "refinements": refinements}
    done = json.loads(path.read_text()) if path.exists() else {}
    if done.get("inputs") != inputs:
        done = {"inputs": inputs}
    a = TUNNEL.radius / refinements[-1]
    if "law" not in done:
        def log(k, law, s):
            print(f"fit {k}: T {law.tensile / 1e6:.3f} MPa, c {law.cohesion / 1e6:.3f} MPa: UCS "
                  f"{s['UCS'].mean() / 1e6:.1f}, DTS {s['DTS'].mean() / 1e6:.2f} MPa", flush=True)

        start = InterfaceLaw(lab["DTS"], lab["UCS"] / 6.5, TAN_PHI, G)  # UCS near 6.5 c on these cells at tan phi 1
        law, strengths, iterations = fit_fhem_softening(_rectangles(lab, a, meshes), lab["E"], lab["nu"], lab["UCS"],
                                                        lab["DTS"], start, TEETH, log=log)
        done["law"] = vars(law)
        done["fit"] = {"iterations": iterations, "cell_size": a,
                       "strengths": {k: spread(v) for k, v in strengths.items()},
                       "BTS": spread(_brazilian(lab, a, meshes, law))}
        done["strengths at coarser cells"] = {
            str(cpr): {k: spread(v) for k, v in softening_strengths(
                _rectangles(lab, TUNNEL.radius / cpr, meshes), lab["E"], lab["nu"], law, TEETH).items()}
            for cpr in refinements[:-1]}
        path.write_text(json.dumps(done, indent=1) + "\n")
    law = InterfaceLaw(**done["law"])
    records = done.setdefault("records", [])
    have = {(r["cells_per_radius"], r["seed"]) for r in records}
    for cpr in refinements:
        for seed in range(meshes):
            if (cpr, seed) in have:
                continue
            record, _ = fhem_failure_record(TUNNEL, cpr, seed, lab["E"], lab["nu"], law, TEETH)
            records.append(record)
            done["summary"] = failure_summary(records)
            path.write_text(json.dumps(done, indent=1) + "\n")
            w = TUNNEL.width * TUNNEL.thickness
            print(f"{cpr} cells/R mesh {seed}: first crack {record['first_crack']['load'] / w / 1e6:.1f} MPa "
                  f"({record['first_crack']['zone']}), peak {record['peak']['load'] / w / 1e6:.1f} MPa, "
                  f"{record['order']}, {record['events']} events, {record['seconds']['run']} s", flush=True)
    done["summary"] = failure_summary(records)
    path.write_text(json.dumps(done, indent=1) + "\n")
    finest = done["summary"][-1]
    write_curve([r for r in records if r["cells_per_radius"] == finest["cells_per_radius"]])
    crack_figure(records)
    first, peak, side = finest["first_crack"], finest["peak"], finest["sidewall cracked through"]
    zones = ", ".join(f"{z} {n}" for z, n in finest["first_crack_zone"].items())
    loads = {"first_crack": first, "peak": peak, **({"sidewall": side} if side["meshes"] > 1 else {})}
    block = [FAILURE_MARK,
             f"# (FHEM on random cells, {finest['meshes']} meshes at {finest['cells_per_radius']} cells per opening "
             "radius; uncertainties:",
             "# the standard errors over the meshes). The platen loads at the first crack, at the peak and",
             f"# where a sidewall first cracks through (its mean over the {side['meshes']} meshes that cracked there);",
             f"# first cracks: {zones}; the observed order in {finest['observed_order']} of {finest['meshes']} meshes.",
             "# The curve: the mean load-squeeze curve and its std over the meshes.",
             "[[test]]", 'name = "tunnel model failure"', 'type = "failure"',
             'specimen = { width = 300, radius = 50, thickness = 1000, unit = "mm" }',
             "results = { " + ", ".join(f"{k} = {v['mean'] / 1e3:.6g}" for k, v in loads.items()) + " }",
             "units = { " + ", ".join(f'{k} = "kN"' for k in loads) + " }",
             "uncertainty = { " + ", ".join(f"{k} = {v['se'] / v['mean']:.3g}" for k, v in loads.items()) + " }",
             'curve = "tunnel_failure.csv"',
             'columns = { squeeze = "mm", load = "kN", load_sd = "kN" }',
             ""]
    text = (HERE / "lab.toml").read_text()
    text = text.split(FAILURE_MARK)[0].rstrip("\n") + "\n\n"
    (HERE / "lab.toml").write_text(text + "\n".join(block))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gauges", action="store_true")
    parser.add_argument("--failure", action="store_true")
    parser.add_argument("--meshes", type=int, default=8)
    parser.add_argument("--cells-per-radius", type=int, nargs="+", default=[6, 8, 10])
    args = parser.parse_args()
    lab = lab_values()
    if args.gauges:
        gauges(lab)
    if args.failure:
        failure(lab, args.meshes, sorted(args.cells_per_radius))


if __name__ == "__main__":
    main()
