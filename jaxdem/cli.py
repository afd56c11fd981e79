"""The ``jaxdem`` command line (``jaxdem --help``, ``jaxdem COMMAND --help``).

- ``jaxdem run SCENE.toml --out DIR``: run a scene of either model (a linear solve,
  or an incremental run with contact laws, with a progress bar and resume); writes
  tables, ParaView files, figures and a summary (:mod:`jaxdem.runner`).
- ``jaxdem solve``: the same as ``run`` (kept for the first scene files).
- ``jaxdem plot DIR``: redraw the figures of a run folder (another increment, a
  subset), or the Pareto plots of a report folder.
- ``jaxdem report --out DIR [--full]``: the error-against-run-time studies and the
  stability matrix, as a Markdown report with tables and plots (:mod:`jaxdem.report`).
- ``jaxdem demo [--out DIR]``: the shipped example (a random polydisperse packing,
  shipped as data, compressed between platens), run like ``jaxdem run``.
"""

from __future__ import annotations

import argparse
import json
from importlib import resources
from pathlib import Path

import numpy as np

from jaxdem.errors import JaxdemError, SceneError
from jaxdem.geometry import packing_statistics, random_packing, read_csv, remove_floating
from jaxdem.io import compile_cache
from jaxdem.report import draw_report, write_report
from jaxdem.runner import FIGURES, draw, run_scene
from jaxdem.scene import load_scene

DEMO_SEED = 7
DEMO_DISKS = 600
DEMO_CONTACT_TOL = 0.05  # the bond gap of demo_scene.toml

SCENE_HELP = """A scene is a TOML file; `model = "spfc"` (default: disks, [packing], [springs],
[[walls]], [[disks]]) or `model = "fhem"` ([mesh], [material], [[faces]]). Optional
for both: [gravity], [eigenforces] / [eigenstrain], [solver], and [law] with
[increments] for an incremental run with contact laws (proportional load path).
What a scene leaves out is not computed. The schema is in the manual (docs/guide/scenes.md)."""


def demo_packing():
    """How the shipped demo packing was built (600 disks, uniform radii 0.7-1.3 mm, seed 7).

    The demo runs on the shipped CSV, not on this: random packings are chaotic in
    round-off, so a rebuild on another CPU is another sample of the same material
    (``tests/test_geometry.py`` compares their :func:`~jaxdem.geometry.packing_statistics`)."""
    packing = random_packing(DEMO_DISKS, fraction=0.82, aspect=1.5, dispersity=0.3, seed=DEMO_SEED)
    return remove_floating(packing.scaled(1e-3), contact_tol=DEMO_CONTACT_TOL, min_contacts=2)


def _demo(out: Path) -> str:
    data = resources.files("jaxdem") / "data"
    with resources.as_file(data) as folder:
        stats = packing_statistics(read_csv(folder / "demo_packing.csv"), DEMO_CONTACT_TOL)
        head = (f"demo packing (shipped data, demo_packing.csv): {stats['disks']} disks, area fraction "
                f"{stats['fraction']:.3f}, mean coordination {stats['coordination']:.2f}")
        return head + "\n" + run_scene(folder / "demo_scene.toml", out)


def _plot(folder: Path, figures, increment: int) -> str:

    if (folder / "report.json").exists():
        made = draw_report(json.loads((folder / "report.json").read_text()), folder)
    else:
        if not (folder / "run.json").exists():
            raise SceneError(f"{folder} holds neither run.json (jaxdem run) nor report.json (jaxdem report)")
        run = json.loads((folder / "run.json").read_text())
        with np.load(folder / "results.npz") as data:
            results = {k: data[k] for k in data.files}
        made = draw(load_scene(run["scene"]), results, folder, figures, increment)
    return "wrote " + ", ".join(str(p) for p in made)


def build_parser() -> argparse.ArgumentParser:
    """The ``jaxdem`` command's argument parser (also read by the manual's CLI page)."""
    parser = argparse.ArgumentParser(prog="jaxdem", description="Differentiable static DEM in JAX: the static "
                                     "particle flow code (SPFC) and the free hexagon element method (FHEM).",
                                     epilog=SCENE_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--no-compile-cache", action="store_true",
                        help="do not keep compiled programs on disk (jaxdem.io.compile_cache)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, text in (("run", "run a scene file (either model; linear solve or incremental run with laws)"),
                       ("solve", "the same as run")):
        p = sub.add_parser(name, help=text, description=text + ".", epilog=SCENE_HELP,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        p.add_argument("scene", type=Path, help="the scene file (TOML)")
        p.add_argument("--out", type=Path, required=True, help="output folder (a rerun resumes an interrupted "
                       "incremental run from its checkpoint.npz)")
        p.add_argument("--method", choices=["auto", "direct", "cholesky", "cg", "amg"],
                       help="override the scene's linear solver")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p_plot = sub.add_parser("plot", help="redraw the figures of a run or report folder",
                            description="Redraw the figures of a `jaxdem run` folder (from results.npz), or the "
                            "Pareto and stability plots of a `jaxdem report` folder.")
    p_plot.add_argument("folder", type=Path)
    p_plot.add_argument("--figures", nargs="+", choices=FIGURES, default=list(FIGURES),
                        help="which figures (default all that the run has)")
    p_plot.add_argument("--increment", type=int, default=-1, help="state to draw (1-based; default the last)")
    p_report = sub.add_parser("report", help="error-vs-runtime studies and the stability matrix (Markdown)",
                              description="Run the error-against-run-time studies (FHEM elements and mesh sizes, "
                              "linear solvers, smoothing widths) and the stability matrix (penalty, Poisson's "
                              "ratio, unit scaling, float32/float64, all bonds broken, disconnected bodies); "
                              "write report.md, report.json and plots.")
    p_report.add_argument("--out", type=Path, required=True, help="output folder")
    p_report.add_argument("--full", action="store_true", help="the full sizes (minutes) instead of the small ones")
    p_demo = sub.add_parser("demo", help="run the shipped example (random packing between platens)")
    p_demo.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder (default out/demo)")
    return parser


def main(argv=None) -> int:
    """The ``jaxdem`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)

    compile_cache.enable(args.no_compile_cache)

    try:
        if args.command in ("run", "solve"):
            print(run_scene(args.scene, args.out, args.method, progress=not args.no_progress))
        elif args.command == "plot":
            print(_plot(args.folder, args.figures, args.increment - 1 if args.increment > 0 else args.increment))
        elif args.command == "report":
            print(write_report(args.out, full=args.full))
        else:
            print(_demo(args.out))
    except JaxdemError as err:
        parser.exit(2, f"jaxdem: error: {type(err).__name__}: {err}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
