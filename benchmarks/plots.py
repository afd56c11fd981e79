"""The one plotting helper of the benchmarks: log-log curves (Pareto plots) to a PNG."""

from __future__ import annotations


def loglog_curves(curves, path, xlabel, ylabel, title):
    """``curves``: ``{label: [(x, y), ...]}``; writes ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    for label, points in curves.items():
        ax.loglog(*zip(*points), "o-", label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
