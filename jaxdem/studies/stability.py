"""The stability matrix of ``jaxdem report``: stiff and extreme cases, each a :class:`Cell`.

Every cell runs one case of :mod:`.cases` (or a deliberately broken input) and ends
in one of five outcomes; the first two pass, the others are defects:

- ``within tolerance``: a finite error at most the cell's stated tolerance;
- ``named error``: a :class:`~jaxdem.errors.JaxdemError` (the input is rejected with a
  message that names the problem);
- ``out of tolerance``, ``silent NaN/inf``, ``crash`` (any other exception).

Studies: the FHEM penalty ``alpha`` from 1e0 to 1e10 in float64 and float32; Poisson's
ratio from -0.9 to 0.4999 (and the rejected -1 and 0.5) for VEM and BEM cells; units
scaled by 1e-9 and 1e9 (lengths and stiffnesses, both models, float32 and float64);
the SPFC solvers in float32; all bonds broken; stiffness contrasts (``k_t / k_n``
from 1e-9 to 1e6, ``k_t = 0``, random ``k_n`` over twelve decades); disconnected,
floating and overlapping bodies; NaN and negative inputs.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from jaxdem.contact.bond import ContactState, bond_params
from jaxdem.errors import JaxdemError
from jaxdem.geometry import Packing, detect_contacts, platen, triangular_packing
from jaxdem.geometry.honeycomb import honeycomb_rectangle
from jaxdem.models.fhem import fhem_params, fhem_system
from jaxdem.models.spfc import spfc_params, spfc_system
from jaxdem.solve import solve
from jaxdem.solve.fhem_static import solve_fhem
from jaxdem.solve.incremental import LoadPath, run_spfc
from jaxdem.studies.cases import affine_block, tension_block

PASS = ("within tolerance", "named error")


@dataclass(frozen=True)
class Cell:
    """One case: ``study``, ``case``, ``dtype``, the stated ``tolerance`` on the measured
    ``value`` (``None`` where the case must be rejected), the ``outcome`` and a ``detail``."""

    study: str
    case: str
    dtype: str
    tolerance: float | None
    value: float | None
    outcome: str
    detail: str = ""

    @property
    def passed(self) -> bool:
        return self.outcome in PASS

    def as_dict(self) -> dict:
        return asdict(self)


def evaluate(study, case, dtype, tolerance, fn) -> Cell:
    """Run ``fn() -> error`` and classify the outcome (module docstring)."""
    try:
        value = float(fn())
    except JaxdemError as err:
        return Cell(study, case, dtype, tolerance, None, "named error", f"{type(err).__name__}: {err}"[:160])
    except Exception as err:  # noqa: BLE001  (a crash is a result of the matrix, not of the report)
        return Cell(study, case, dtype, tolerance, None, "crash", f"{type(err).__name__}: {err}"[:160])
    if not math.isfinite(value):
        return Cell(study, case, dtype, tolerance, value, "silent NaN/inf")
    if tolerance is None or value > tolerance:
        return Cell(study, case, dtype, tolerance, value, "out of tolerance",
                    "the case should have been rejected" if tolerance is None else "")
    return Cell(study, case, dtype, tolerance, value, "within tolerance")


def _fhem_block(element="vem", dtype="float64", **kw):
    def run():
        system, params, errors = tension_block(element, dtype=dtype, **kw)
        return max(abs(e) for e in errors(solve_fhem(system, params).displacement))

    return run


def _spfc_block(n=8, dtype="float64", method="auto", **kw):
    def run():
        system, params, error = affine_block(n, dtype=dtype, **kw)
        return error(solve(system, params, method).displacement)

    return run


def penalty(full: bool) -> list[Cell]:
    """VEM block in tension; tolerance: the interface compliance ``0.6 / alpha`` plus the
    dtype's round-off floor (1e-5, 1e-2)."""
    cells = []
    for dtype, alphas, floor in (("float64", [1e0, 1e2, 1e4, 1e6, 1e8, 1e9, 1e10], 1e-5),
                                 ("float32", [1e0, 1e1, 1e2, 1e3, 1e4], 1e-2)):
        alphas = alphas if full else alphas[::2] + ([alphas[-1]] if len(alphas) % 2 == 0 else [])
        for alpha in alphas:
            cells.append(evaluate("FHEM penalty alpha", f"alpha = {alpha:g}", dtype, 0.6 / alpha + floor,
                                  _fhem_block(dtype=dtype, alpha=alpha)))
    return cells


