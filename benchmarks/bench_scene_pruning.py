"""Benchmark: what a scene leaves out is not paid for.

The same lattice (rows x columns of disks, bottom row held, top row pulled) as
scenes of increasing content, each compiled and timed in the same run:

1. elastic, 2 DOF per disk (``rotations = false``);
2. elastic with rotations (3 DOF);
3. 2. with gravity and eigenforces;
4. 2. with the full bonded law (debond, Mohr-Coulomb, residual friction, smoothed),
   one increment, strengths (1e3 N) far above the forces (a few N), so nothing
   breaks: the same answer as 2. up to the smoothing's offset;
5. 4. with eq. (20)'s elliptic cap and eq. (21)'s power law;
6. 4. over 10 increments.

And the same for an FHEM plate with a hole (VEM cells): elastic, with gravity, with
the interface law (one increment). Compile time (first call minus a warm call) and
run time (median of warm calls, CHOLMOD's factor cache cleared before each, so every
call factorises like the law runs do) are separate; ratios are to the elastic scene.

Writes ``results/scene_pruning.json`` and ``results/scene_pruning.png``.
Run: ``python benchmarks/bench_scene_pruning.py [--size 40]``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import jax
import numpy as np

import jaxdem  # noqa: F401  (float64)
from jaxdem.scene import load_scene
from jaxdem.solve.fhem_static import solve_fhem_jit
from jaxdem.solve.static import solve_static_jit
from jaxdem.studies.error_time import timed

HERE = Path(__file__).parent

SPFC = """
[packing]
lattice = {{nx = {n}, ny = {n}, radius = 0.01}}
[springs]
kn = 2.0e8
kt = 5.0e7
{springs}
[[disks]]
near = "bottom"
ux = 0.0
uy = 0.0
[[disks]]
near = "top"
uy = 1.0e-6
{extra}
"""
LAW = "[law]\ntensile = 1.0e3\ncohesion = 1.0e3\ntan_phi = 0.5\nwidth = 0.05\n{options}[increments]\nsteps = {steps}\n"
# the FHEM interface law's strengths are stresses: far above the plate's (~1e5 Pa)
FHEM_LAW = LAW.replace("1.0e3", "1.0e8")
FHEM = """
model = "fhem"
[mesh]
rectangle = {{nx = {n}, ny = {n}}}
a = 0.01
holes = [[{cx}, {cy}, {r}]]
[material]
E = 1.0e9
nu = 0.25
element = "vem"
[[faces]]
name = "bottom"
ux = 0.0
uy = 0.0
[[faces]]
name = "top"
traction = [0.0, 1.0e5]
{extra}
"""


def compute(scene):
    """What ``jaxdem run`` compiles for the scene: the linear solve or the incremental run."""
    if scene.incremental:
        path = scene.path()
        return lambda: scene.run(path).U[-1]
    solve = solve_fhem_jit if scene.model == "fhem" else solve_static_jit
    return lambda: solve(scene.system, scene.params).displacement


def case(folder, name, text):
    file = Path(folder) / "scene.toml"
    file.write_text(text)
    scene = load_scene(file)
    U, compile_s, run_s = timed(compute(scene))
    jaxpr = jax.make_jaxpr(compute(scene))().jaxpr
    dof = scene.system.n_dof if scene.model == "spfc" else 2 * scene.system.n_nodes
    return dict(scene=name, dof=int(dof), compile_s=compile_s, run_s=run_s, operations=_count(jaxpr)), U


def _count(jaxpr) -> int:
    """Equations of ``jaxpr`` and of all its sub-jaxprs (loop bodies, solves)."""
    from jax.extend.core import jaxprs_in_params

    return sum(1 + sum(_count(sub) for sub in jaxprs_in_params(e.params)) for e in jaxpr.eqns)


def main(size: int):
    rows, answers = [], {}
    rot = "rotations = false"
    grav = "[gravity]\ndensity = 2600.0\n[eigenforces]\nlambda_n = 1.0e-3\n"
    spfc = [("elastic, 2 DOF", SPFC.format(n=size, springs=rot, extra="")),
            ("elastic, 3 DOF", SPFC.format(n=size, springs="", extra="")),
            ("+ gravity, eigenforces", SPFC.format(n=size, springs="", extra=grav)),
            ("+ bonded law, 1 increment", SPFC.format(n=size, springs="", extra=LAW.format(options="", steps=1))),
            ("+ eq. 20/21 terms, 1 increment", SPFC.format(n=size, springs="", extra=LAW.format(
                options="k0 = 1.0e12\nexponent = 0.5\ndelta_ref = 1.0\n", steps=1))),
            ("+ bonded law, 10 increments", SPFC.format(n=size, springs="", extra=LAW.format(options="", steps=10)))]
    w, h = np.sqrt(3.0) * size * 0.01, 1.5 * size * 0.01
    plate = dict(n=size, cx=0.5 * w, cy=0.5 * h, r=0.15 * min(w, h))
    fhem = [("FHEM elastic", FHEM.format(extra="", **plate)),
            ("FHEM + gravity", FHEM.format(extra="[gravity]\ndensity = 2500.0\n", **plate)),
            ("FHEM + interface law, 1 increment", FHEM.format(extra=FHEM_LAW.format(options="", steps=1), **plate))]
    with tempfile.TemporaryDirectory() as folder:
        case(folder, "warm-up", SPFC.format(n=4, springs="", extra=""))  # JAX's one-off start-up
        for group in (spfc, fhem):
            base = None
            for name, text in group:
                row, U = case(folder, name, text)
                base = base or row
                row["run_ratio"] = row["run_s"] / base["run_s"]
                row["compile_ratio"] = row["compile_s"] / max(base["compile_s"], 1e-9)
                answers[name] = np.asarray(U)
                rows.append(row)
                print(f"{name:34s} dof {row['dof']:6d}  ops {row['operations']:5d}  compile {row['compile_s']:7.3f} s"
                      f"  run {row['run_s']:8.4f} s  x{row['run_ratio']:.1f}")
    same = float(np.abs(answers["+ bonded law, 1 increment"] - answers["elastic, 3 DOF"]).max()
                 / np.abs(answers["elastic, 3 DOF"]).max())
    fhem_same = float(np.abs(answers["FHEM + interface law, 1 increment"] - answers["FHEM elastic"]).max()
                      / np.abs(answers["FHEM elastic"]).max())
    print(f"law (1 increment, nothing breaks) vs elastic: SPFC {same:.2e}, FHEM {fhem_same:.2e} relative")
    out = {"size": size, "rows": rows, "law_vs_elastic": {"spfc": same, "fhem": fhem_same},
           "device": jax.devices()[0].device_kind, "cores": len(jax.devices())}
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "scene_pruning.json").write_text(json.dumps(out, indent=1))
    plot(rows, HERE / "results" / "scene_pruning.png")


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    y = np.arange(len(rows))
    ax.barh(y - 0.2, [r["run_s"] for r in rows], 0.4, label="run")
    ax.barh(y + 0.2, [r["compile_s"] for r in rows], 0.4, label="compile")
    ax.set_yticks(y, [r["scene"] for r in rows], fontsize=8)
    ax.set_xscale("log")
    ax.invert_yaxis()
    ax.set_xlabel("seconds")
    ax.legend()
    ax.set_title("what a scene contains is what it pays for")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=40, help="disks per row and rows (default 40)")
    main(parser.parse_args().size)
