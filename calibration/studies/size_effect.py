"""The size-effect study: Monte Carlo strength of one specimen type at several sizes.

``python -m calibration study --out DIR`` runs it (:func:`run_size_effect`): for every
size, ``n`` realisations of Weibull bond strengths (tensile strength ``Weibull(m, 1)``,
cohesion ``Weibull(m, cohesion)``, both per bond and independent) on a lattice specimen
(``tension``: the periodic strip of :func:`~calibration.lab.strength.tension_strip`;
``brazilian``: a flattened lattice disc), solved by sequentially linear analysis
(:mod:`calibration.lab.strength`), plus the deterministic specimen (``m = inf``) of the
same size. Each size keeps a resumable store under ``DIR/store/``. Outputs:
``size_effect.json`` (per size: the strength statistics, a Weibull fit with 90 %
intervals, first-crack statistics and crack summaries; the fitted size exponent),
``size_effect.md`` and three figures: ``histogram.png``, ``weibull.png`` and
``size_effect.png`` (log-log).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from calibration.fitting.report import pyplot
from calibration.lab.strength import brazilian_specimen, tension_strip
from calibration.studies.strength_mc import strength_realisation
from jaxdem.geometry.lattice import lattice_disc
from jaxdem.stochastic.driver import run_study
from jaxdem.stochastic.fields import Weibull
from jaxdem.stochastic.statistics import size_effect_fit, summary, weibull_fit, weibull_plot_points


@dataclass(frozen=True)
class StudySetup:
    """Specimen type, sizes (strip width in disks, or disc diameter in disks), Weibull
    modulus, realisations per size, and the bond model (``kn = 1``, radius 1)."""

    specimen: str = "tension"
    sizes: tuple[int, ...] = (6, 10, 16, 24)
    modulus: float = 8.0
    n: int = 200
    seed: int = 0
    chunk: int = 16
    steps: int = 48
    kt: float = 0.25
    cohesion: float = 2.0
    tan_phi: float = 0.5
    correlation_length: float | None = None

    def build(self, size: int):
        if self.specimen == "tension":
            return tension_strip(size, 2 * max(1, round(0.6 * size)), steps=self.steps)
        if self.specimen == "brazilian":
            return brazilian_specimen(lattice_disc(size), steps=self.steps)
        raise ValueError(f"unknown specimen {self.specimen!r}; use 'tension' or 'brazilian'")


def run_size_effect(setup: StudySetup, out: Path, devices=None, progress: bool = True, client=None) -> dict:
    """Run the study of ``setup``, write the outputs of the module docstring to ``out`` and
    return the ``size_effect.json`` content. ``client``: a Dask client or scheduler
    address to run the chunks on (:func:`jaxdem.stochastic.driver.run_study`)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows, samples = [], {}
    for size in setup.sizes:
        specimen = setup.build(size)
        row = {"size": size, "bonds": specimen.n_bonds, "disks": specimen.system.n_disks}
        for m, n in ((np.inf, 1), (setup.modulus, setup.n)):
            realise, shared = strength_realisation(
                specimen, 1.0, setup.kt, Weibull(m, 1.0), Weibull(m, setup.cohesion), setup.tan_phi,
                correlation_length=setup.correlation_length)
            fingerprint = json.dumps({**asdict(setup), "size": size, "modulus": m, "n": n}, sort_keys=True, default=str)
            result = run_study(realise, n, seed=setup.seed, chunk=setup.chunk, shared=shared, devices=devices,
                               store=out / "store" / f"size_{size}_m_{m}", fingerprint=fingerprint,
                               progress=progress, description=f"size {size}, m = {m}", client=client)
            v = result.values
            if m == np.inf:
                row["deterministic"] = float(v["strength"][0])
                continue
            samples[size] = v["strength"]
            fit = weibull_fit(v["strength"])
            row.update({
                "strength": summary(v["strength"]), "first_crack": summary(v["first_crack"]),
                "weibull": asdict(fit), "bracketed": float(np.mean(v["bracketed"])),
                "broken": float(np.mean(v["broken"])), "tensile_fraction": float(np.mean(v["tensile_fraction"])),
                "crack_spread": float(np.mean(v["crack_spread"])),
                "rate": result.rate, "compile_s": result.compile_s,
            })
        rows.append(row)
    fit = size_effect_fit([r["size"] for r in rows], [r["strength"]["mean"] for r in rows],
                          [r["strength"]["se_mean"] for r in rows])
    report = {"setup": asdict(setup), "sizes": rows, "size_effect": asdict(fit)}
    (out / "size_effect.json").write_text(json.dumps(report, indent=1, default=str))
    (out / "size_effect.md").write_text(_markdown(report))
    _figures(rows, samples, fit, setup, out)
    return report


