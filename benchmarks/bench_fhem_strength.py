"""Benchmark: UCS and BTS of the FHEM (paper section 2) against its interface law, the
honeycomb's orientation and the mesh size (can the FHEM reach granite's UCS/BTS?),
and on random Voronoi cells over several meshes.

The cells have the lab's E and nu (Lac du Bonnet: 69 GPa, 0.26; plane stress, Trefftz
cells, penalty alpha = 1e3); the interfaces the FHEM rock law: tension cut-off ``T``,
perfectly plastic Mohr-Coulomb with ``c`` and ``tan phi`` (:mod:`calibration.lab.fhem`),
glued platens. Strengths are given in units of ``T`` (they scale exactly with
``(T, c)`` at a fixed ``c / T``; they are computed at ``T`` = the lab's BTS, 9 MPa, so
that the jumps are of the lab's order). A test whose load still rises after 1 000
tensile strains is recorded as locked (``null``).

``--voronoi SEEDS`` runs the grid on random convex cells instead (``mesh="voronoi"`` of
:mod:`calibration.lab.fhem`, seeds ``0 .. SEEDS-1``, one mesh each, for every
``--tan-phi``): a material without the honeycomb's three interface angles, so the
orientation is left out and each value is a mean +- std over the meshes. Each Voronoi
row holds the UCS (glued platens) and the BTS between glued and between sliding
(frictionless) platens.

Writes ``results/fhem_strength.{json,png}``; resumes from the JSON. Run:
``python benchmarks/bench_fhem_strength.py [--cells 8 12] [--tan-phi 1.0] [--cohesions 0.5 1 2 4 8 16]
[--voronoi 8]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from calibration.lab.fhem import fhem_brazilian, fhem_strength, fhem_uniaxial
from jaxdem.errors import InvalidParameterError

HERE = Path(__file__).parent
E, NU, UCS, BTS = 69e9, 0.26, 200e6, 9e6  # Lac du Bonnet granite (calibration/examples/granite/lab.toml)
ORIENTATIONS = (0.0, 10.0, 20.0, 30.0)  # degrees; the honeycomb repeats every 60 and is mirror-symmetric
COHESIONS = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0)  # c / T (default)


def _strength(test, c, tan_phi):
    """``{"per_T", "modulus_over_E", "broken", "run_s"}`` of one test at ``T`` = the lab's BTS
    (``per_T``: ``None`` where no peak lies within 1 000 tensile strains)."""
    t0 = time.perf_counter()
    try:
        strength, modulus, broken = fhem_strength(test, E, NU, BTS, c * BTS, tan_phi)
        out = {"per_T": strength / BTS, "modulus_over_E": modulus / E, "broken": broken}
    except InvalidParameterError as error:  # no peak within 1 000 tensile strains, or no converged increment
        out = {"per_T": None, "error": str(error)}
    out["run_s"] = time.perf_counter() - t0
    return out


def grid(cells_list, tan_phi, cohesions, store):
    rows = store.setdefault("grid", [])
    done = {(r["cells"], r["orientation"], r["c_over_t"], r["tan_phi"]) for r in rows}
    for cells in cells_list:
        for deg in ORIENTATIONS:
            tests = {"UCS": fhem_uniaxial(cells, np.radians(deg)), "BTS": fhem_brazilian(cells, np.radians(deg))}
            for c in cohesions:
                if (cells, deg, c, tan_phi) in done:
                    continue
                row = {"cells": cells, "orientation": deg, "c_over_t": c, "tan_phi": tan_phi,
                       "dof": {k: 2 * t.system.n_nodes for k, t in tests.items()}}
                row.update({key: _strength(test, c, tan_phi) for key, test in tests.items()})
                u, b = row["UCS"]["per_T"], row["BTS"]["per_T"]
                row["ratio"] = None if u is None or b is None else u / b
                rows.append(row)
                print(f"cells {cells:3d}  {deg:4.0f} deg  tan phi {tan_phi:3.1f}  c/T {c:4.1f}  UCS/T {u}  BTS/T {b}  "
                      f"ratio {row['ratio']}  ({row['UCS']['run_s']:.0f} + {row['BTS']['run_s']:.0f} s)", flush=True)
                yield


def voronoi_grid(cells_list, seeds, tan_phis, cohesions, store):
    """The grid on Voronoi cells (module docstring): one row per mesh, then the summary."""
    rows = store.setdefault("voronoi", [])
    done = {(r["cells"], r["seed"], r["c_over_t"], r["tan_phi"]) for r in rows}
    for cells in cells_list:
        for seed in range(seeds):
            tests = {"UCS": fhem_uniaxial(cells, mesh="voronoi", seed=seed),
                     "BTS": fhem_brazilian(cells, mesh="voronoi", seed=seed),
                     "BTS sliding": fhem_brazilian(cells, mesh="voronoi", seed=seed, platens="sliding")}
            for tan_phi in tan_phis:
                for c in cohesions:
                    if (cells, seed, c, tan_phi) in done:
                        continue
                    row = {"cells": cells, "seed": seed, "c_over_t": c, "tan_phi": tan_phi,
                           "cell_count": {k: t.mesh.n_cells for k, t in tests.items()}}
                    row.update({key: _strength(test, c, tan_phi) for key, test in tests.items()})
                    rows.append(row)
                    print(f"voronoi cells {cells:3d}  seed {seed}  tan phi {tan_phi:3.1f}  c/T {c:4.1f}  UCS/T "
                          f"{row['UCS']['per_T']}  BTS/T {row['BTS']['per_T']} (sliding {row['BTS sliding']['per_T']})",
                          flush=True)
                    yield
    store["voronoi_summary"] = voronoi_summary(rows)


def voronoi_summary(rows):
    """Mean +- std over the meshes of each (cells, tan phi, c / T): UCS/T, both BTS/T and
    the ratios of the means; ``locked``: meshes without a peak (left out of the means)."""
    out = []
    for key in sorted({(r["cells"], r["tan_phi"], r["c_over_t"]) for r in rows}):
        group = [r for r in rows if (r["cells"], r["tan_phi"], r["c_over_t"]) == key]
        entry = {"cells": key[0], "tan_phi": key[1], "c_over_t": key[2], "meshes": len(group)}
        for test in ("UCS", "BTS", "BTS sliding"):
            values = np.array([r[test]["per_T"] for r in group if r[test]["per_T"] is not None])
            entry[test] = {"mean": float(values.mean()) if values.size else None,
                           "std": float(values.std(ddof=1)) if values.size > 1 else None,
                           "locked": len(group) - int(values.size)}
        for test in ("BTS", "BTS sliding"):
            u, b = entry["UCS"]["mean"], entry[test]["mean"]
            entry[f"ratio, {test}"] = None if u is None or b is None else u / b
        out.append(entry)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, nargs="+", default=[8, 12])
    parser.add_argument("--tan-phi", type=float, nargs="+", default=[1.0])
    parser.add_argument("--cohesions", type=float, nargs="+", default=list(COHESIONS))
    parser.add_argument("--voronoi", type=int, default=0, metavar="SEEDS")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    path = args.out / "fhem_strength.json"
    store = json.loads(path.read_text()) if path.exists() else {}
    store.update(E=E, nu=NU, UCS=UCS, BTS=BTS)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.voronoi:
        runs = voronoi_grid(args.cells, args.voronoi, args.tan_phi, args.cohesions, store)
    else:
        runs = (step for tan_phi in args.tan_phi for step in grid(args.cells, tan_phi, args.cohesions, store))
    for _ in runs:
        path.write_text(json.dumps(store, indent=1))  # resumable
    path.write_text(json.dumps(store, indent=1))
    plot(store, args.out / "fhem_strength.png")


def plot(store, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    rows = [r for r in store.get("grid", []) if r["ratio"] is not None]
    for tan_phi in sorted({r["tan_phi"] for r in rows}):
        for cells in sorted({r["cells"] for r in rows}):
            for deg, marker in zip(ORIENTATIONS, "os^v"):
                pts = sorted((r["c_over_t"], r["ratio"]) for r in rows
                             if r["cells"] == cells and r["orientation"] == deg and r["tan_phi"] == tan_phi)
                if pts:
                    ax.plot(*zip(*pts), marker=marker, ls="-" if cells == min(r["cells"] for r in rows) else "--",
                            label=f"tan phi {tan_phi:g}, {cells} cells, {deg:.0f} deg")
    ax.axhline(UCS / BTS, color="0.4", ls=":", label="Lac du Bonnet granite")
    ax.set(xscale="log", yscale="log", xlabel="c / T of the interfaces", ylabel="UCS / BTS")
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=130)


if __name__ == "__main__":
    main()
