"""The fit report: a Markdown summary and a figure of the loss and parameter histories."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend, imported on first use (deferred: matplotlib
    takes longer to import than the rest of the package)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_report(result, problem, out: Path) -> None:
    """Write ``report.md`` and ``history.png`` for a :class:`~calibration.fitting.optimise.FitResult`."""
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
    plt = pyplot()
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