def _markdown(report) -> str:
    setup, fit = report["setup"], report["size_effect"]
    lines = [f"# Size effect: {setup['specimen']}, Weibull m = {setup['modulus']}, {setup['n']} realisations per size",
             "", f"Fitted mean strength ~ size^(-beta): beta = {fit['exponent']:.4f} +- {fit['exponent_se']:.4f} "
             f"(weakest link of a 2D specimen: 2/m = {2 / setup['modulus']:.4f}).", "",
             "| size | disks | bonds | deterministic | mean | CoV | Weibull m (90 %) | first crack | broken at peak "
             "| tensile | bracketed | realisations/s |",
             "| ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: |"]
    for r in report["sizes"]:
        w, s = r["weibull"], r["strength"]
        lines.append(f"| {r['size']} | {r['disks']} | {r['bonds']} | {r['deterministic']:.4f} | {s['mean']:.4f} "
                     f"+- {s['se_mean']:.4f} | {s['cov']:.3f} | {w['modulus']:.1f} ({w['modulus_interval'][0]:.1f}-"
                     f"{w['modulus_interval'][1]:.1f}) | {r['first_crack']['mean']:.4f} | {r['broken']:.1f} | "
                     f"{r['tensile_fraction']:.2f} | {r['bracketed']:.2f} | {r['rate']:.1f} |")
    short = [f"{r['size']} ({100 * r['bracketed']:.0f} %)" for r in report["sizes"] if r["bracketed"] < 1.0]
    if short:
        lines += ["", f"Not every run reached its peak within {setup['steps']} breaks (sizes and the fraction that did: "
                  f"{', '.join(short)}); their strengths are lower bounds: raise --steps."]
    return "\n".join(lines + [""])


def _figures(rows, samples, fit, setup, out):
    plt = pyplot()
    largest = rows[-1]["size"]
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.hist(samples[largest], bins=max(8, setup.n // 10), density=True, alpha=0.7)
    w = rows[-1]["weibull"]
    s = np.linspace(samples[largest].min() * 0.9, samples[largest].max() * 1.1, 200)
    m, s0 = w["modulus"], w["scale"]
    ax.plot(s, m / s0 * (s / s0) ** (m - 1) * np.exp(-((s / s0) ** m)), "k-", label=f"Weibull fit m = {m:.1f}")
    ax.set_xlabel("strength")
    ax.set_ylabel("density")
    ax.set_title(f"size {largest}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "histogram.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5, 4))
    for r in rows:
        x, y = weibull_plot_points(samples[r["size"]])
        ax.plot(x, y, ".", label=f"size {r['size']} (m = {r['weibull']['modulus']:.1f})")
    ax.set_xlabel("log strength")
    ax.set_ylabel("log(-log(1 - F))")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "weibull.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5, 4))
    sizes = np.array([r["size"] for r in rows], dtype=float)
    ax.errorbar(sizes, [r["strength"]["mean"] for r in rows], yerr=[r["strength"]["se_mean"] for r in rows],
                fmt="o", label=f"m = {setup.modulus}")
    ax.loglog(sizes, fit.amplitude * sizes ** (-fit.exponent), "-", label=f"fit: beta = {fit.exponent:.3f}")
    ax.loglog(sizes, [r["deterministic"] for r in rows], "s--", label="m = inf")
    ax.set_xlabel("size")
    ax.set_ylabel("mean strength")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "size_effect.png", dpi=120)
    plt.close(fig)
