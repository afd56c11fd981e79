"""Representative sizes: E, nu, UCS and BTS of one material against specimen size.

``python -m calibration rve --out DIR [--small]`` measures, for each specimen size and
each of the material's packing seeds (:class:`~calibration.lab.material.Material`; the
specimens of :mod:`calibration.lab.material`, shipped or built), at fixed springs and bonds
(:data:`REFERENCE`, the main job's order of magnitude):

- ``E``, ``nu``: the homogenised plane-stress moduli of the periodic cell
  (:func:`~calibration.lab.virtual_lab.periodic_elastic_test`);
- ``UCS``: the peak axial stress of the rectangle (height 2 widths) between glued platens;
- ``BTS``: ``2 P / (pi D)`` of the Brazilian disc;

(both the exact strengths of the hard brittle bond law with friction on closed cracks,
:mod:`jaxdem.solve.brittle_peak`),

each as mean, standard deviation and standard error over the seeds, the scatter relative
to the mean (the coefficient of variation) set against the lab's uncertainty. A size is
representative for a property when its coefficient of variation is below the lab's
relative uncertainty: then one packing is as good as the lab; below that size, the main
job matches ensemble means. It writes ``rve.md`` (tables), ``rve.json`` (every value per
seed) and ``rve.png`` (each property against disks, mean +- std), and keeps a store
``rve_store.json``: a killed run resumes, losing at most one size of one property.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

import jaxdem as jd
from calibration.fitting.labdata import load_lab
from calibration.lab.material import LAB, Material, specimen
from calibration.lab.strength import StrengthEnsemble
from calibration.lab.virtual_lab import periodic_elastic_test
from jaxdem.stochastic.statistics import mean_and_spread

REFERENCE = {"kn": 9.24e10, "kt": 3.2e10, "tensile": 4.8e5, "cohesion": 8.4e5}  # N/m, N/m, N, N: the main job's bonds
CELL_SIZES = (100, 300, 1000, 3000)
STRENGTH_SIZES = (60, 120, 250, 500, 1000, 2000)
PROPERTIES = ("E", "nu", "UCS", "BTS")


def _elastic(material: Material, size: int, seed: int, values: dict) -> dict:
    """One periodic cell's E and nu (and its disk count, origin and seconds)."""
    start = time.perf_counter()
    cut, origin = specimen("cell", size, seed, material.bond_gap, material.fraction)
    topology = jd.detect_contacts(cut.packing, cell=cut.cell, contact_tol=material.bond_gap)
    E, nu = (float(v) for v in periodic_elastic_test(topology)(values["kn"], values["kt"]))
    return {"E": E, "nu": nu, "disks": cut.packing.n, "origin": origin, "seconds": time.perf_counter() - start}


def _strengths(material: Material, prop: str, size: int, values: dict, seeds) -> list[dict]:
    """UCS or BTS of the ``seeds`` specimens of one size: the exact strengths of the hard
    brittle law with friction on closed cracks (:class:`~calibration.lab.strength.StrengthEnsemble`),
    one ensemble, one compilation."""
    kind, test = ("rectangle", "uniaxial") if prop == "UCS" else ("disc", "brazilian")
    specimens, origins = material.strength_specimens(kind, size, seeds)
    args = (values["kn"], values["kt"], values["tensile"], values["cohesion"], material.tan_phi)
    ensemble = StrengthEnsemble(specimens, test, material.bond_gap)
    start = time.perf_counter()
    strengths, info = ensemble.run(*args)
    seconds = (time.perf_counter() - start) / len(specimens)
    return [{prop: float(v), "bracketed": bool(b), "breaks": int(k), "disks": s.packing.n, "origin": origin,
             "seconds": seconds}
            for v, b, k, s, origin in zip(np.asarray(strengths), np.asarray(info.bracketed), np.asarray(info.breaks),
                                          specimens, origins)]


