"""The four-target fit: E, nu, UCS and BTS of a granite together, with bonds across gaps.

The main job (:mod:`calibration.jobs.main_job`) bonds only the disks its cut puts in contact
and reads the exact brittle peaks: its UCS/BTS stays at 3.2 (granite: 22). What reaches
granite's ratio with its E and nu (``benchmarks/bench_strength_remedies.py``, README
"The disc of high-cohesion bonds does not split") is the material here:

- every pair of disks within ``reach`` mean radii bonded, each bond spanning its gap (a
  broken one carries compression only once its gap has closed: ``span_gaps``), the same
  shipped packings as the main job's;
- a cohesion well above the tensile strength (``rho = c / N+``, fitted), friction
  ``tan phi`` of the material;
- the strengths of the incremental law (smoothed over 5 % of its strength, Newton, the
  secant iteration, dynamic relaxation where both fail): the **UCS** is the peak of a
  rectangle between glued platens (:meth:`~calibration.lab.virtual_lab.PlatenTest.located_peak`),
  the **BTS** the Brazilian disc's reading ``2 P / (pi D)`` at its **first crack**
  (sliding platens; :meth:`~calibration.lab.virtual_lab.PlatenTest.first_crack`, exact).

Why the first crack: the lab's ``2 P / (pi D)`` is the elastic centre stress of the disc,
valid as a tensile strength when the disc splits from a central crack at that load (a
rock does: its crack runs at once). The model's disc cracks first near its centre, and
in tension, but does not split: it goes on carrying 3-4 times that load as a cracked
column (measured up to 1 000 disks), a test a lab would reject. So the model's BTS is
read where the lab's formula holds; the report gives the disc's peak beside it.

Stages (each stored in ``DIR/targets-KEY.json`` as it ends, so a killed run resumes):

1. ``elastic``: ``k_n, k_t`` so that the mean E and nu over periodic cells bonded to
   ``reach`` are the lab's (:func:`calibration.jobs.stages.fit_springs`);
2. ``ratio``: the located peaks and the first cracks are positively homogeneous of degree
   one in ``(N+, c)`` (linear springs: the platen path scales with the strengths), so the
   ratio UCS/BTS of the ensemble means depends on ``rho`` alone. The Illinois method
   finds the root of ``log(UCS/BTS) - log(lab)`` in ``log rho`` from ``bracket`` (widened
   until it brackets); each evaluation is the rectangles' located peaks and the discs'
   first cracks;
3. ``scale``: ``N+`` so that the mean first crack is the lab's BTS (exact: it is linear in
   ``N+``), ``c = rho N+``; then every virtual test at the fitted law (the UCS checks the
   homogeneity, the disc's peak shows what it carries past its crack).

``python -m calibration targets --out DIR [--small]`` runs it and writes ``report.md``
and ``result.json``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from calibration.fitting.labdata import load_lab
from calibration.fitting.roots import illinois_log_root
from calibration.jobs.stages import find_test, fit_springs
from calibration.lab.material import LAB, Material
from calibration.lab.virtual_lab import PLATENS, brazilian_test, ensemble_tests, tension_test, uniaxial_test
from jaxdem.errors import InvalidParameterError
from jaxdem.stochastic.statistics import mean_and_spread


@dataclass(frozen=True)
class TargetSetup:
    """The four-target fit's material and sizes (module docstring): ``reach`` the largest gap
    bonded (mean radii), ``disks`` of the UCS rectangles and Brazilian discs of the ratio
    stage, ``final_disks`` those on which ``N+`` is set and every test is read at the fitted
    law (``None``: ``disks``; UCS/BTS moves little with size, the strengths do), ``cell`` the
    periodic cells' (the packings: ``material.seeds``), ``bracket`` the first two
    ``rho = c / N+``, ``tolerance`` on ``|log(UCS/BTS) - log(lab)|``, ``evaluations`` the
    most ensemble evaluations of the ratio stage, ``bts_platens`` the disc's platens."""

    material: Material = field(default_factory=Material)
    reach: float = 1.0
    disks: int = 250
    final_disks: int | None = 500
    cell: int = 1000
    bracket: tuple = (5.0, 10.0)
    tolerance: float = 0.02
    evaluations: int = 8
    bts_platens: str = "sliding"

    def __post_init__(self):
        low, high = self.bracket if len(self.bracket) == 2 else (np.nan, np.nan)
        checks = {"reach": self.reach > 0, "disks": self.disks > 0, "cell": self.cell > 0,
                  "final_disks": self.final_disks is None or self.final_disks > 0,
                  "bracket": bool(0 < low < high < np.inf), "tolerance": self.tolerance > 0,
                  "evaluations": self.evaluations >= 2, "bts_platens": self.bts_platens in PLATENS}
        for name, ok in checks.items():
            if not ok:
                raise InvalidParameterError(f"TargetSetup.{name} = {getattr(self, name)!r} is not valid: reach, "
                                            "disks, cell, final_disks and tolerance are positive, bracket two "
                                            f"c/N+ with 0 < low < high, evaluations >= 2, bts_platens one of {PLATENS}")


