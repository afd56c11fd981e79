"""Pages of the measured results, generated at build time from the files the benchmarks write.

Every ``benchmarks/results/*.json`` becomes one page under ``_generated/results/``: its
scalars as a table, its lists of rows as tables, nested records as sections, long arrays
summarised by count and range, and the figures of the same name beside it. Nothing on
those pages is copied by hand, so a rerun benchmark updates its page at the next build.
"""

import json
import math
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "benchmarks" / "results"
MAX_ROWS = 60
MAX_DEPTH = 4


def _scalar(v):
    return v is None or isinstance(v, (bool, int, float, str))


def _fmt(v):
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}"
    if isinstance(v, list) and all(_scalar(x) for x in v) and len(v) <= 8:
        return ", ".join(_fmt(x) for x in v)
    if isinstance(v, list):
        numbers = [x for x in v if isinstance(x, (int, float)) and not isinstance(x, bool)]
        if numbers and len(numbers) == len(v):
            return f"{len(v)} values, {_fmt(min(numbers))} to {_fmt(max(numbers))}"
        return f"{len(v)} items"
    if isinstance(v, dict):
        return f"{len(v)} fields"
    return str(v).replace("|", "\\|").replace("\n", " ")


def _inline(v):
    return _scalar(v) or (isinstance(v, list) and all(_scalar(x) for x in v))


def _table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(row) + " |" for row in rows]
    return out + [""]


def render(value, depth=2):
    """Markdown lines for one JSON value, sections from heading level ``depth``."""
    if isinstance(value, dict):
        flat = [(k, v) for k, v in value.items() if _inline(v)]
        nested = [(k, v) for k, v in value.items() if not _inline(v)]
        out = _table(["field", "value"], [[f"`{k}`", _fmt(v)] for k, v in flat]) if flat else []
        for k, v in nested:
            if depth > MAX_DEPTH:
                out += [f"- `{k}`: {_fmt(v)}", ""]
                continue
            out += ["#" * depth + f" {k}", ""] + render(v, depth + 1)
        return out
    if isinstance(value, list) and value and all(isinstance(r, dict) for r in value):
        keys = []
        for row in value:
            keys += [k for k in row if k not in keys]
        rows = [[_fmt(row.get(k, "")) for k in keys] for row in value[:MAX_ROWS]]
        out = _table([f"`{k}`" for k in keys], rows)
        if len(value) > MAX_ROWS:
            out += [f"({len(value) - MAX_ROWS} more rows in the file.)", ""]
        return out
    return [_fmt(value), ""]


def title(stem):
    return stem.replace("_", " ").capitalize()


def write_pages(app):
    folder = Path(app.srcdir) / "_generated" / "results"
    folder.mkdir(parents=True, exist_ok=True)
    stems = sorted(p.stem for p in RESULTS.glob("*.json"))
    for stem in stems:
        data = json.loads((RESULTS / f"{stem}.json").read_text())
        lines = [f"# {title(stem)}", ""]
        script = next((f"benchmarks/bench_{s}.py" for s in (stem, stem.split("_before")[0])
                       if (ROOT / f"benchmarks/bench_{s}.py").exists()), None)
        source = f"`benchmarks/results/{stem}.json`" + (f", written by `python {script}`" if script else "")
        lines += [f"Generated from {source}.", ""]
        for png in sorted(RESULTS.glob(f"{stem}*.png")):
            lines += [f"![{png.stem}](../../../benchmarks/results/{png.name})", ""]
        lines += render(data)
        page = folder / f"{stem}.md"
        text = "\n".join(lines) + "\n"
        if not page.exists() or page.read_text() != text:
            page.write_text(text)
    index = ["# Benchmark results", "",
             "One page per results file of `benchmarks/`, generated when the manual is built.", "",
             "```{toctree}", ":maxdepth: 1", ""] + stems + ["```", ""]
    (folder / "index.md").write_text("\n".join(index))


def setup(app):
    app.connect("builder-inited", write_pages)
    return {"parallel_read_safe": True}
