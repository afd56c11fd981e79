"""The layers import one way (``docs/architecture.md``).

Every import of a project module counts, at module level or inside a function. A module
may import its own package (without cycles) and any package of a lower layer; a package
face (``jaxdem/__init__.py``, ``calibration/__init__.py``) sits above every room of its
own package. Imports inside functions are allowed only for the heavy or optional
third-party modules in ``DEFERRED``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# layer of each room (a package or a top-level module); lower imports nothing higher
LAYERS = {
    "jaxdem.errors": 0,
    "jaxdem.geometry": 1, "jaxdem.io": 1,
    "jaxdem.elements": 2, "jaxdem.contact": 2,
    "jaxdem.linalg": 3,
    "jaxdem.models": 4,
    "jaxdem.solve": 5,
    "jaxdem.stochastic": 6, "jaxdem.scene": 6,
    "jaxdem.studies": 7,
    "jaxdem": 8,  # the face
    "jaxdem.runner": 9, "jaxdem.report": 9,
    "jaxdem.cli": 10, "jaxdem.__main__": 11,
    "calibration.fitting": 20,
    "calibration.lab": 21,
    "calibration.jobs": 22, "calibration.studies": 22,
    "calibration": 23,  # the face
    "calibration.__main__": 24,
    "calibration.examples": 25,  # scripts that regenerate the shipped data
}
# third-party modules a function may import on first use: optional extras, or slow to import
DEFERRED = {"matplotlib", "meshio", "distributed", "dask", "pyamg", "tqdm", "nbformat", "nbclient", "skfem",
            "sksparse", "tomllib", "make_lab"}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted((ROOT / "jaxdem").rglob("*.py")) + sorted((ROOT / "calibration").rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _room(module: str) -> str:
    """The longest key of ``LAYERS`` that is ``module`` or a package above it."""
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        name = ".".join(parts[:k])
        if name in LAYERS:
            return name
    raise KeyError(f"{module} belongs to no layer: add its room to LAYERS and to docs/architecture.md")


def _target(name: str) -> str | None:
    """The project module an import names (``a.b.c`` may be the module ``a.b`` and its attribute ``c``)."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


def _imports(module: str):
    """``(target module, line, inside a function)`` of every project import of ``module``,
    and the third-party imports made inside functions."""
    tree = ast.parse(MODULES[module].read_text())
    package = module if MODULES[module].name == "__init__.py" else module.rpartition(".")[0]
    inner = {id(n) for f in ast.walk(tree) if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
             for n in ast.walk(f)}
    project, deferred = [], []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([node.module] if node.module else []))
            # ``from package import submodule`` imports the submodule; the package is its parent
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        targets = {t for t in map(_target, names) if t is not None and t != module}
        project += [(t, node.lineno, id(node) in inner) for t in targets]
        if id(node) in inner and not targets:
            deferred += [(names[0], node.lineno)]
    return project, deferred


GRAPH = {m: _imports(m) for m in MODULES}


def test_every_module_has_a_layer():
    for module in MODULES:
        _room(module)


def test_no_upward_or_sideways_import():
    bad = []
    for module, (project, _) in GRAPH.items():
        room = _room(module)
        for target, line, _ in project:
            other = _room(target)
            if other != room and LAYERS[other] >= LAYERS[room]:
                bad.append(f"{MODULES[module].relative_to(ROOT)}:{line} imports {target} "
                           f"(layer {LAYERS[other]} from layer {LAYERS[room]})")
    assert not bad, "\n".join(bad)


def test_no_import_cycle():
    graph = {m: sorted({t for t, _, _ in GRAPH[m][0]}) for m in MODULES}
    state, stack, cycles = {}, [], []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in graph[m]:
            if state.get(t) == 1:
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m)
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


def test_project_imports_sit_at_module_level():
    inner = [f"{MODULES[m].relative_to(ROOT)}:{line} imports {t} inside a function"
             for m, (project, _) in GRAPH.items() for t, line, within in project if within]
    assert not inner, "\n".join(inner)


def test_deferred_imports_are_heavy_or_optional():
    other = [f"{MODULES[m].relative_to(ROOT)}:{line} defers {name}" for m, (_, deferred) in GRAPH.items()
             for name, line in deferred if name.split(".")[0] not in DEFERRED]
    assert not other, "\n".join(other)


@pytest.mark.parametrize("source, target", [("jaxdem.models.spfc", "jaxdem.solve.static"),
                                            ("jaxdem.geometry.packing", "jaxdem.models.spfc"),
                                            ("calibration.lab.material", "calibration.jobs.main_job")])
def test_the_check_sees_an_upward_import(source, target):
    room, other = _room(source), _room(target)
    assert other != room and LAYERS[other] >= LAYERS[room]


def import_table() -> str:
    """The Markdown table of ``docs/architecture.md``: each room, its layer and the rooms it imports."""
    uses = {room: set() for room in LAYERS}
    for module, (project, _) in GRAPH.items():
        room = _room(module)
        uses[room] |= {_room(t) for t, _, _ in project} - {room}
    order = sorted(LAYERS, key=lambda r: (LAYERS[r], r))
    rows = ["| layer | room | imports |", "| ---: | --- | --- |"]
    rows += [f"| {LAYERS[r]} | `{r}` | {', '.join(f'`{u}`' for u in sorted(uses[r], key=order.index)) or '-'} |"
             for r in order]
    return "\n".join(rows)


def test_the_architecture_page_shows_the_import_graph():
    page = (ROOT / "docs" / "architecture.md").read_text()
    assert import_table() in page, "docs/architecture.md's import table is stale: python tests/test_layers.py prints it"


if __name__ == "__main__":
    print(import_table())
