"""SPFC scenes: one TOML file describing packing, springs, supports and loads.

A scene decides what is compiled: without ``[gravity]`` no body-force term is
traced, without ``[eigenforces]`` no eigenforce term, with ``rotations = false``
the system has 2 DOF per body. The schema (all lengths, forces and stiffnesses in
the user's consistent units) is documented in the README; in short::

    [packing]      csv = "file.csv" | yade = "file.txt" | lattice = {nx, ny, radius}
                   | random = {n, fraction, dispersity, distribution, aspect, seed}
                   contact_tol, overlap_tol, scale, remove_floating, min_contacts
    [springs]      kn, kt, wall_kn, wall_kt, rotations
    [gravity]      density, g = [gx, gy], thickness
    [eigenforces]  lambda_n, lambda_t
    [solver]       method = "auto" | "direct" | "cg"
    [[walls]]      name, side | (point, normal), ux, uy, phi, force, moment
    [[disks]]      ids | near = side (within = radii), ux, uy, phi, force, moment

A DOF given a number is prescribed to that value; ``"free"`` frees it. DOFs that
no entry names stay as they start: disks free, walls prescribed to 0. Disk ids
refer to the packing as loaded (after ``remove_floating``, if asked for).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import SceneError
from .geometry import (
    ContactTopology, Packing, Wall, detect_contacts, platen, random_packing, read_csv, read_yade,
    remove_floating, triangular_packing,
)
from .models.spfc import SPFCParams, SPFCSystem, spfc_params, spfc_system

_KEYS = {
    "": {"title", "packing", "springs", "gravity", "eigenforces", "solver", "walls", "disks"},
    "packing": {"csv", "yade", "lattice", "random", "contact_tol", "overlap_tol", "scale",
                "remove_floating", "min_contacts"},
    "lattice": {"nx", "ny", "radius"},
    "random": {"n", "fraction", "dispersity", "distribution", "aspect", "seed"},
    "springs": {"kn", "kt", "wall_kn", "wall_kt", "rotations"},
    "gravity": {"density", "g", "thickness"},
    "eigenforces": {"lambda_n", "lambda_t"},
    "solver": {"method"},
    "walls": {"name", "side", "point", "normal", "ux", "uy", "phi", "force", "moment"},
    "disks": {"ids", "near", "within", "ux", "uy", "phi", "force", "moment"},
}
_DOF_NAMES = ("ux", "uy", "phi")


def _check_keys(table: dict, kind: str, where: str) -> None:
    unknown = set(table) - _KEYS[kind]
    if unknown:
        raise SceneError(f"unknown key(s) {sorted(unknown)} in {where}; allowed: {sorted(_KEYS[kind])}")


def _number(table, key, where, default=None, positive=False):
    value = table.get(key, default)
    if value is None:
        raise SceneError(f"{where} needs '{key}'")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(f"{where}.{key} must be a number, got {value!r}")
    if positive and not value > 0:
        raise SceneError(f"{where}.{key} must be positive, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Scene:
    """A loaded SPFC scene: packing, walls, topology, compiled-ready system and parameters."""

    title: str
    packing: Packing
    walls: tuple[Wall, ...]
    topology: ContactTopology
    system: SPFCSystem
    params: SPFCParams
    method: str = "auto"

    @classmethod
    def from_toml(cls, path: str | Path) -> "Scene":
        """Read and validate a scene file (relative data paths are taken from its folder)."""
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except (OSError, tomllib.TOMLDecodeError) as err:
            raise SceneError(f"cannot read scene {path}: {err}") from None
        return cls.from_dict(data, base=path.parent)

    @classmethod
    def from_dict(cls, data: dict, base: Path = Path(".")) -> "Scene":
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
        rotations = bool(sp.get("rotations", True))
        dpb = 3 if rotations else 2

        wall_specs = data.get("walls", [])
        walls = tuple(_make_wall(w, packing, n) for n, w in enumerate(wall_specs))
        contact_tol = _number(pk, "contact_tol", "[packing]", 1e-6)
        overlap_tol = _number(pk, "overlap_tol", "[packing]", 1e-6)
        if pk.get("remove_floating", False):
            packing = remove_floating(packing, contact_tol, int(pk.get("min_contacts", 2)), walls)
        topology = detect_contacts(packing, walls, contact_tol=contact_tol, overlap_tol=overlap_tol)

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

        kn = _number(sp, "kn", "[springs]")
        kt = _number(sp, "kt", "[springs]")
        wall = topology.is_wall_contact
        kn_c = np.where(wall, _number(sp, "wall_kn", "[springs]", kn), kn)
        kt_c = np.where(wall, _number(sp, "wall_kt", "[springs]", kt), kt)

        body_force = None
        if "gravity" in data:
            g = data["gravity"]
            _check_keys(g, "gravity", "[gravity]")
            vec = np.asarray(g.get("g", [0.0, -9.81]), dtype=float)
            if vec.shape != (2,):
                raise SceneError("[gravity].g must be a pair [gx, gy]")
            body_force = _number(g, "density", "[gravity]", positive=True) * _number(
                g, "thickness", "[gravity]", 1.0, positive=True) * vec
        eigen = None
        if "eigenforces" in data:
            e = data["eigenforces"]
            _check_keys(e, "eigenforces", "[eigenforces]")
            eigen = np.array([_number(e, "lambda_n", "[eigenforces]", 0.0), _number(e, "lambda_t", "[eigenforces]", 0.0)])
        params = spfc_params(system, kn_c, kt_c, load=load, prescribed=prescribed, eigen=eigen,
                             body_force=body_force)
        solver = data.get("solver", {})
        _check_keys(solver, "solver", "[solver]")
        return cls(str(data.get("title", "SPFC scene")), packing, walls, topology, system, params,
                   str(solver.get("method", "auto")))

    def solve(self):
        """Checked static solve (:func:`jaxdem.solve.solve`)."""
        from .solve import solve

        return solve(self.system, self.params, self.method)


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
        packing = triangular_packing(int(lat["nx"]), int(lat["ny"]), _number(lat, "radius", "[packing.lattice]", 1.0, True))
    else:
        rnd = pk["random"]
        _check_keys(rnd, "random", "[packing.random]")
        packing = random_packing(
            int(_number(rnd, "n", "[packing.random]", positive=True)),
            fraction=_number(rnd, "fraction", "[packing.random]", 0.80, True),
            aspect=_number(rnd, "aspect", "[packing.random]", 1.0, True),
            dispersity=_number(rnd, "dispersity", "[packing.random]", 0.3),
            distribution=str(rnd.get("distribution", "uniform")),
            seed=int(rnd.get("seed", 0)),
        )
    scale = _number(pk, "scale", "[packing]", 1.0, positive=True)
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
    within = _number(spec, "within", where, 0.5, positive=True) * float(np.mean(packing.r))
    xmin, ymin, xmax, ymax = packing.bounds()
    lo, hi = packing.x - packing.r[:, None], packing.x + packing.r[:, None]
    gap = {"bottom": lo[:, 1] - ymin, "top": ymax - hi[:, 1], "left": lo[:, 0] - xmin, "right": xmax - hi[:, 0]}
    if spec["near"] not in gap:
        raise SceneError(f"{where}: 'near' must be one of {sorted(gap)}")
    return np.flatnonzero(gap[spec["near"]] <= within).tolist()


def _apply_bc(spec, bodies, fixed, prescribed, load, dpb, where):
    """Apply the DOF keys that ``spec`` names (others keep their state) and add its loads."""
    for k, name in enumerate(_DOF_NAMES[:dpb]):
        if name not in spec:
            continue
        value = spec[name]
        if value == "free":
            fixed[bodies, k] = False
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(f"{where}.{name} must be a number or \"free\", got {value!r}")
        fixed[bodies, k] = True
        prescribed[bodies, k] = float(value)
    if "phi" in spec and dpb == 2:
        raise SceneError(f"{where} prescribes 'phi' but [springs].rotations is false")
    force = np.asarray(spec.get("force", [0.0, 0.0]), dtype=float)
    if force.shape != (2,):
        raise SceneError(f"{where}.force must be a pair [Fx, Fy]")
    load[bodies, :2] += force
    if "moment" in spec:
        if dpb == 2:
            raise SceneError(f"{where} applies a moment but [springs].rotations is false")
        load[bodies, 2] += _number(spec, "moment", where)
