"""Run a scene file and write its outputs (what ``jaxdem run`` does).

A linear scene is one checked static solve; a scene with a ``[law]`` runs its
increments in chunks (:func:`~jaxdem.solve.chunked.run_in_chunks`: progress bar,
``checkpoint.npz`` after every chunk, resumed by a rerun of the same scene file).
Outputs in ``out``:

- ``results.npz``: every array of the run (per increment for incremental runs:
  ``U``, ``force``, ``reaction``, ``intact``, ``converged``, ``iterations``,
  ``residual``, and the curve below); ``run.json``: scene path, model, timings;
- ``summary.txt``; SPFC: ``disks.csv``, ``contacts.csv``, ``walls.csv`` (final
  state); FHEM: ``nodes.csv``, ``cells.csv``;
- ParaView: ``state.vtu`` (final state), and for incremental runs
  ``series/state.pvd`` with one ``.vtu`` per increment;
- figures (:mod:`jaxdem.io.plotting`, redrawn by ``jaxdem plot``): see :func:`draw`.

The load-displacement curve of an incremental run: under displacement control,
with ``d`` the final prescribed motion and ``m = max |d_i|``, the displacement is
the load factor times ``m`` and the load ``R . d / m`` (work-conjugate; a platen's
force); under load control, with ``f`` the full load, the load is the factor times
``|sum f|`` and the displacement ``U . f / |sum f|``.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from jaxdem.contact.bond import ContactState
from jaxdem.io import plotting
from jaxdem.io.output import summary_rows, write_fhem_results, write_results
from jaxdem.io.plotting import disk_stress
from jaxdem.io.vtk import fhem_grid, spfc_grid, write_series
from jaxdem.scene import load_scene
from jaxdem.solve.chunked import FIELDS, run_in_chunks
from jaxdem.solve.fhem_static import cell_stress

FIGURES = ("force_chains", "cracks", "displacement", "stress", "load_displacement")


def curve(scene, U, reaction) -> tuple[np.ndarray, np.ndarray]:
    """``(displacement, load)`` per increment of an incremental run (module docstring)."""
    steps = scene.increments.steps
    factor = np.arange(1, steps + 1) / steps
    d = np.asarray(scene.params.prescribed).reshape(-1) * ~np.asarray(scene.system.free)
    R = np.asarray(reaction).reshape(steps, -1)
    if np.abs(d).max(initial=0.0) > 0:
        m = np.abs(d).max()
        return factor * m, R @ d / m
    f = np.asarray(scene.params.load).reshape(-1)
    dpb = np.asarray(scene.params.load).shape[1]
    resultant = np.linalg.norm(f.reshape(-1, dpb)[:, :2].sum(axis=0)) or np.linalg.norm(f)
    return np.asarray(U).reshape(steps, -1) @ f / max(resultant, 1e-300), factor * resultant


def _fingerprint(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _stress(scene, U, force):
    """Per FHEM cell (``cell_stress``) or per SPFC disk (Love-Weber), for one state."""
    if scene.model == "fhem":
        return np.asarray(cell_stress(scene.system, scene.params, U))
    return disk_stress(scene.topology, force)


def _grid(scene, U, force, intact=None):
    if scene.model == "fhem":
        return fhem_grid(scene.mesh, U, _stress(scene, U, force), cell_data=_cell_damage(scene, intact))
    return spfc_grid(scene.topology, U, force, intact, scene.joints)


def _cell_damage(scene, intact):
    """Per FHEM cell, the fraction of its interface springs that are broken (``None``: intact)."""
    if intact is None:
        return None
    mesh, n = scene.mesh, scene.system.per_edge
    broken = (np.asarray(intact) < 0.5).reshape(-1, n).mean(axis=1)
    count, total = np.zeros(mesh.n_cells), np.zeros(mesh.n_cells)
    for side in (0, 1):
        cells = mesh.edge_cell[mesh.interfaces[:, side]]
        np.add.at(count, cells, broken)
        np.add.at(total, cells, 1.0)
    return {"damage": count / np.maximum(total, 1.0)}


def draw(scene, results: dict, out: Path, which=FIGURES, increment: int = -1) -> list[Path]:
    """Draw the figures ``which`` of saved ``results`` (state at ``increment``, default the
    last) into ``out``: ``force_chains`` (SPFC), ``cracks`` and ``load_displacement``
    (incremental runs), ``displacement``, ``stress`` (``s_yy``). Figures a run does not
    have are skipped; returns the paths written."""
    incremental = results["U"].ndim == 3
    U, F = (results[k][increment] if incremental else results[k] for k in ("U", "force"))
    made = []
    if "force_chains" in which and scene.model == "spfc":
        made.append(plotting.force_chain(scene, F, out / "force_chains.png"))
    if "cracks" in which and incremental:
        made.append(plotting.crack_map(scene, results["intact"][increment], out / "cracks.png"))
    if "displacement" in which:
        made.append(plotting.displacement_field(scene, U, out / "displacement.png"))
    if "stress" in which:
        made.append(plotting.stress_field(scene, U, _stress(scene, U, F), out / "stress.png"))
    if "load_displacement" in which and incremental:
        made.append(plotting.load_displacement({scene.title: (results["curve_displacement"], results["curve_load"])},
                                               out / "load_displacement.png",
                                               converged={scene.title: results["converged"]}))
    return made


def run_scene(scene_path, out, method: str | None = None, progress: bool = True) -> str:
    """Run the scene file ``scene_path`` and write its outputs into ``out`` (module
    docstring); returns the printed summary."""

    scene_path, out = Path(scene_path), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    scene = load_scene(scene_path)
    if method:
        scene = replace(scene, method=method)
    t1 = time.perf_counter()
    timings = {"build scene": t1 - t0}
    if scene.incremental:
        results, resumed = _incremental(scene, out, scene_path, progress)
        timings["run increments (compile + run)"] = time.perf_counter() - t1
    else:
        results, resumed = _linear(scene), 0
        timings["compile + solve"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    written = _write(scene, results, out)
    timings["write outputs"] = time.perf_counter() - t2
    table = _summary(scene, results, timings, resumed)
    (out / "summary.txt").write_text(table + "\n")
    (out / "run.json").write_text(json.dumps({
        "scene": str(scene_path.resolve()), "model": scene.model, "incremental": scene.incremental,
        "timings_s": timings, "resumed_increments": resumed, "fingerprint": _fingerprint(scene_path)}, indent=1))
    return f"{scene.title}\n{table}\nwrote {out}/: " + ", ".join(sorted(written))


def _linear(scene) -> dict:
    sol = scene.solve()
    force = sol.contact_force if scene.model == "spfc" else sol.interface_traction
    return {"U": np.asarray(sol.displacement), "force": np.asarray(force), "reaction": np.asarray(sol.reaction),
            "residual": np.asarray(sol.residual)}


def _incremental(scene, out: Path, scene_path: Path, progress: bool):
    scene.check()
    result, resumed = run_in_chunks(scene.run, scene.path(), scene.increments.chunk,
                                    ContactState.fresh(int(np.shape(scene.law.kn)[0])),
                                    scene.increments.stop_after_drop, out / "checkpoint.npz",
                                    _fingerprint(scene_path), progress)
    results = {k: np.asarray(getattr(result, k)) for k in FIELDS}
    results["curve_displacement"], results["curve_load"] = curve(scene, results["U"], results["reaction"])
    return results, resumed


def _write(scene, results: dict, out: Path) -> list[str]:
    np.savez(out / "results.npz", **results)
    incremental = results["U"].ndim == 3
    final = {k: results[k][-1] if incremental else results[k] for k in ("U", "force", "reaction")}
    if scene.model == "spfc":
        paths = write_results(scene, final["U"], final["force"], final["reaction"], out)
    else:
        paths = write_fhem_results(scene, final["U"], final["reaction"], _stress(scene, final["U"], None), out)
    if incremental:
        intact, steps = results["intact"], len(results["U"])
        grids = [_grid(scene, results["U"][k], results["force"][k], intact[k]) for k in range(steps)]
        paths.append(write_series(grids, out / "series", "state"))
        grids[-1].write(out / "state.vtu")  # the final state, as in the series
    else:
        _grid(scene, final["U"], final["force"]).write(out / "state.vtu")
    paths += [out / "results.npz", out / "state.vtu"]
    if incremental:
        np.savetxt(out / "curve.csv", np.column_stack([
            np.arange(1, steps + 1), results["curve_displacement"], results["curve_load"],
            (intact < 0.5).sum(axis=1), results["converged"], results["iterations"], results["residual"]]),
            delimiter=",", header="increment,displacement,load,broken,converged,iterations,residual", comments="",
            fmt=["%d", "%.17g", "%.17g", "%d", "%d", "%d", "%.6g"])
        paths.append(out / "curve.csv")
    paths += draw(scene, results, out)
    return [str(p.relative_to(out)) for p in paths]


def _summary(scene, results: dict, timings: dict, resumed: int) -> str:
    rows = summary_rows(scene, results)
    if resumed:
        rows.append(("increments taken from the checkpoint", f"{resumed}"))
    rows += [(name, f"{seconds:.3f} s") for name, seconds in timings.items()]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k.ljust(width)}  {v}" for k, v in rows)