SMALL_TARGETS = TargetSetup(material=Material(seeds=(0, 1)), disks=60, final_disks=None, cell=100)  # the tests' and --small


class TargetFit:
    """The specimens (of ``disks``, default the setup's) and virtual tests of one
    :class:`TargetSetup`; :meth:`evaluate` gives the ensembles' readings at one law."""

    def __init__(self, setup: TargetSetup, disks: int | None = None):
        m = setup.material
        self.setup = setup
        self.rectangles, rectangle_origins = m.strength_specimens("rectangle", disks or setup.disks)
        self.discs, disc_origins = m.strength_specimens("disc", disks or setup.disks)
        self.origins = {"UCS rectangle": rectangle_origins, "Brazilian disc": disc_origins}

    # the tests are built on first use: a resumed fit reads the ratio stage's from its store
    @functools.cached_property
    def ucs(self):
        return ensemble_tests(self.rectangles, uniaxial_test, self.setup.reach, span_gaps=True)

    @functools.cached_property
    def bts(self):
        return ensemble_tests(self.discs, brazilian_test, self.setup.reach, span_gaps=True,
                              platens=self.setup.bts_platens)

    @functools.cached_property
    def dts(self):
        return ensemble_tests(self.rectangles, tension_test, self.setup.reach, span_gaps=True)

    def cells(self):
        """The periodic cells' topologies bonded to ``reach`` and their origins."""
        m = self.setup.material
        return zip(*(m.periodic_cell(seed, self.setup.reach, self.setup.cell) for seed in m.seeds))

    def direct_tension(self, kn, kt, tensile, cohesion, tan_phi) -> list:
        """Every rectangle's direct tensile strength at its first crack (N/m; the tension
        test's peak is its first crack: ``tests/test_virtual_lab.py``)."""
        return [float(t.first_crack(kn, kt, tensile, cohesion, tan_phi)) for t in self.dts]

    def evaluate(self, kn, kt, tensile, cohesion, tan_phi, disc_peaks: bool = False) -> dict:
        """Every member's UCS (located peak), whether it was bracketed, and the disc's first
        crack (and, with ``disc_peaks``, its located peak), in N/m."""
        law = (kn, kt, tensile, cohesion, tan_phi)
        ucs = [t.located_peak(*law)[:2] for t in self.ucs]
        out = {"UCS": [float(v) for v, _ in ucs], "UCS bracketed": [bool(b) for _, b in ucs],
               "BTS": [float(t.first_crack(*law)) for t in self.bts]}
        if disc_peaks:
            peaks = [t.located_peak(*law)[:2] for t in self.bts]
            out.update({"BTS peak": [float(v) for v, _ in peaks], "BTS peak bracketed": [bool(b) for _, b in peaks]})
        return out


def _ratio(reading) -> float:
    return float(np.mean(reading["UCS"]) / np.mean(reading["BTS"]))


def solve_ratio(evaluate, goal: float, bracket, tolerance: float, evaluations: int, store: dict) -> float:
    """``rho`` with ``|log(ratio(rho) / goal)| <= tolerance``
    (:func:`~calibration.fitting.roots.illinois_log_root`, the bracket widened by factors of
    2 until it holds the root; ``evaluate(rho) -> reading``; ``store``: ``{str(rho):
    reading}``, read before evaluating and filled after). Raises
    :class:`~calibration.fitting.roots.RootNotFoundError` when ``evaluations`` run out."""

    def misfit(rho):
        key = f"{rho:.12g}"
        if key not in store:
            store[key] = evaluate(rho)
        return float(np.log(_ratio(store[key]) / goal))

    return illinois_log_root(misfit, bracket, tolerance=tolerance, evaluations=evaluations, widen=True,
                             what="c / N+")[0]


