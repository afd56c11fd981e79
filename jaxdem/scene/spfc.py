"""SPFC scenes (``model = "spfc"``, the default): one TOML file describing packing, springs, supports and loads.

A scene decides what is compiled: without ``[gravity]`` no body-force term is
traced, without ``[eigenforces]`` no eigenforce term, with ``rotations = false``
the system has 2 DOF per body. The schema (all lengths, forces and stiffnesses in
the user's consistent units) is documented in the manual (docs/guide/scenes.md); in short::

    [packing]      csv = "file.csv" | yade = "file.txt" | lattice = {nx, ny, radius}
                   | random = {n, fraction, dispersity, distribution, aspect, seed}
                   contact_tol, overlap_tol, scale, remove_floating, min_contacts
    [springs]      kn, kt, wall_kn, wall_kt, rotations,
                   elements, radius_multiplier (bonds with width: each disk-disk bond a
                   flat joint of ``elements`` elements across 2 radius_multiplier r,
                   :func:`~jaxdem.geometry.flat_joints`; stiffnesses and strengths are
                   per bond, each element holds its share)
    [gravity]      density, g = [gx, gy], thickness
    [eigenforces]  lambda_n, lambda_t
    [solver]       method = "auto" | "cholesky" | "direct" | "cg" | "amg"
    [[walls]]      name, side | (point, normal), ux, uy, phi, force, moment
    [[disks]]      ids | near = side (within = radii), ux, uy, phi, force, moment
    [law], [increments]   contact law and load path of an incremental run (:mod:`.law`);
                   disk-wall contacts get no tensile strength or cohesion

A DOF given a number is prescribed to that value; ``"free"`` frees it. DOFs that
no entry names stay as they start: disks free, walls prescribed to 0. Disk ids
refer to the packing as loaded (after ``remove_floating``, if asked for).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from jaxdem.contact.bond import BondParams
from jaxdem.errors import SceneError
from jaxdem.geometry import (
    ContactTopology,
    FlatJoints,
    Packing,
    Wall,
    detect_contacts,
    flat_joints,
    platen,
    random_packing,
    read_csv,
    read_yade,
    remove_floating,
    triangular_packing,
)
from jaxdem.linalg.linear import SCENE_METHODS
from jaxdem.models.checks import check_params, check_supports
from jaxdem.models.spfc import SPFCParams, SPFCSystem, spfc_params, spfc_system
from jaxdem.scene.law import Increments, proportional_path, read_increments, read_law
from jaxdem.scene.schema import apply_dofs, check_keys, choice, flag, integer, number, pair, read_toml
from jaxdem.solve import solve
from jaxdem.solve.incremental import run_spfc

_KEYS = {
    "": {"title", "model", "packing", "springs", "gravity", "eigenforces", "solver", "walls", "disks", "law",
         "increments"},
    "packing": {"csv", "yade", "lattice", "random", "contact_tol", "overlap_tol", "scale",
                "remove_floating", "min_contacts"},
    "lattice": {"nx", "ny", "radius"},
    "random": {"n", "fraction", "dispersity", "distribution", "aspect", "seed"},
    "springs": {"kn", "kt", "wall_kn", "wall_kt", "rotations", "elements", "radius_multiplier"},
    "gravity": {"density", "g", "thickness"},
    "eigenforces": {"lambda_n", "lambda_t"},
    "solver": {"method"},
    "walls": {"name", "side", "point", "normal", "ux", "uy", "phi", "force", "moment"},
    "disks": {"ids", "near", "within", "ux", "uy", "phi", "force", "moment"},
}
_DOF_NAMES = ("ux", "uy", "phi")


def _check_keys(table: dict, kind: str, where: str) -> None:
    check_keys(table, _KEYS[kind], where)


@dataclass(frozen=True)
class SPFCScene:
    """A loaded SPFC scene: packing, walls, topology, compiled-ready system and parameters.
    ``topology`` holds one slot per spring (per element of a bond with width);
    ``joints`` (:class:`~jaxdem.geometry.FlatJoints`) maps them to their bonds."""

    title: str
    packing: Packing
    walls: tuple[Wall, ...]
    topology: ContactTopology
    system: SPFCSystem
    params: SPFCParams
    method: str = "auto"
    law: BondParams | None = None
    increments: Increments | None = None
    joints: FlatJoints | None = None
    model = "spfc"

    @property
    def incremental(self) -> bool:
        """Whether the scene has a contact law (an incremental run) or is one linear solve."""
        return self.law is not None

    @classmethod
    def from_toml(cls, path: str | Path) -> "SPFCScene":
        """Read and validate a scene file (relative data paths are taken from its folder)."""
        return cls.from_dict(read_toml(path), base=Path(path).parent)

    @classmethod
    def from_dict(cls, data: dict, base: Path = Path(".")) -> "SPFCScene":
        """Build a scene from the parsed TOML mapping (see module docstring)."""
        _check_keys(data, "", "the scene")
        for part in ("packing", "springs"):
            if part not in data:
                raise SceneError(f"the scene needs a [{part}] table")
        pk = data["packing"]
        _check_keys(pk, "packing", "[packing]")
        packing = _load_packing(pk, base)
        sp = data["springs"]
        _check_keys(sp, "springs", "[springs]")
        rotations = flag(sp, "rotations", "[springs]", True)
        dpb = 3 if rotations else 2

        wall_specs = data.get("walls", [])
        walls = tuple(_make_wall(w, packing, n) for n, w in enumerate(wall_specs))
        contact_tol = number(pk, "contact_tol", "[packing]", 1e-6)
        overlap_tol = number(pk, "overlap_tol", "[packing]", 1e-6)
        if pk.get("remove_floating", False):
            packing = remove_floating(packing, contact_tol, int(pk.get("min_contacts", 2)), walls)
        elements = integer(sp, "elements", "[springs]", 1, minimum=1)
        multiplier = number(sp, "radius_multiplier", "[springs]", 1.0, non_negative=True)
        joints = flat_joints(detect_contacts(packing, walls, contact_tol=contact_tol, overlap_tol=overlap_tol),
                             elements, multiplier)
        topology = joints.topology

        nb = topology.n_bodies
        fixed = np.zeros((nb, dpb), dtype=bool)
        fixed[packing.n:] = True  # walls start fixed at 0, disks free
        prescribed = np.zeros((nb, dpb))
        load = np.zeros((nb, dpb))
        for n, w in enumerate(wall_specs):
            _apply_bc(w, [packing.n + n], fixed, prescribed, load, dpb, f"[[walls]] #{n}")
        for n, d in enumerate(data.get("disks", [])):
            where = f"[[disks]] #{n}"
            _check_keys(d, "disks", where)
            _apply_bc(d, _select_disks(d, packing, where), fixed, prescribed, load, dpb, where)
        system = spfc_system(topology, rotations=rotations, fixed=fixed)

        kn = number(sp, "kn", "[springs]", kind="stiffness")
        kt = number(sp, "kt", "[springs]", kind="stiffness")
        wall = topology.is_wall_contact
        kn_c = np.where(wall, number(sp, "wall_kn", "[springs]", kn, kind="stiffness"), kn) * joints.share
        kt_c = np.where(wall, number(sp, "wall_kt", "[springs]", kt, kind="stiffness"), kt) * joints.share

        body_force = None
        if "gravity" in data:
            g = data["gravity"]
            _check_keys(g, "gravity", "[gravity]")
            vec = np.asarray(pair(g, "g", "[gravity]", (0.0, -9.81)))
            body_force = number(g, "density", "[gravity]", positive=True, kind="density") * number(
                g, "thickness", "[gravity]", 1.0, positive=True, kind="length") * vec
        eigen = None
        if "eigenforces" in data:
            e = data["eigenforces"]
            _check_keys(e, "eigenforces", "[eigenforces]")
            eigen = np.array([number(e, "lambda_n", "[eigenforces]", 0.0, kind="force"), number(e, "lambda_t", "[eigenforces]", 0.0, kind="force")])
        params = spfc_params(system, kn_c, kt_c, load=load, prescribed=prescribed, eigen=eigen,
                             body_force=body_force)
        solver = data.get("solver", {})
        _check_keys(solver, "solver", "[solver]")
        law = read_law(data, topology.n_contacts, kn_c, kt_c, wall=wall, strength="force", share=joints.share,
                       gaps=topology.spanned_gaps())
        increments = None if law is None else read_increments(data, float(law.width))
        return cls(str(data.get("title", "SPFC scene")), packing, walls, topology, system, params,
                   choice(solver, "method", "[solver]", SCENE_METHODS, "auto"), law, increments,
                   joints if elements > 1 else None)

    def check(self) -> None:
        """Name bad stiffnesses and unheld bodies (before an incremental run)."""
        check_params(self.system, self.params)
        check_supports(self.system, self.params)

    def solve(self):
        """Checked static solve of a linear scene (:func:`jaxdem.solve.solve`)."""
        return solve(self.system, self.params, self.method)

    def path(self):
        """The proportional :class:`~jaxdem.solve.incremental.LoadPath` of an incremental scene."""
        return proportional_path(self.params.load, self.params.prescribed, self.increments.steps)

    def run(self, path, state=None, u_start=None, peak_start=0.0, direction=None):
        """Run ``path`` (or a chunk of it) with the scene's law: :func:`~jaxdem.solve.incremental.run_spfc`."""
        return run_spfc(self.system, self.law, path, self.params.eigen, self.params.body_force, state=state,
                        u_start=u_start, peak_start=peak_start, direction=direction, **self.increments.options())