def run_rve(out, material: Material = Material(), cell_sizes=CELL_SIZES, strength_sizes=STRENGTH_SIZES,
            values=None, lab_uncertainty=None, progress: bool = True) -> dict:
    """Measure every property at every size and seed (module docstring) and write the
    outputs to ``out``. ``lab_uncertainty``: ``{property: relative uncertainty}`` (default:
    the shipped granite's). Returns ``{"rows": [...], "seeds": [...]}``."""
    from tqdm.auto import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    values = dict(REFERENCE if values is None else values)
    lab_uncertainty = lab_uncertainty or _lab_uncertainty()
    store_path = out / "rve_store.json"
    setup = repr((material, cell_sizes, strength_sizes, values))
    store = json.loads(store_path.read_text()) if store_path.exists() else {}
    if store.get("setup") != setup:
        store = {"setup": setup, "runs": {}}
    jobs = [("E", n) for n in cell_sizes] + [(p, n) for p in ("UCS", "BTS") for n in strength_sizes]
    bar = tqdm(total=len(jobs) * len(material.seeds), desc="RVE", disable=not progress)
    for prop, size in jobs:
        missing = [seed for seed in material.seeds if f"{prop}-{size}-{seed}" not in store["runs"]]
        if prop == "E":
            runs = [_elastic(material, size, seed, values) for seed in missing]
        else:
            runs = _strengths(material, prop, size, values, missing) if missing else []
        for seed, run in zip(missing, runs):
            store["runs"][f"{prop}-{size}-{seed}"] = run
        if missing:
            tmp = store_path.with_suffix(".tmp")
            tmp.write_text(json.dumps(store))
            tmp.replace(store_path)
        bar.update(len(material.seeds))
    bar.close()
    rows = []
    for prop, size in [(p, n) for p in ("E", "nu") for n in cell_sizes] + jobs[len(cell_sizes):]:
        runs = [store["runs"][f"{'E' if prop == 'nu' else prop}-{size}-{seed}"] for seed in material.seeds]
        mean, std, se = mean_and_spread([r[prop] for r in runs])
        rows.append({"property": prop, "size": size, "disks": float(np.mean([r["disks"] for r in runs])),
                     "mean": mean, "std": std, "se": se, "cv": abs(std / mean),
                     "lab": lab_uncertainty[prop], "representative": abs(std / mean) <= lab_uncertainty[prop],
                     "bracketed": sum(r.get("bracketed", True) for r in runs),
                     "shipped": sum(r["origin"] == "shipped" for r in runs),
                     "seconds": float(np.mean([r["seconds"] for r in runs])),
                     "values": [r[prop] for r in runs]})
    study = {"rows": rows, "seeds": list(material.seeds), "values": values, "material": repr(material)}
    (out / "rve.json").write_text(json.dumps(study, indent=2))
    (out / "rve.md").write_text(rve_table(study))
    plot_rve(study, out / "rve.png")
    return study


def smallest_representative(study: dict) -> dict:
    """``{property: smallest representative size, or None}``."""
    found = {}
    for prop in PROPERTIES:
        sizes = [r["size"] for r in study["rows"] if r["property"] == prop and r["representative"]]
        found[prop] = min(sizes) if sizes else None
    return found


def rve_table(study: dict) -> str:
    """The Markdown report of :func:`run_rve`."""
    v = study["values"]
    lines = ["# Representative sizes", "",
             f"Springs k_n = {v['kn']:.3g}, k_t = {v['kt']:.3g} N/m; bonds N+ = {v['tensile']:.3g} N, "
             f"c = {v['cohesion']:.3g} N; {len(study['seeds'])} packings per size (mean +- standard deviation; "
             "CV: the standard deviation over the mean, against the lab's relative uncertainty).", "",
             "| property | size (disks asked) | disks | mean | std | std. error | CV | lab | representative | s per specimen |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: |"]
    for r in study["rows"]:
        flag = "yes" if r["representative"] else "no"
        if r["bracketed"] < len(r["values"]):
            flag += f" ({len(r['values']) - r['bracketed']} searches stopped before a 30 % drop: a cycling crack state or 400 breaks)"
        lines.append(f"| {r['property']} | {r['size']} | {r['disks']:.0f} | {r['mean']:.4g} | {r['std']:.3g} | "
                     f"{r['se']:.3g} | {100 * r['cv']:.1f} % | {100 * r['lab']:.0f} % | {flag} | {r['seconds']:.2f} |")
    found = smallest_representative(study)
    lines += ["", "Smallest representative size: " + ", ".join(
        f"{p} {found[p] if found[p] else 'none measured'}" for p in PROPERTIES) + ".", ""]
    return "\n".join(lines)


def plot_rve(study: dict, path) -> None:
    """Each property against the mean disk count, mean +- std, the lab's band about the
    largest size's mean."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(14, 3.4))
    for ax, prop in zip(axes, PROPERTIES):
        rows = [r for r in study["rows"] if r["property"] == prop]
        disks = np.array([r["disks"] for r in rows])
        mean, std = np.array([r["mean"] for r in rows]), np.array([r["std"] for r in rows])
        for r in rows:
            ax.plot(np.full(len(r["values"]), r["disks"]), r["values"], ".", color="0.7", ms=4)
        ax.errorbar(disks, mean, std, marker="o", capsize=3, color="C0")
        ax.axhspan(mean[-1] * (1 - rows[-1]["lab"]), mean[-1] * (1 + rows[-1]["lab"]), color="C1", alpha=0.2,
                   label="lab uncertainty")
        ax.set_xscale("log")
        ax.set_xlabel("disks")
        ax.set_title(prop)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _lab_uncertainty() -> dict:
    tests = {t.type: t for t in load_lab(LAB)}
    return {"E": tests["elastic"].uncertainty["E"], "nu": tests["elastic"].uncertainty["nu"],
            "UCS": tests["uniaxial"].uncertainty["UCS"], "BTS": tests["brazilian"].uncertainty["BTS"]}
