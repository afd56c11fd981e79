"""The API reference, generated at build time, and a check that it is complete.

One page per module of ``jaxdem`` and ``calibration`` (every module whose dotted path has
no part with a leading underscore) under ``_generated/api/``: the module's docstring, then
every public function and class it defines (its ``__module__`` is the module, its name has
no leading underscore). A package page lists its modules. Names a module imports from
elsewhere are documented where they are defined, so nothing is documented twice.

After the build the check compares the documented Python objects with the public names
and fails the build on any name that is missing or has no docstring.
"""

import ast
import importlib
import inspect
import pkgutil
from pathlib import Path

from sphinx.errors import ExtensionError
from sphinx.util.nodes import make_refnode

PACKAGES = ("jaxdem", "calibration")


def modules():
    """Dotted names of the public modules of the packages, packages first."""
    names = []
    for package in PACKAGES:
        root = importlib.import_module(package)
        names.append(package)
        names += sorted(m.name for m in pkgutil.walk_packages(root.__path__, package + ".")
                        if not any(part.startswith("_") for part in m.name.split(".")))
    return names


def own_names(modname):
    """Public functions and classes that ``modname`` defines, in source order."""
    module = importlib.import_module(modname)
    found = []
    for name, obj in vars(module).items():
        wrapped = callable(obj) and hasattr(obj, "__wrapped__")  # jax.jit and friends
        if name.startswith("_") or not (inspect.isfunction(obj) or inspect.isclass(obj) or wrapped):
            continue
        if getattr(obj, "__module__", None) == modname:
            found.append(name)
    return found


def own_constants(modname):
    """``[(name, comment)]`` of the public upper-case constants ``modname`` assigns at its
    top level, each with the comment on its line or the comment lines just above it."""
    module = importlib.import_module(modname)
    try:
        source = inspect.getsource(module)
    except (OSError, TypeError):
        return []
    lines = source.splitlines()
    found, seen = [], set()
    for stmt in ast.parse(source).body:
        targets = (stmt.targets if isinstance(stmt, ast.Assign)
                   else [stmt.target] if isinstance(stmt, ast.AnnAssign) else [])
        for t in targets:
            if isinstance(t, ast.Name) and t.id.isupper() and not t.id.startswith("_") and t.id not in seen:
                seen.add(t.id)
                line = lines[stmt.lineno - 1]
                comment = line.split("#", 1)[1].strip() if "#" in line and stmt.end_lineno == stmt.lineno else ""
                above, k = [], stmt.lineno - 2
                while k >= 0 and lines[k].lstrip().startswith("#"):
                    above.insert(0, lines[k].strip().lstrip("#").strip())
                    k -= 1
                found.append((t.id, " ".join(above + ([comment] if comment else []))))
    return found


def public_names():
    """``{dotted name: object}`` of every public function and class of the packages."""
    out = {}
    for modname in modules():
        module = importlib.import_module(modname)
        out.update({f"{modname}.{n}": getattr(module, n) for n in own_names(modname)})
    return out


def page(modname, children):
    module = importlib.import_module(modname)
    lines = [modname, "=" * len(modname), "", f".. automodule:: {modname}", "   :no-members:", ""]
    for name in own_names(modname):
        if inspect.isclass(getattr(module, name)):
            lines += [f".. autoclass:: {modname}.{name}", "   :members:", "   :undoc-members:",
                      "   :show-inheritance:", ""]
        else:
            lines += [f".. autofunction:: {modname}.{name}", ""]
    for name, comment in own_constants(modname):
        value = repr(getattr(module, name, None))
        lines += [f".. py:data:: {name}"] + ([f"   :value: {value}"] if len(value) <= 80 else []) + [""]
        if comment:
            for ch in "\\*`|_":
                comment = comment.replace(ch, "\\" + ch)
            lines += ["   " + comment, ""]
    if children:
        lines += [".. rubric:: Modules", "", ".. toctree::", "   :maxdepth: 1", ""]
        lines += [f"   {c}" for c in children] + [""]
    return "\n".join(lines) + "\n"


def write_pages(app):
    folder = Path(app.srcdir) / "_generated" / "api"
    folder.mkdir(parents=True, exist_ok=True)
    names = modules()
    for modname in names:
        is_package = hasattr(importlib.import_module(modname), "__path__")
        children = [n for n in names if is_package and n.rpartition(".")[0] == modname]
        text = page(modname, children)
        target = folder / f"{modname}.rst"
        if not target.exists() or target.read_text() != text:
            target.write_text(text)


def check(app, exception):
    if exception is not None or app.builder.name != "html":
        return
    documented = set(app.env.get_domain("py").objects)
    names = public_names()
    missing = sorted(n for n in names if n not in documented)
    undocumented = sorted(n for n, obj in names.items() if not (inspect.getdoc(obj) or "").strip())
    if missing or undocumented:
        raise ExtensionError("API reference incomplete:\n"
                             + "".join(f"  not in the reference: {n}\n" for n in missing)
                             + "".join(f"  no docstring: {n}\n" for n in undocumented))


def _lookup(dotted):
    """The object at a dotted path (a module prefix, then attributes), or ``None``."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except (ImportError, ValueError):
            continue
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def resolve_reexport(app, env, node, contnode):
    """Resolve a Python cross-reference to the place its object is documented: a
    package's re-export (``jaxdem.solve.solve``), a name a module imports
    (``detect_contacts`` inside a module that imports it), or a method named from inside
    its class (``peak``)."""
    if node.get("refdomain") != "py":
        return None
    objects = env.get_domain("py").objects
    target = node["reftarget"].lstrip("~.")
    module, cls = node.get("py:module"), node.get("py:class")
    candidates = [target]
    if module and cls:
        candidates.append(f"{module}.{cls}.{target}")
    if module:
        candidates.append(f"{module}.{target}")
    for candidate in candidates:
        if candidate in objects:
            canonical = candidate
        else:
            obj = _lookup(candidate)
            home, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
            if not (isinstance(home, str) and isinstance(qualname, str)):
                continue
            canonical = f"{home}.{qualname}"
            if canonical not in objects:
                continue
        return make_refnode(app.builder, node["refdoc"], objects[canonical].docname, canonical, contnode, canonical)
    return None


def setup(app):
    app.connect("builder-inited", write_pages)
    app.connect("build-finished", check)
    app.connect("missing-reference", resolve_reexport)
    return {"parallel_read_safe": True}