def _load_packing(pk: dict, base: Path) -> Packing:
    sources = [k for k in ("csv", "yade", "lattice", "random") if k in pk]
    if len(sources) != 1:
        raise SceneError(f"[packing] needs exactly one of csv, yade, lattice, random; got {sources}")
    src = sources[0]
    if src == "csv":
        packing = read_csv(base / pk["csv"])
    elif src == "yade":
        packing = read_yade(base / pk["yade"])
    elif src == "lattice":
        lat = pk["lattice"]
        _check_keys(lat, "lattice", "[packing.lattice]")
        packing = triangular_packing(int(lat["nx"]), int(lat["ny"]), number(lat, "radius", "[packing.lattice]", 1.0, True, kind="length"))
    else:
        rnd = pk["random"]
        _check_keys(rnd, "random", "[packing.random]")
        packing = random_packing(
            int(number(rnd, "n", "[packing.random]", positive=True)),
            fraction=number(rnd, "fraction", "[packing.random]", 0.80, True),
            aspect=number(rnd, "aspect", "[packing.random]", 1.0, True),
            dispersity=number(rnd, "dispersity", "[packing.random]", 0.3),
            distribution=str(rnd.get("distribution", "uniform")),
            seed=int(rnd.get("seed", 0)),
        )
    scale = number(pk, "scale", "[packing]", 1.0, positive=True)
    return packing if scale == 1.0 else packing.scaled(scale)


