"""The ``jaxdem`` command line.

- ``jaxdem solve SCENE.toml --out DIR``: static SPFC solve of a scene file; writes
  ``disks.csv``, ``contacts.csv``, ``walls.csv``, ``summary.txt`` and
  ``force_chains.png`` into ``DIR`` and prints the summary table.
- ``jaxdem demo [--out DIR]``: the shipped example (a seeded random polydisperse
  packing compressed between platens): rebuilds the packing from its seed, checks
  it against the shipped CSV, then solves it like ``jaxdem solve``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from importlib import resources
from pathlib import Path

DEMO_SEED = 7
DEMO_DISKS = 600


def demo_packing():
    """The demo packing, built from its seed (600 disks, uniform radii 0.7-1.3 mm)."""
    from .geometry import random_packing, remove_floating

    packing = random_packing(DEMO_DISKS, fraction=0.82, aspect=1.5, dispersity=0.3, seed=DEMO_SEED)
    return remove_floating(packing.scaled(1e-3), contact_tol=0.05, min_contacts=2)


def run_scene(scene_path: Path, out: Path, method: str | None = None) -> str:
    """Solve a scene file, write its outputs into ``out``; returns the summary table."""
    from .output import summary_table, write_results
    from .plotting import force_chain
    from .scene import Scene
    from .vtk import spfc_grid

    t0 = time.perf_counter()
    scene = Scene.from_toml(scene_path)
    if method:
        scene = replace(scene, method=method)
    t1 = time.perf_counter()
    solution = scene.solve()
    solution.displacement.block_until_ready()
    t2 = time.perf_counter()
    write_results(scene, solution, out)
    force_chain(scene, solution, out / "force_chains.png")
    spfc_grid(scene.topology, solution.displacement, solution.contact_force).write(out / "state.vtu")
    t3 = time.perf_counter()
    table = summary_table(scene, solution, {"build scene": t1 - t0, "compile + solve": t2 - t1, "write outputs": t3 - t2})
    (out / "summary.txt").write_text(table + "\n")
    return f"{scene.title}\n{table}\nwrote {out}/disks.csv, contacts.csv, walls.csv, summary.txt, force_chains.png, state.vtu"


def _demo(out: Path) -> str:
    import numpy as np

    from .geometry import read_csv

    data = resources.files("jaxdem") / "data"
    with resources.as_file(data) as folder:
        shipped = read_csv(folder / "demo_packing.csv")
        built = demo_packing()
        same = built.n == shipped.n and np.allclose(built.x, shipped.x, rtol=0, atol=1e-12) and np.allclose(built.r, shipped.r, rtol=0, atol=1e-12)
        head = f"demo packing rebuilt from seed {DEMO_SEED}: {built.n} disks, identical to the shipped CSV: {same}"
        return head + "\n" + run_scene(folder / "demo_scene.toml", out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="jaxdem", description="Differentiable static DEM (SPFC) in JAX.")
    sub = parser.add_subparsers(dest="command", required=True)
    p_solve = sub.add_parser("solve", help="static solve of an SPFC scene file (TOML, schema in the README)")
    p_solve.add_argument("scene", type=Path)
    p_solve.add_argument("--out", type=Path, required=True, help="output folder")
    p_solve.add_argument("--method", choices=["auto", "direct", "cg"], help="override the scene's linear solver")
    p_demo = sub.add_parser("demo", help="solve the shipped example (random packing between platens)")
    p_demo.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder (default out/demo)")
    args = parser.parse_args(argv)

    from .errors import JaxdemError

    try:
        if args.command == "solve":
            print(run_scene(args.scene, args.out, args.method))
        else:
            print(_demo(args.out))
    except JaxdemError as err:
        parser.exit(2, f"jaxdem: error: {type(err).__name__}: {err}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
