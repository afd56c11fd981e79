"""``jaxdem report``: the error-against-run-time studies and the stability matrix, as
Markdown (``report.md``), JSON (``report.json``) and plots.

- one Pareto plot per study of :mod:`jaxdem.studies.error_time` (error against the
  compiled run time; the front marked), with its table;
- the stability matrix (:mod:`jaxdem.studies.stability`): every cell's tolerance,
  measured value and outcome, and a count of each outcome; the report says in its
  first lines whether any cell ended out of tolerance, in a silent NaN/inf or a crash.

Small sizes by default (about a minute on 2 cores); ``full=True`` (``--full``) runs
the larger sizes and the intermediate values of every sweep (several minutes).
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections import Counter
from datetime import datetime, timezone
from pathlib import Path

import jax

from jaxdem.io.plotting import pareto, pareto_front
from jaxdem.studies.error_time import SIZES, STUDIES
from jaxdem.studies.stability import stability_matrix


def _table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def _g(x, digits=3) -> str:
    return "–" if x is None else f"{x:.{digits}g}"


def draw_report(report: dict, out: Path) -> list[Path]:
    """The Pareto plot of every study in ``report`` (as written to ``report.json``)."""
    return [pareto(study["rows"], Path(out) / f"pareto_{name}.png", title=study["title"])
            for name, study in report["error_time"].items()]


def write_report(out, full: bool = False, progress: bool = True) -> str:
    """Run every study, write ``report.md``, ``report.json`` and the plots into ``out``;
    returns a short summary."""

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    size = "full" if full else "small"
    t0 = time.perf_counter()
    studies = {}
    for name, (title, study) in STUDIES.items():
        if progress:
            print(f"error vs run time: {name} ...", flush=True)
        studies[name] = {"title": title, "rows": study(**SIZES[size][name])}
    cells = stability_matrix(full, progress)
    report = {
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"), "size": size,
        "machine": {"platform": platform.platform(), "python": platform.python_version(), "jax": jax.__version__,
                    "device": jax.devices()[0].device_kind, "cpu_count": os.cpu_count()},
        "error_time": studies, "stability": [c.as_dict() for c in cells],
        "seconds": time.perf_counter() - t0,
    }
    (out / "report.json").write_text(json.dumps(report, indent=1))
    draw_report(report, out)
    (out / "report.md").write_text(_markdown(report, cells))
    failed = [c for c in cells if not c.passed]
    return (f"wrote {out}/report.md, report.json and {len(studies)} Pareto plots in {report['seconds']:.0f} s; "
            f"stability matrix: {len(cells)} cells, {len(failed)} failed")


def _markdown(report, cells) -> str:

    m = report["machine"]
    counts = Counter(c.outcome for c in cells)
    bad = sum(v for k, v in counts.items() if k not in ("within tolerance", "named error"))
    parts = [
        f"# jaxdem report ({report['size']} sizes)",
        "",
        f"Created {report['created']} by `jaxdem report{' --full' if report['size'] == 'full' else ''}` in "
        f"{report['seconds']:.0f} s on {m['device']} ({m['cpu_count']} cores), JAX {m['jax']}, "
        f"Python {m['python']}.",
        "",
        f"**Stability matrix: {len(cells)} cells — {counts['within tolerance']} within their tolerance, "
        f"{counts['named error']} ended in a named error, {bad} failed "
        f"(out of tolerance {counts['out of tolerance']}, silent NaN/inf {counts['silent NaN/inf']}, "
        f"crash {counts['crash']}).**",
        "",
        "## Error against run time",
        "",
        "Run times are of the compiled function (median of warm calls; CHOLMOD's factor cache "
        "cleared before each), compile time apart (about 0 where a row reuses the program that an "
        "earlier row of the same shapes compiled). Rows on the Pareto front (no other row is both "
        "faster and more accurate) are marked ★.",
    ]
    for name, study in report["error_time"].items():
        rows = study["rows"]
        front = set(pareto_front([r["time"] for r in rows], [r["error"] for r in rows]).tolist())
        parts += ["", f"### {study['title']}", "", f"![{name}](pareto_{name}.png)", "",
                  _table(["method", "size", "DOF", "compile (s)", "run (s)", "error", "front"],
                         [[r["method"], r["label"], r["dof"], _g(r["compile_s"], 2), _g(r["time"], 3), _g(r["error"]),
                           "★" if k in front else ""] for k, r in enumerate(rows)])]
    parts += ["", "## Stability matrix", "",
              "Each cell passes when its error is finite and within the stated tolerance, or when the "
              "input is rejected with a named error (a `JaxdemError`); tolerance – means the case must "
              "be rejected.", ""]
    parts.append(_table(["study", "case", "dtype", "tolerance", "value", "outcome", "detail"],
                        [[c.study, c.case, c.dtype, _g(c.tolerance, 2), _g(c.value), c.outcome,
                          c.detail.replace("|", "/")[:110]] for c in cells]))
    return "\n".join(parts) + "\n"
