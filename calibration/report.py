"""The fit report: a Markdown summary and a figure of the loss and parameter histories."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_report(result, problem, out: Path) -> None:
    """Write ``report.md`` and ``history.png`` for a :class:`~calibration.fit.FitResult`."""
    lines = [f"# Fit report ({problem.method})", "", result.message, "", "## Targets", "",
             "| quantity | target |", "| --- | ---: |"]
    lines += [f"| {k} | {v:.6g} |" for k, v in problem.targets.items()]
    lines += ["", "## Parameters (±1 std, Gauss-Newton covariance)", "", result.table(), "",
              "## Correlations", "", "| | " + " | ".join(result.names) + " |",
              "| --- |" + " ---: |" * len(result.names)]
    lines += [f"| {n} | " + " | ".join(f"{c:.3f}" for c in row) + " |" for n, row in zip(result.names, result.correlation)]
    lines += ["", f"Flat directions: {result.flat_directions or 'none'}", "",
              f"Steps: {result.steps}, model evaluations: {result.evaluations}, converged: {result.converged}", ""]
    (out / "report.md").write_text("\n".join(lines))
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    steps = [h["step"] for h in result.history]
    if steps:
        ax1.semilogy(steps, [max(h["loss"], 1e-300) for h in result.history], "o-")
        for name in result.names:
            values = np.array([h["params"][name] for h in result.history])
            ax2.semilogy(steps, np.abs(values / result.values[name]), "o-", label=name)
    ax1.set_xlabel("step")
    ax1.set_ylabel("loss")
    ax2.set_xlabel("step")
    ax2.set_ylabel("parameter / fitted value")
    ax2.legend()
    fig.savefig(out / "history.png", dpi=110, bbox_inches="tight")
    plt.close(fig)


def write_main_job_report(out: Path, stages: dict, summary: dict, material, tunnel, elastic_target) -> None:
    """``report.md``, ``gauges.png``, ``strength.png`` and ``history.png`` of the main job
    (:mod:`calibration.main_job`)."""
    from .scaled_model import GAUGES

    lab_g, model_g, homogenised_g = summary["gauges"]
    E2, nu = elastic_target
    s1, s2, s3 = (stages[k]["result"] for k in ("scaled_model", "elastic", "strength"))
    rows = [("scaled model", "k_n, k_t", "gauges, all steps",
             f"rms {np.sqrt(np.mean((model_g / lab_g - 1.0) ** 2)):.2%} (relative, per reading)", stages["scaled_model"]),
            ("elastic", "k_n, k_t", f"E t = {E2:.4g} N/m, nu = {nu:.3g}",
             f"{summary['elastic'][0] / E2 - 1.0:+.2e}, {summary['elastic'][1] / nu - 1.0:+.2e}", stages["elastic"]),
            ("strength", "N+, c", "UCS t = {:.4g}, BTS t = {:.4g} N/m".format(*summary["strength_target"]),
             ", ".join(f"{a / b - 1.0:+.2%}" for a, b in zip(summary["strength"], summary["strength_target"])),
             stages["strength"])]
    lines = ["# Main job: SPFC springs and bonds of Lac du Bonnet granite", "",
             f"Material: random disks of mean radius {material.mean_radius * 1e3:g} mm (uniform +-30 %), bond gap "
             f"{material.bond_gap} radii, friction tan phi = {material.tan_phi}, smoothing width {material.width}. "
             "Disks: " + ", ".join(f"{k} {v}" for k, v in summary["disks"].items()) + ".", "",
             "| stage | fitted | targets | error of the fitted model | steps | evaluations | time (s) | outcome |",
             "| --- | --- | --- | --- | ---: | ---: | ---: | --- |"]
    lines += [f"| {a} | {b} | {c} | {d} | {s['result'].steps} | {s['result'].evaluations} | {s['seconds']:.1f} | "
              f"{s['result'].message} |" for a, b, c, d, s in rows]
    lines += ["", "## 1. Springs from the scaled tunnel model (FHEM lab record)", "", s1.table(), "",
              "| gauge | lab (FHEM), last step | SPFC, stage 1 springs | error | SPFC, stage 2 springs | error |",
              "| --- | ---: | ---: | ---: | ---: | ---: |"]
    lines += [f"| {g} | {lab_g[-1, k]:.5g} | {model_g[-1, k]:.5g} | {model_g[-1, k] / lab_g[-1, k] - 1.0:+.2%} | "
              f"{homogenised_g[-1, k]:.5g} | {homogenised_g[-1, k] / lab_g[-1, k] - 1.0:+.2%} |"
              for k, g in enumerate(GAUGES)]
    e1 = summary["elastic_of_stage1"]
    lines += ["", f"These springs give the periodic cell E t = {e1[0]:.4g} N/m ({e1[0] / E2 - 1.0:+.1%}) and "
              f"nu = {e1[1]:.3f} ({e1[1] / nu - 1.0:+.1%}).", "",
              "## 2. Springs from E and nu (periodic cell)", "", s2.table(), "",
              f"Stage 1 / stage 2 springs: k_n {s1.values['kn'] / s2.values['kn']:.3f}, "
              f"k_t {s1.values['kt'] / s2.values['kt']:.3f}.", "",
              "## 3. Bond strengths from UCS and BTS", "", s3.table(), "",
              "UCS/BTS: lab {:.1f}, model {:.2f}; peaks inside the platen paths: {}.".format(
                  summary["strength_target"][0] / summary["strength_target"][1],
                  summary["strength"][0] / summary["strength"][1],
                  {k: bool(v[2]) for k, v in summary["curves"].items()})
              + f" Platen paths relocated {stages['strength'].get('relocations', 0)} time(s).", "",
              "UCS/BTS of the material against N+/c (the scan that starts the fit; scaling both strengths "
              "scales both tests):", "", "| N+/c | " + " | ".join(f"{r:g}" for r, _ in stages["strength"]["ratio_scan"])
              + " |", "| --- |" + " ---: |" * len(stages["strength"]["ratio_scan"]),
              "| UCS/BTS | " + " | ".join(f"{q:.2f}" for _, q in stages["strength"]["ratio_scan"]) + " |", ""]
    (out / "report.md").write_text("\n".join(lines))

    plt = _plt()
    fig, axes = plt.subplots(1, len(GAUGES), figsize=(4 * len(GAUGES), 3.5))
    step = tunnel.platen_path() * 1e3
    for k, (ax, g) in enumerate(zip(axes, GAUGES)):
        ax.plot(step, lab_g[:, k], "ko", label="lab (FHEM)")
        ax.plot(step, model_g[:, k], "C0-", label="SPFC, springs of stage 1")
        ax.plot(step, homogenised_g[:, k], "C2--", label="SPFC, springs of stage 2 (E, nu)")
        ax.set_xlabel("platen displacement (mm)")
        ax.set_title(f"{g} ({'N' if g == 'load' else 'm'})")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "gauges.png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    for ax, (title, (displacement, load, _)) in zip(axes, summary["curves"].items()):
        ax.plot(displacement * 1e3, load / 1e6, "C1.-")
        ax.set_xlabel("platen displacement (mm)")
        ax.set_ylabel("platen load (MN per m thickness)")
        ax.set_title(f"{title}, fitted bonds")
    fig.tight_layout()
    fig.savefig(out / "strength.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5, 3.5))
    for name, s in stages.items():
        history = s["result"].history
        if history:
            ax.semilogy([h["step"] for h in history], [max(h["loss"], 1e-300) for h in history], "o-", label=name)
    ax.set_xlabel("Levenberg-Marquardt step")
    ax.set_ylabel("loss")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "history.png", dpi=110)
    plt.close(fig)