def poisson(full: bool) -> list[Cell]:
    """Block in tension, errors of ``E'`` and ``nu'``: VEM to 1e-5; the paper's BEM cell
    only to its patch error (tolerance 1: finite and of order one)."""
    nus = [-1.0, -0.9, -0.5, 0.0, 0.25, 0.45, 0.49, 0.499, 0.4999, 0.5]
    if not full:
        nus = [-1.0, -0.9, 0.0, 0.25, 0.499, 0.5]
    cells = []
    for element, tol in (("vem", 1e-5), ("bem", 1.0)):
        for nu in nus:
            rejected = nu <= -1 or nu >= 0.5
            cells.append(evaluate(f"Poisson's ratio ({element.upper()} cells)", f"nu = {nu:g}", "float64",
                                  None if rejected else tol, _fhem_block(element, nu=nu, alpha=1e6)))
    return cells


def units(full: bool) -> list[Cell]:
    """The same problems in scaled units: lengths and stiffnesses by 1e-9 and 1e9; the
    error must stay that of unit scale (SPFC affine block 1e-12 / 1e-4 in float32,
    FHEM VEM block 1e-5)."""
    scales = [(1e-9, 1e9), (1e9, 1e-9), (1e-9, 1e-9), (1e9, 1e9)] if full else [(1e-9, 1e9), (1e9, 1e-9)]
    cells = []
    for length, stiffness in scales:
        case = f"length x {length:g}, stiffness x {stiffness:g}"
        for dtype, tol in (("float64", 1e-12), ("float32", 1e-4)):
            cells.append(evaluate("units scaled (SPFC)", case, dtype, tol,
                                  _spfc_block(dtype=dtype, radius=length, kn=stiffness, kt=0.5 * stiffness)))
        cells.append(evaluate("units scaled (FHEM)", case, "float64", 1e-5,
                              _fhem_block(a=length, E=stiffness, alpha=1e6)))
    return cells


def solvers_float32(full: bool) -> list[Cell]:
    """The SPFC affine block in float32 with each solver that has a float32 backend."""
    cells = [evaluate("SPFC solvers", f"{m}, 20 x 20", "float32", 1e-4, _spfc_block(20, "float32", m))
             for m in ("cholesky", "cg")]
    cells.append(evaluate("SPFC solvers", "direct (KLU), 20 x 20", "float32", 1e-4, _spfc_block(20, "float32", "direct")))
    return cells


def _broken_block(sign: float):
    """The affine block under isotropic strain ``sign * 1e-3`` with every bond broken from
    the start (hard law, one increment): broken contacts still carry compression and
    keep the residual tension stiffness, so the affine field stays exact."""
    def run():

        strain = sign * 1e-3 * np.eye(2)
        system, params, error = affine_block(8, strain=strain)
        law = bond_params(system.n_contacts, kn=1.0, kt=0.5, tensile=1e-4, cohesion=1e-4, tan_phi=0.5)
        state = ContactState(jnp.full(system.n_contacts, 2.0), jnp.zeros(system.n_contacts))
        path = LoadPath(jnp.zeros((1,) + params.load.shape), params.prescribed[None])
        result = run_spfc(system, law, path, state=state, solver="secant")
        if not bool(np.asarray(result.converged).all()):
            return np.inf
        return error(np.asarray(result.U)[-1])

    return run


def broken_bonds(full: bool) -> list[Cell]:
    """Stability cells of a block whose every bond is broken: pressed (the contacts close
    and carry it) and pulled (held only by the residual stiffness)."""
    return [evaluate("all bonds broken", "isotropic compression (contacts closed)", "float64", 1e-8,
                     _broken_block(-1.0)),
            evaluate("all bonds broken", "isotropic expansion (held by the residual stiffness)", "float64", 1e-6,
                     _broken_block(1.0))]


def _stiffness(kt_ratio=None, contrast=None):
    def run():

        system, params, error = affine_block(8)
        if kt_ratio is not None:
            params = eqx.tree_at(lambda p: p.kt, params, params.kn * kt_ratio)
            return error(solve(system, params).displacement)
        kn = 10.0 ** np.random.default_rng(1).uniform(-contrast / 2, contrast / 2, system.n_contacts)
        params = eqx.tree_at(lambda p: (p.kn, p.kt), params, (kn, 0.5 * kn))
        return float(solve(system, params).residual)

    return run


