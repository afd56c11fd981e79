"""The main job's report: ``report.md`` (targets, parameters, prediction, specimen
statistics, time per stage) and its figures (gauges, strength curves, fit histories)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calibration.fitting.report import pyplot
from calibration.lab.scaled_model import GAUGES
from jaxdem.stochastic.statistics import mean_and_spread

PREDICTION_GOAL = 0.05  # a gauge is predicted when the ensemble mean is within this of the lab


def _pm(values, digits=4) -> str:
    """``mean +- std`` of a sample."""
    mean, std, _ = mean_and_spread(values)
    return f"{mean:.{digits}g} +- {std:.2g}"


def write_main_job_report(out: Path, stages: dict, summary: dict, material, tunnel, elastic_target) -> None:
    """``report.md``, ``gauges.png``, ``strength.png`` and ``history.png`` of the main job
    (:mod:`calibration.jobs.main_job`)."""
    (out / "report.md").write_text("\n".join(_markdown(stages, summary, material, elastic_target)))
    plt = pyplot()
    _gauges_figure(plt, out, stages, summary, tunnel)
    _strength_figure(plt, out, summary["curves"])
    _history_figure(plt, out, stages)


def _reached(stages, summary, material, elastic_target) -> dict:
    """``{target: reached}``: the four lab targets and the gauges of the finest twin."""
    E2, nu = elastic_target
    lab_g, u = summary["lab_gauges"], summary["uncertainty"]
    mean_e, mean_s, target = _means(summary)
    finest = stages["prediction"]["twins"][material.twins[-1]]["readings"].mean(axis=0)
    errors = finest[-1] / lab_g[-1] - 1.0
    reached = {f"{name} within its lab uncertainty ({u[name]:.0%})": abs(value - 1.0) <= u[name] for name, value in
               (("E", mean_e[0] / E2), ("nu", mean_e[1] / nu), ("UCS", mean_s[0] / target[0]),
                ("BTS", mean_s[1] / target[1]))}
    reached.update({f"{g} predicted within {PREDICTION_GOAL:.0%} (finest twin)": abs(e) <= PREDICTION_GOAL
                    for g, e in zip(GAUGES, errors)})
    return reached


def _means(summary):
    """``(mean E t and nu, mean UCS and BTS, the strength targets)``."""
    strengths = summary["strengths"]
    return (summary["elastic"].mean(axis=0), np.array([strengths["UCS"].mean(), strengths["BTS"].mean()]),
            summary["strength_target"])


def _markdown(stages, summary, material, elastic_target) -> list[str]:
    """The lines of ``report.md``: the stages, the targets, the specimens and one section per stage."""
    E2, nu = elastic_target
    s_e, s_s = stages["elastic"]["result"], stages["strength"]["result"]
    K = len(material.seeds)
    mean_e, mean_s, target = _means(summary)
    u = summary["uncertainty"]
    reached = _reached(stages, summary, material, elastic_target)
    rows = [("1 elastic", "k_n, k_t", f"mean E t = {E2:.4g} N/m, nu = {nu:.3g}",
             f"{mean_e[0] / E2 - 1.0:+.2e}, {mean_e[1] / nu - 1.0:+.2e}", stages["elastic"]),
            ("2 strength", "N+, c", "mean UCS t = {:.4g}, BTS t = {:.4g} N/m".format(*target),
             ", ".join(f"{a / b - 1.0:+.2%}" for a, b in zip(mean_s, target)), stages["strength"]),
            ("4 cross-check: gauges", "k_n, k_t", "gauges, all steps (coarsest twins, mean)",
             "rms {:.2%} (relative, per reading)".format(
                 np.sqrt(np.mean((summary["cross_check_gauges"] / summary["lab_gauges"] - 1.0) ** 2))),
             stages["scaled_model"])]
    lines = ["# Main job: SPFC springs and bonds of Lac du Bonnet granite, then the scaled model predicted", "",
             f"Material: random disks of mean radius {material.mean_radius * 1e3:g} mm (uniform +-30 %), every "
             f"specimen cut by disk centres from periodic packings jammed at area fraction {material.fraction}, "
             f"bond gap {material.bond_gap} radii, friction tan phi = {material.tan_phi} (bonds and closed cracks); "
             "strengths of the hard brittle law, exact (saw-tooth search, jaxdem.solve.brittle_peak). "
             f"Ensembles of {K} packings (seeds {list(material.seeds)}); a target is matched by "
             "the ensemble mean, weighted by the lab uncertainty and the ensemble's standard error together.", "",
             "| stage | fitted | targets | error of the fitted model | steps | evaluations | time (s) | outcome |",
             "| --- | --- | --- | --- | ---: | ---: | ---: | --- |"]
    lines += [f"| {a} | {b} | {c} | {d} | {s['result'].steps} | {s['result'].evaluations} | {s['seconds']:.1f} | "
              f"{s['result'].message} |" for a, b, c, d, s in rows]
    lines += ["", "## Calibrated values", "", "| parameter | value | std (lab and ensemble) | relative |",
              "| --- | ---: | ---: | ---: |"]
    for result in (s_e, s_s):
        lines += [f"| {n} | {result.values[n]:.5g} | {result.std[n]:.3g} | {abs(result.std[n] / result.values[n]):.2%} |"
                  for n in result.names]
    lines += ["", "## Targets", "", "| target | reached |", "| --- | --- |"]
    lines += [f"| {k} | {'yes' if v else 'no'} |" for k, v in reached.items()]
    if abs(mean_s[0] / mean_s[1] / (target[0] / target[1]) - 1.0) > u["UCS"] + u["BTS"]:
        lines += ["", "UCS and BTS are not both reachable: UCS/BTS of the lab {:.1f}, of the material {:.2f} at best "
                  "over the N+/c scan. This is the limit of contact bonds read at their peaks, not of the fit; "
                  "flat joints do not lift it. Bonds across gaps with a high cohesion, the Brazilian disc read at "
                  "its first crack, reach all four targets: `python -m calibration targets` "
                  "(`calibration.jobs.targets`).".format(
                      target[0] / target[1], max(q for _, q in stages["strength"]["ratio_scan"]))]
    return lines + _specimen_section(summary) + _stage_sections(stages, summary, material, elastic_target)


def _specimen_section(summary) -> list[str]:
    """Specimen statistics and the representative-size table."""
    elastic, strengths, u = summary["elastic"], summary["strengths"], summary["uncertainty"]
    lines = ["", "## Specimens (mean +- std over the packings)", "",
              "| specimen | disks | area fraction | interior fraction | coordination | interior coordination | "
              "origin |", "| --- | ---: | ---: | ---: | ---: | ---: | --- |"]
    for name, stats in summary["statistics"].items():
        origin = summary["origins"].get(name, [])
        shipped = f"{sum(o == 'shipped' for o in origin)}/{len(origin)} shipped"
        lines.append(f"| {name} | {_pm([s['disks'] for s in stats])} | {_pm([s['fraction'] for s in stats], 3)} | "
                     f"{_pm([s['interior_fraction'] for s in stats], 3)} | {_pm([s['coordination'] for s in stats], 3)} | "
                     f"{_pm([s['interior_coordination'] for s in stats], 3)} | {shipped} |")
    lines += ["", "Interior: disks at least two mean diameters inside the envelope (all of a periodic cell).", "",
              "Representative sizes: a single specimen is representative when its property's packing-to-packing "
              "CV is below the lab's uncertainty (the RVE study, `python -m calibration rve`, measures it against "
              "size):", "", "| property | specimen | CV over the packings | lab uncertainty | representative | "
              "standard error of the matched mean |", "| --- | --- | ---: | ---: | --- | ---: |"]
    for name, values, specimen in (("E", elastic[:, 0], "periodic cell"), ("nu", elastic[:, 1], "periodic cell"),
                                   ("UCS", strengths["UCS"], "UCS rectangle"),
                                   ("BTS", strengths["BTS"], "Brazilian disc")):
        mean, std, se = mean_and_spread(values)
        cv = abs(std / mean)
        lines.append(f"| {name} | {specimen} | {cv:.1%} | {u[name]:.0%} | {'yes' if cv <= u[name] else 'no'} | "
                     f"{abs(se / mean):.1%} |")
    lines += ["", "Where no affordable size is representative (the RVE study found none up to 3 000-disk cells and "
              "2 000-disk strength specimens), the fit matches the ensemble mean, whose standard error enters "
              "the residual's weight and the parameters' uncertainty."]
    return lines


def _stage_sections(stages, summary, material, elastic_target) -> list[str]:
    """One section per stage: springs, bond strengths, the prediction, the cross-check."""
    E2, nu = elastic_target
    s_e, s_s, s_x = (stages[k]["result"] for k in ("elastic", "strength", "scaled_model"))
    elastic, strengths = summary["elastic"], summary["strengths"]
    _, mean_s, target = _means(summary)
    lab_g, twins = summary["lab_gauges"], stages["prediction"]["twins"]
    lines = ["", "## 1. Springs from E and nu (periodic cells)", "", s_e.table(), "",
              "| quantity | mean +- std | std. error | lab |", "| --- | ---: | ---: | ---: |"]
    for k, (name, lab) in enumerate((("E t (N/m)", E2), ("nu", nu))):
        mean, std, se = mean_and_spread(elastic[:, k])
        lines.append(f"| {name} | {mean:.5g} +- {std:.3g} | {se:.3g} | {lab:.5g} |")
    lines += ["", "## 2. Bond strengths from UCS and BTS", "", s_s.table(), "",
              "| quantity | mean +- std | std. error | CV | lab | per packing |", "| --- | ---: | ---: | ---: | ---: | --- |"]
    for k, name in enumerate(("UCS", "BTS")):
        mean, std, se = mean_and_spread(strengths[name])
        lines.append(f"| {name} t (N/m) | {mean:.4g} +- {std:.3g} | {se:.3g} | {abs(std / mean):.1%} | "
                     f"{target[k]:.4g} | {', '.join(f'{v:.3g}' for v in strengths[name])} |")
    curves = summary["curves"]
    lines += ["", "UCS/BTS: lab {:.1f}, model (means) {:.2f}; searches run until the load fell 30 % below the peak "
              "(the others stopped earlier, at a cycling crack state): {}."
              .format(target[0] / target[1], mean_s[0] / mean_s[1],
                      {k: f"{sum(bool(c[2]) for c in v)}/{len(v)}" for k, v in curves.items()}), "",
        "Mean UCS/BTS of the material against N+/c (the scan that starts the fit; scaling both strengths "
        "scales both tests):", "", "| N+/c | " + " | ".join(f"{r:g}" for r, _ in stages["strength"]["ratio_scan"])
        + " |", "| --- |" + " ---: |" * len(stages["strength"]["ratio_scan"]),
        "| UCS/BTS | " + " | ".join(f"{q:.2f}" for _, q in stages["strength"]["ratio_scan"]) + " |", "",
        "## 3. The scaled model predicted (stage-1 springs; last load step)", "",
        "Each twin is cut where the material's elastic skin falls on the model's faces "
        "(jaxdem.geometry.tunnel_specimen); a gauge reads the mean of its 3 nearest disks. Error of the mean "
        "+- its standard error over the packings.", "",
        "| twin | disks | " + " | ".join(f"{g}: mean +- std (error of mean)" for g in GAUGES) + " |",
        "| --- | ---: |" + " ---: |" * len(GAUGES),
        "| lab (FHEM) | | " + " | ".join(f"{v:.5g}" for v in lab_g[-1]) + " |"]
    for radius, twin in twins.items():
        last = twin["readings"][:, -1]
        cells = []
        for k in range(len(GAUGES)):
            mean, std, se = mean_and_spread(last[:, k])
            cells.append(f"{mean:.4g} +- {std:.2g} ({mean / lab_g[-1, k] - 1.0:+.1%} +- {se / abs(lab_g[-1, k]):.1%})")
        lines.append(f"| r = {radius * 1e3:g} mm ({len(twin['disks'])} packings) | {_pm(twin['disks'])} | "
                     + " | ".join(cells) + " |")
    left_out = [f"r = {r * 1e3:g} mm, {note}" for r, t in twins.items() for note in t.get("left_out", [])]
    if left_out:
        lines += ["", "Twins left out (their cut leaves a mechanism, a named error): " + "; ".join(left_out) + "."]
    e1 = summary["elastic_of_cross_check"].mean(axis=0)
    lines += ["", "## 4. Cross-check: springs fitted to the gauges directly", "", s_x.table(), "",
              f"Gauge springs / E-nu springs: k_n {s_x.values['kn'] / s_e.values['kn']:.3f}, "
              f"k_t {s_x.values['kt'] / s_e.values['kt']:.3f}. They give the periodic cells (mean) "
              f"E t = {e1[0]:.4g} N/m ({e1[0] / E2 - 1.0:+.1%}) and nu = {e1[1]:.3f} ({e1[1] / nu - 1.0:+.1%}).", ""]
    return lines


def _gauges_figure(plt, out, stages, summary, tunnel) -> None:
    """``gauges.png``: the lab record, the prediction per twin with its band, the cross-check."""
    lab_g, twins = summary["lab_gauges"], stages["prediction"]["twins"]
    fig, axes = plt.subplots(1, len(GAUGES), figsize=(4 * len(GAUGES), 3.5))
    step = tunnel.platen_path() * 1e3
    for k, (ax, g) in enumerate(zip(axes, GAUGES)):
        ax.plot(step, lab_g[:, k], "ko", label="lab (FHEM)")
        for c, (radius, twin) in enumerate(twins.items()):
            mean, std = twin["readings"][:, :, k].mean(axis=0), twin["readings"][:, :, k].std(axis=0, ddof=1)
            ax.plot(step, mean, f"C{c}-", label=f"predicted, r = {radius * 1e3:g} mm")
            ax.fill_between(step, mean - std, mean + std, color=f"C{c}", alpha=0.2)
        ax.plot(step, summary["cross_check_gauges"][:, k], "k:", label="gauge fit (cross-check)")
        ax.set_xlabel("platen displacement (mm)")
        ax.set_title(f"{g} ({'N' if g == 'load' else 'm'})")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "gauges.png", dpi=110)
    plt.close(fig)


def _strength_figure(plt, out, curves) -> None:
    """``strength.png``: the saw-tooth of every packing's UCS and BTS test at the fitted bonds."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    for ax, (title, members) in zip(axes, curves.items()):
        for displacement, load, _ in members:
            ax.plot(displacement * 1e3, load / 1e6, ".-", ms=2, lw=0.8)
        ax.set_xlabel("platen displacement (mm)")
        ax.set_ylabel("platen load (MN per m thickness)")
        ax.set_title(f"{title}, fitted bonds, {len(members)} packings")
    fig.tight_layout()
    fig.savefig(out / "strength.png", dpi=110)
    plt.close(fig)


def _history_figure(plt, out, stages) -> None:
    """``history.png``: the loss of every stage's fit against its steps."""
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for name, stage in stages.items():
        history = stage["result"].history if "result" in stage else []
        if history:
            ax.semilogy([h["step"] for h in history], [max(h["loss"], 1e-300) for h in history], "o-", label=name)
    ax.set_xlabel("Levenberg-Marquardt step")
    ax.set_ylabel("loss")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "history.png", dpi=110)
    plt.close(fig)