def _make_wall(spec: dict, packing: Packing, n: int) -> Wall:
    where = f"[[walls]] #{n}"
    _check_keys(spec, "walls", where)
    name = str(spec.get("name", spec.get("side", f"wall{n}")))
    if "side" in spec:
        return platen(packing, spec["side"], name)
    if "point" not in spec or "normal" not in spec:
        raise SceneError(f"{where} needs 'side' or both 'point' and 'normal'")
    return Wall(tuple(spec["point"]), tuple(spec["normal"]), name)


def _select_disks(spec: dict, packing: Packing, where: str) -> list[int]:
    if ("ids" in spec) == ("near" in spec):
        raise SceneError(f"{where} needs exactly one of 'ids' or 'near'")
    if "ids" in spec:
        ids = np.asarray(spec["ids"], dtype=int).ravel()
        if ids.size and (ids.min() < 0 or ids.max() >= packing.n):
            raise SceneError(f"{where}: disk ids must lie in [0, {packing.n - 1}]")
        return ids.tolist()
    within = number(spec, "within", where, 0.5, positive=True) * float(np.mean(packing.r))
    xmin, ymin, xmax, ymax = packing.bounds()
    lo, hi = packing.x - packing.r[:, None], packing.x + packing.r[:, None]
    gap = {"bottom": lo[:, 1] - ymin, "top": ymax - hi[:, 1], "left": lo[:, 0] - xmin, "right": xmax - hi[:, 0]}
    if spec["near"] not in gap:
        raise SceneError(f"{where}: 'near' must be one of {sorted(gap)}")
    return np.flatnonzero(gap[spec["near"]] <= within).tolist()


def _apply_bc(spec, bodies, fixed, prescribed, load, dpb, where):
    """Apply the DOF keys that ``spec`` names (others keep their state) and add its loads."""
    apply_dofs(spec, _DOF_NAMES[:dpb], bodies, fixed, prescribed, where)
    if "phi" in spec and dpb == 2:
        raise SceneError(f"{where} prescribes 'phi' but [springs].rotations is false")
    load[bodies, :2] += pair(spec, "force", where)
    if "moment" in spec:
        if dpb == 2:
            raise SceneError(f"{where} applies a moment but [springs].rotations is false")
        load[bodies, 2] += number(spec, "moment", where, kind="moment")