def stiffness(full: bool) -> list[Cell]:
    """Affine block: any ``k_t / k_n`` keeps the affine field exact (1e-9 on it, looser
    at extreme ratios where the conditioning grows); ``k_t = 0`` leaves the disk
    rotations free (must be rejected); random ``k_n`` over 12 decades: the residual of
    equilibrium must stay below the solver's check (1e-8)."""
    ratios = [1e-9, 1e-3, 1e3, 1e6] if full else [1e-9, 1e6]
    cells = [evaluate("stiffness contrast", f"k_t / k_n = {r:g}", "float64", 1e-9 * max(1.0, r, 1 / r) ** 0.5,
                      _stiffness(kt_ratio=r)) for r in ratios]
    cells.append(evaluate("stiffness contrast", "k_t = 0 (free rotations)", "float64", None, _stiffness(kt_ratio=0.0)))
    cells.append(evaluate("stiffness contrast", "random k_n over 12 decades (residual)", "float64", 1e-8,
                          _stiffness(contrast=12.0)))
    return cells


def _bad_spfc(kind: str):
    def run():

        packing = triangular_packing(4, 3, 1.0)
        if kind in ("two bodies, one held", "floating disk", "overlap"):
            x, r = packing.x, packing.r
            extra = {"two bodies, one held": (x + [20.0, 20.0], r), "floating disk": (np.array([[50.0, 50.0]]), r[:1]),
                     "overlap": (np.array([x[0] + [0.5, 0.0]]), r[:1])}[kind]
            packing = Packing(np.concatenate([x, extra[0]]), np.concatenate([r, extra[1]]))
        walls = [platen(packing, "bottom")]
        topo = detect_contacts(packing, walls)
        system = spfc_system(topo)
        params = spfc_params(system, 1.0, 0.5)
        if kind == "NaN stiffness":
            params = eqx.tree_at(lambda p: p.kn, params, params.kn.at[0].set(np.nan))
        if kind == "negative stiffness":
            params = eqx.tree_at(lambda p: p.kt, params, params.kt.at[1].set(-1.0))
        if kind == "NaN load":
            params = eqx.tree_at(lambda p: p.load, params, params.load.at[2, 0].set(np.nan))
        return float(np.abs(np.asarray(solve(system, params).displacement)).max())

    return run


def _bad_fhem(kind: str):
    def run():
        mesh = honeycomb_rectangle(3, 3, 1.0)
        fixed = np.zeros((mesh.edge_cell.size, 2), bool)
        fixed[mesh.external[mesh.face == "bottom"][0]] = True  # one node: the block can rotate about it
        if kind == "kt_ratio = 0 (sliding mechanism)":
            fixed[mesh.external[mesh.face == "bottom"]] = True
        system = fhem_system(mesh, "vem", fixed=fixed)
        load = np.zeros((system.n_nodes, 2))
        load[mesh.external[mesh.face == "top"], 0] = 1e-3
        params = fhem_params(system, 1.0, 0.25, kt_ratio=0.0 if "kt_ratio" in kind else 1.0, load=load)
        return float(np.abs(np.asarray(solve_fhem(system, params).displacement)).max())

    return run


def bad_bodies(full: bool) -> list[Cell]:
    """Inputs that must be rejected with a named error."""
    cells = [evaluate("disconnected and bad bodies", f"SPFC: {k}", "float64", None, _bad_spfc(k))
             for k in ("two bodies, one held", "floating disk", "overlap", "NaN stiffness", "negative stiffness",
                       "NaN load")]
    cells += [evaluate("disconnected and bad bodies", f"FHEM: {k}", "float64", None, _bad_fhem(k))
              for k in ("held at one node", "kt_ratio = 0 (sliding mechanism)")]
    return cells


STUDIES = (penalty, poisson, units, solvers_float32, broken_bonds, stiffness, bad_bodies)


def stability_matrix(full: bool = False, progress: bool = False) -> list[Cell]:
    """Every cell of every study (small by default; ``full`` adds intermediate values)."""
    from tqdm.auto import tqdm

    cells = []
    for study in tqdm(STUDIES, desc="stability", disable=not progress):
        cells += study(full)
    return cells