def run_targets(out, lab=LAB, setup: TargetSetup = TargetSetup(), max_steps: int = 30) -> dict:
    """Run the stages (module docstring) on the lab file ``lab`` and write ``report.md``
    and ``result.json`` to ``out``; returns the result dict. A killed run resumes from
    ``out/targets-KEY.json`` (``KEY``: a digest of the lab file and of ``setup`` but its
    ``final_disks``, which only the last stage reads)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tests = load_lab(lab)
    key = hashlib.sha1(repr((Path(lab).read_bytes(), replace(setup, final_disks=None), max_steps)).encode()
                       ).hexdigest()[:10]
    path = out / f"targets-{key}.json"
    store = json.loads(path.read_text()) if path.exists() else {"ratio": {}, "seconds": {}}

    def save():
        path.with_suffix(".tmp").write_text(json.dumps(store, indent=1))
        path.with_suffix(".tmp").replace(path)

    elastic_lab = find_test(tests, "elastic", ("E", "nu"))
    ucs_lab, bts_lab = find_test(tests, "uniaxial", ("UCS",)), find_test(tests, "brazilian", ("BTS",))
    thickness = ucs_lab.specimen.get("thickness", 1.0)
    target = {"UCS": ucs_lab.results["UCS"] * thickness, "BTS": bts_lab.results["BTS"] * thickness}
    goal = target["UCS"] / target["BTS"]
    material, start = setup.material, time.perf_counter()
    fit = TargetFit(setup)

    # 1. springs from E and nu on the cells bonded to reach
    cells, cell_origins = fit.cells()
    stage, elastic = fit_springs(cells, elastic_lab, thickness, out, max_steps, key)
    springs = stage["result"].values
    kn, kt, tan_phi = springs["kn"], springs["kt"], material.tan_phi
    store["seconds"].setdefault("elastic", stage["seconds"])

    # 2. rho = c / N+ from UCS/BTS, at a strength scale n0 (the ratio does not depend on it)
    n0 = target["BTS"] * 2.0 * material.mean_radius

    def evaluate(rho):
        t0 = time.perf_counter()
        reading = fit.evaluate(kn, kt, n0, rho * n0, tan_phi)
        reading["seconds"] = time.perf_counter() - t0
        print(f"  c/N+ = {rho:.4g}: UCS/BTS {_ratio(reading):.2f} (lab {goal:.2f}; UCS bracketed "
              f"{sum(reading['UCS bracketed'])}/{len(reading['UCS'])}; {reading['seconds']:.0f} s)", flush=True)
        return reading

    class Saving(dict):  # the ratio stage's store, written to disk after every evaluation
        def __setitem__(self, k, v):
            super().__setitem__(k, v)
            store["ratio"] = dict(self)
            save()

    rho = solve_ratio(evaluate, goal, setup.bracket, setup.tolerance, setup.evaluations, Saving(store["ratio"]))

    # 3. N+ from the BTS (linear) on the final specimens, then every test at the fitted law
    disks = setup.final_disks or setup.disks
    final = fit if disks == setup.disks else TargetFit(setup, disks)
    first = store["ratio"][f"{rho:.12g}"]["BTS"] if final is fit else [
        float(t.first_crack(kn, kt, n0, rho * n0, tan_phi)) for t in final.bts]
    tensile = target["BTS"] / float(np.mean(first)) * n0
    law = {"kn": kn, "kt": kt, "tensile": tensile, "cohesion": rho * tensile, "tan_phi": tan_phi}
    if store.get("fitted", {}).get("law") != law or store["fitted"].get("disks") != disks:
        print(f"  every test at the fitted law (c/N+ = {rho:.4g}) on the {disks}-disk specimens", flush=True)
        t0 = time.perf_counter()
        store["fitted"] = {"law": law, "disks": disks, "reading": final.evaluate(*law.values(), disc_peaks=True)}
        store["seconds"]["fitted law"] = time.perf_counter() - t0
        save()
    reading = dict(store["fitted"]["reading"], DTS=final.direct_tension(*law.values()))
    moduli = np.asarray(elastic(kn, kt))
    reading.update({"E": list(moduli[:, 0] / thickness), "nu": list(moduli[:, 1])})
    lab_values = {"E": elastic_lab.results["E"], "nu": elastic_lab.results["nu"], "UCS": target["UCS"] / thickness,
                  "BTS": target["BTS"] / thickness}
    uncertainty = {"E": elastic_lab.uncertainty["E"], "nu": elastic_lab.uncertainty["nu"],
                   "UCS": ucs_lab.uncertainty["UCS"], "BTS": bts_lab.uncertainty["BTS"]}
    result = {"setup": {**asdict(setup), "material": asdict(material)}, "law": law, "c_over_tensile": rho,
              "final_disks": disks,
              "lab": lab_values, "uncertainty": uncertainty, "targets": {}, "ratio_stage": store["ratio"],
              "elastic_fit": {"steps": stage["result"].steps, "reached": stage["result"].reached},
              "seconds": {**store["seconds"], "total this run": time.perf_counter() - start},
              "origins": {"periodic cell": list(cell_origins), **{f"{k}, ratio stage": v for k, v in fit.origins.items()},
                          **{f"{k}, final": v for k, v in final.origins.items()}}}
    for name in ("E", "nu", "UCS", "BTS", "BTS peak", "DTS"):
        values = np.asarray(reading[name]) / (1.0 if name in ("E", "nu") else thickness)
        mean, std, se = mean_and_spread(values)
        entry = {"mean": mean, "std": std, "se": se, "values": values.tolist()}
        if name in lab_values:
            entry["within"] = bool(abs(mean - lab_values[name]) <= uncertainty[name] * abs(lab_values[name]))
        result["targets"][name] = entry
    result["bracketed"] = {k: sum(reading[f"{k} bracketed"]) for k in ("UCS", "BTS peak")}
    (out / "result.json").write_text(json.dumps(result, indent=2))
    (out / "report.md").write_text(report(result))
    return result


def report(result: dict) -> str:
    """The Markdown report of :func:`run_targets`' ``result``."""
    t, lab, s = result["targets"], result["lab"], result["setup"]
    units = {"E": ("GPa", 1e9), "UCS": ("MPa", 1e6), "BTS": ("MPa", 1e6)}
    k = len(t["E"]["values"])
    lines = ["# Four targets with bonds across gaps", "",
             f"Bonds across gaps up to {s['reach']:g} mean radii; {result['final_disks']}-disk rectangles and discs "
             f"(c / N+ found on {s['disks']}-disk ones) and {s['cell']}-disk periodic cells, {k} packings each "
             "(means +- std; se: standard error of the mean). "
             "UCS: peak between glued platens; BTS: the Brazilian disc at its first crack "
             f"({s['bts_platens']} platens; `calibration.jobs.targets` says why).", "",
             "| target | lab | model | std | se | within the lab's uncertainty |", "| --- | ---: | ---: | ---: | ---: | --- |"]
    for name in ("E", "nu", "UCS", "BTS"):
        (unit, scale), e = units.get(name, ("", 1.0)), t[name]
        digits = ".4f" if name == "nu" else ".4g"
        lines.append(f"| {name}{f' ({unit})' if unit else ''} | {lab[name] / scale:.4g} +- "
                     f"{result['uncertainty'][name]:.0%} | {e['mean'] / scale:{digits}} | {e['std'] / scale:.3g} | "
                     f"{e['se'] / scale:.3g} | {'yes' if e['within'] else 'no'} |")
    peak = t["BTS peak"]
    lines += ["", f"UCS/BTS: lab {lab['UCS'] / lab['BTS']:.1f}, model {t['UCS']['mean'] / t['BTS']['mean']:.1f}. "
              f"The disc's peak at the fitted law: {peak['mean'] / 1e6:.1f} +- {peak['std'] / 1e6:.1f} MPa, "
              f"{peak['mean'] / t['BTS']['mean']:.1f} times its first crack (UCS/peak "
              f"{t['UCS']['mean'] / peak['mean']:.1f}): it does not split. Bracketed peaks: UCS "
              f"{result['bracketed']['UCS']}/{k}, disc {result['bracketed']['BTS peak']}/{k}. The direct tensile "
              f"strength (rectangles pulled apart, at their first crack, which is their peak): "
              f"{t['DTS']['mean'] / 1e6:.2f} +- {t['DTS']['std'] / 1e6:.2f} MPa.", "",
              "| parameter | value |", "| --- | ---: |"]
    law = result["law"]
    lines += [f"| k_n (N/m) | {law['kn']:.5g} |", f"| k_t (N/m) | {law['kt']:.5g} |",
              f"| k_t / k_n | {law['kt'] / law['kn']:.4f} |", f"| N+ (N) | {law['tensile']:.5g} |",
              f"| c (N) | {law['cohesion']:.5g} |", f"| c / N+ | {result['c_over_tensile']:.4g} |",
              f"| tan phi (fixed) | {law['tan_phi']:g} |", "",
              f"Ratio stage ({s['disks']}-disk specimens; the Illinois method in log(c/N+), at one strength "
              "scale):", "",
              "| c / N+ | mean UCS / mean BTS (first crack) | UCS bracketed | seconds |", "| ---: | ---: | ---: | ---: |"]
    for rho, r in sorted(result["ratio_stage"].items(), key=lambda item: float(item[0])):
        lines.append(f"| {float(rho):.4g} | {_ratio(r):.2f} | {sum(r['UCS bracketed'])}/{len(r['UCS'])} | "
                     f"{r['seconds']:.0f} |")
    lines += ["", "Seconds: " + ", ".join(f"{name} {v:.0f}" for name, v in result["seconds"].items()) + ".",
              "The friction angle is not fitted here (it needs the biaxial envelope at this law: "
              "`benchmarks/bench_envelope.py`).", ""]
    return "\n".join(lines)
