"""FHEM scenes (``model = "fhem"``): a honeycomb of elastic cells, its supports and loads.

Keys (consistent user units; E and strengths as stresses, tractions as force per
length of unit thickness)::

    model = "fhem"
    [mesh]         rectangle = {nx, ny} | outline = [[x, y], ...] (convex, counter-clockwise)
                   a (hexagon side), holes = [[cx, cy, r], ...], face_names = [...]
    [material]     E, nu, plane = "strain" | "stress",
                   element = "trefftz" (default) | "vem" | "bem" | "bem_equilibrated" | "bem_projected",
                   per_edge (boundary elements per edge), alpha (penalty k_n a / E),
                   kt_ratio, tau (VEM stabilisation), dtype = "float64" | "float32"
    [gravity]      density, g = [gx, gy]        (body force rho g per volume, eq. 4's V)
    [eigenstrain]  exx, eyy, exy                 (every cell; Eshelby forces, eq. 5)
    [solver]       method = "auto" | "direct" | "cholesky" | "cg" | "amg"
    [[faces]]      name (a side of the outline, or "hole0", ...), ux, uy, traction = [tx, ty]
    [law], [increments]                          (interface laws, :mod:`jaxdem.scene.law`)

A rectangle's faces are ``bottom``, ``right``, ``top``, ``left``; an outline's are
``side0``, ``side1``, ... unless ``face_names`` names them. Every node starts free;
a face entry prescribes the DOFs it gives a number (``"free"`` frees them again) and
adds its traction. What the scene leaves out is not computed: no ``[gravity]``, no
body force; no ``[eigenstrain]``, no Eshelby forces; no ``[law]``, one linear solve.
The ``[law]`` acts on the interface springs (stiffness ``alpha E / a`` and
``kt_ratio`` times that), by default the paper's rock law (``shear_breaks = false``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from jaxdem.contact.bond import BondParams
from jaxdem.elements import ELEMENTS
from jaxdem.errors import InvalidGeometryError, InvalidParameterError, SceneError
from jaxdem.geometry.honeycomb import PolygonMesh, honeycomb_mesh, honeycomb_rectangle
from jaxdem.linalg.linear import SCENE_METHODS
from jaxdem.models.checks import check_fhem_supports
from jaxdem.models.fhem import FHEMParams, FHEMSystem, edge_nodes, fhem_params, fhem_system, traction_loads
from jaxdem.scene.law import Increments, proportional_path, read_increments, read_law
from jaxdem.scene.schema import apply_dofs, check_keys, choice, integer, number, pair, read_toml
from jaxdem.solve.fhem_static import solve_fhem
from jaxdem.solve.incremental import run_fhem

_KEYS = {
    "": {"title", "model", "mesh", "material", "gravity", "eigenstrain", "solver", "faces", "law", "increments"},
    "mesh": {"rectangle", "outline", "a", "holes", "face_names"},
    "rectangle": {"nx", "ny"},
    "material": {"E", "nu", "plane", "element", "per_edge", "alpha", "kt_ratio", "tau", "dtype"},
    "gravity": {"density", "g"},
    "eigenstrain": {"exx", "eyy", "exy"},
    "solver": {"method"},
    "faces": {"name", "ux", "uy", "traction"},
}


@dataclass(frozen=True)
class FHEMScene:
    """A loaded FHEM scene: mesh, system, parameters, optional law and increments."""

    title: str
    mesh: PolygonMesh
    system: FHEMSystem
    params: FHEMParams
    method: str = "auto"
    law: BondParams | None = None
    increments: Increments | None = None
    model = "fhem"

    @property
    def incremental(self) -> bool:
        return self.law is not None

    @classmethod
    def from_toml(cls, path: str | Path) -> "FHEMScene":
        return cls.from_dict(read_toml(path))

    @classmethod
    def from_dict(cls, data: dict) -> "FHEMScene":
        """Build the scene from the parsed TOML mapping (module docstring)."""
        check_keys(data, _KEYS[""], "the scene")
        for part in ("mesh", "material"):
            if part not in data:
                raise SceneError(f"an FHEM scene needs a [{part}] table")
        mesh = _mesh(data["mesh"])
        mat = data["material"]
        check_keys(mat, _KEYS["material"], "[material]")
        w = "[material]"
        element = choice(mat, "element", w, tuple(ELEMENTS), "trefftz")
        dtype = choice(mat, "dtype", w, ("float64", "float32"), "float64")
        per_edge = integer(mat, "per_edge", w, 1)

        n_nodes = mesh.edge_cell.size * per_edge
        fixed, prescribed, traction = np.zeros((n_nodes, 2), bool), np.zeros((n_nodes, 2)), []
        names = sorted(set(mesh.face.tolist()))
        for k, face in enumerate(data.get("faces", [])):
            where = f"[[faces]] #{k}"
            check_keys(face, _KEYS["faces"], where)
            if face.get("name") not in names:
                raise SceneError(f"{where}.name must be one of the mesh's faces {names}, got {face.get('name')!r}")
            edges = mesh.external[mesh.face == face["name"]]
            apply_dofs(face, ("ux", "uy"), edge_nodes(edges, per_edge), fixed, prescribed, where)
            if "traction" in face:
                traction.append((edges, pair(face, "traction", where)))
        try:
            system = fhem_system(mesh, element, choice(mat, "plane", w, ("strain", "stress"), "strain"), fixed,
                                 per_edge, dtype)
        except ValueError as err:
            raise SceneError(f"[material]: {err}") from None
        load = sum((traction_loads(system, edges, t) for edges, t in traction), np.zeros((n_nodes, 2)))
        body_force = None
        if "gravity" in data:
            g = data["gravity"]
            check_keys(g, _KEYS["gravity"], "[gravity]")
            body_force = number(g, "density", "[gravity]", positive=True, kind="density") * np.asarray(
                pair(g, "g", "[gravity]", (0.0, -9.81)))
        eigenstrain = None
        if "eigenstrain" in data:
            e = data["eigenstrain"]
            check_keys(e, _KEYS["eigenstrain"], "[eigenstrain]")
            eps = [number(e, k, "[eigenstrain]", 0.0) for k in ("exx", "eyy", "exy")]
            eigenstrain = np.tile(eps, (mesh.n_cells, 1))
        E, nu = number(mat, "E", w, positive=True, kind="stress"), number(mat, "nu", w)
        alpha = number(mat, "alpha", w, positive=True) if "alpha" in mat else None
        kt_ratio = number(mat, "kt_ratio", w, 1.0, non_negative=True)
        try:
            params = fhem_params(system, E, nu, alpha, kt_ratio, load, prescribed, number(mat, "tau", w, 1.0, True),
                                 body_force, eigenstrain)
        except InvalidParameterError as err:
            raise SceneError(f"[material]: {err}") from None
        solver = data.get("solver", {})
        check_keys(solver, _KEYS["solver"], "[solver]")
        kn = float(params.alpha) * E / mesh.a
        law = read_law(data, system.spring_dofs.shape[0], kn, kt_ratio * kn, shear_breaks=False, strength="stress")
        increments = None if law is None else read_increments(data, float(law.width))
        return cls(str(data.get("title", "FHEM scene")), mesh, system, params,
                   choice(solver, "method", "[solver]", SCENE_METHODS, "auto"), law, increments)

    def check(self) -> None:
        """Name a cluster of cells left free to move rigidly (before an incremental run)."""
        check_fhem_supports(self.system)

    def solve(self):
        """Checked static solve of a linear scene (:func:`jaxdem.solve.fhem_static.solve_fhem`)."""
        return solve_fhem(self.system, self.params, self.method)

    def path(self):
        return proportional_path(self.params.load, self.params.prescribed, self.increments.steps)

    def run(self, path, state=None, u_start=None, peak_start=0.0, direction=None):
        """Run ``path`` (or a chunk of it): :func:`~jaxdem.solve.incremental.run_fhem`."""
        return run_fhem(self.system, self.params, self.law, path, state=state, u_start=u_start,
                        peak_start=peak_start, direction=direction, **self.increments.options())


def _mesh(spec) -> PolygonMesh:
    check_keys(spec, _KEYS["mesh"], "[mesh]")
    w = "[mesh]"
    a = number(spec, "a", w, positive=True, kind="length")
    holes = spec.get("holes", [])
    if not isinstance(holes, list) or any(not isinstance(h, list) or len(h) != 3 for h in holes):
        raise SceneError(f"{w}.holes must be a list of [cx, cy, radius], got {holes!r}")
    if ("rectangle" in spec) == ("outline" in spec):
        raise SceneError(f"{w} needs exactly one of 'rectangle' or 'outline'")
    try:
        if "rectangle" in spec:
            rect = spec["rectangle"]
            check_keys(rect, _KEYS["rectangle"], "[mesh.rectangle]")
            return honeycomb_rectangle(integer(rect, "nx", "[mesh.rectangle]"), integer(rect, "ny", "[mesh.rectangle]"),
                                       a, holes)
        return honeycomb_mesh(np.asarray(spec["outline"], dtype=float), a, holes, face_names=spec.get("face_names"))
    except (InvalidGeometryError, ValueError) as err:
        raise SceneError(f"{w}: {err}") from None
