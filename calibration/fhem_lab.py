"""Virtual UCS and Brazilian tests of the free hexagon element method (paper section 2).

The FHEM's cells are elastic with the lab's own E and nu; its strength lives in the
interface law of eq. 8 and the cones K (tension cut-off ``T``, Mohr-Coulomb cohesion
``c`` and ``tan phi``, brittle or perfectly plastic in shear), on penalty springs of
stiffness ``alpha E / a``. Two tests, as the lab runs them:

- :func:`fhem_uniaxial`: a rectangle ``cells`` cells wide, twice as high, between
  rigid platens on its end faces (their nodes prescribed), the top one pushed down;
- :func:`fhem_brazilian`: a disc ``cells`` cells across, flattened where its surface
  makes the angle ``flat`` with the loading axis, the flats on the platens;
  ``BTS = 2 P / (pi D)``.

The platens are glued (both DOFs prescribed) or sliding (frictionless: the axial DOF
only). Both tests cut the specimen from a honeycomb turned by ``orientation``
(radians) against the loading axis: the hexagons' interfaces lie at three fixed angles, so the strengths
depend on it (the FHEM material is anisotropic in strength, not in elasticity). With
``mesh="voronoi"`` the cells are random convex polygons of the hexagons' mean area
instead (:func:`jaxdem.geometry.voronoi.voronoi_mesh`, one mesh per ``seed``): interfaces
at every angle, a material isotropic on average, whose strengths are samples over seeds.
:func:`fhem_strength` runs one test with the paper's secant iteration (hard law) on a
coarse path, then on a fine path around the peak; with ``confinement`` the rectangle's
sides are pressed (a biaxial test, for the envelope). Peaks scale exactly with ``(T, c)``
at a fixed ``c / T`` (elasticity is linear and the law homogeneous of degree one in
jumps and strengths, with paths given in multiples of ``T / E``), so
:func:`fit_fhem_strengths` finds ``c / T`` (or :func:`fit_fhem_friction` ``tan phi``)
from the lab's UCS/BTS by regula falsi and ``T`` from its BTS, on the mean strengths over
several orientations or meshes: E and nu are the lab's by construction.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from jaxdem.contact import bond_params
from jaxdem.errors import InvalidParameterError
from jaxdem.geometry.honeycomb import honeycomb_mesh
from jaxdem.geometry.voronoi import voronoi_mesh
from jaxdem.models.fhem import fhem_params, fhem_system, traction_loads
from jaxdem.solve.incremental import LoadPath, run_fhem

from .virtual_lab import PLATENS

PAST_PEAK = 0.2  # a run stops once its load has fallen this fraction below its peak
ARC_SIDES = 72  # polygon sides of a full circle (the disc's outline)
MESHES = ("honeycomb", "voronoi")


@dataclass(frozen=True)
class FHEMTest:
    """A specimen between rigid platens: its ``mesh`` and ``system``, the nodes of the bottom
    and top platens (the top one moves along ``-y``), its ``height`` and
    ``stress_per_load`` (the strength per platen force); ``sides``: the external edges of
    its left and right faces, where a confinement presses (the rectangle's; empty for the
    disc)."""

    mesh: object
    system: object
    bottom: np.ndarray
    top: np.ndarray
    height: float
    stress_per_load: float
    sides: tuple = ()


def _turn(points, angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.asarray(points) @ np.array([[c, s], [-s, c]])


def _platens(outline, orientation, a, bottom_side, top_side, stress_per_load, height, element, plane,
             platens="glued", mesh="honeycomb", seed=0, lateral=()):
    """The specimen ``outline`` (loading axis ``-y``) cut from a honeycomb turned by
    ``orientation``: the outline is meshed turned by ``-orientation`` and the mesh turned
    back. ``platens``: ``"glued"`` (both DOFs of the end faces prescribed) or ``"sliding"``
    (only the axial ones, and one bottom node held sideways: frictionless platens, so a
    split disc's halves can part). ``mesh``: ``"honeycomb"`` or ``"voronoi"`` (random
    cells from ``seed``, module docstring). ``lateral``: the outline's left and right
    sides (:attr:`FHEMTest.sides`)."""
    if mesh not in MESHES:
        raise InvalidParameterError(f"mesh must be one of {MESHES}, got {mesh!r}")
    if platens not in PLATENS:
        raise InvalidParameterError(f"platens must be one of {PLATENS}, got {platens!r}")
    names = [f"side{k}" for k in range(len(outline))]
    turned = _turn(outline, -orientation)
    cover = honeycomb_mesh(turned, a, face_names=names) if mesh == "honeycomb" else voronoi_mesh(
        turned, a, seed=seed, face_names=names)
    mesh = cover.turned(orientation)
    ext = mesh.external
    bottom, top = ext[mesh.face == names[bottom_side]], ext[mesh.face == names[top_side]]
    if not (bottom.size and top.size):
        raise InvalidParameterError("the specimen is too small for its platens: use more cells")
    fixed = np.zeros((mesh.edge_cell.size, 2), dtype=bool)
    fixed[bottom, 1] = fixed[top, 1] = True
    if platens == "glued":
        fixed[bottom, 0] = fixed[top, 0] = True
    else:
        fixed[bottom[np.argmin(np.abs(mesh.edge_mid[bottom, 0]))], 0] = True
    system = fhem_system(mesh, element, plane=plane, fixed=fixed)
    sides = tuple(ext[mesh.face == names[k]] for k in lateral)
    return FHEMTest(mesh, system, bottom, top, height, stress_per_load, sides)


def fhem_uniaxial(cells: int, orientation: float = 0.0, a: float = 1.0, element: str = "trefftz",
                  plane: str = "stress", platens: str = "glued", mesh: str = "honeycomb", seed: int = 0) -> FHEMTest:
    """The UCS rectangle, ``cells`` hexagons (``sqrt(3) a`` each) wide and twice as high
    (``platens``, ``mesh``, ``seed``: :func:`_platens`)."""
    w = np.sqrt(3.0) * a * cells
    outline = np.array([[-w / 2, -w], [w / 2, -w], [w / 2, w], [-w / 2, w]])
    return _platens(outline, orientation, a, 0, 2, 1.0 / w, 2.0 * w, element, plane, platens, mesh, seed, (3, 1))


def fhem_brazilian(cells: int, orientation: float = 0.0, flat: float = 0.35, a: float = 1.0,
                   element: str = "trefftz", plane: str = "stress", platens: str = "glued", mesh: str = "honeycomb",
                   seed: int = 0) -> FHEMTest:
    """The Brazilian disc, ``cells`` hexagons (``sqrt(3) a`` each) across, flattened at
    ``|y| = R cos(flat)`` (the specimens' ``flat`` of :func:`jaxdem.geometry.disc_specimen`;
    ``platens``, ``mesh``, ``seed``: :func:`_platens`)."""
    R = 0.5 * np.sqrt(3.0) * a * cells
    k = max(2, int(np.ceil((np.pi - 2.0 * flat) / (2.0 * np.pi / ARC_SIDES))))
    right = np.linspace(-np.pi / 2 + flat, np.pi / 2 - flat, k + 1)
    arc = np.concatenate([right, right + np.pi])
    outline = R * np.stack([np.cos(arc), np.sin(arc)], axis=1)
    # sides: 0..k-1 the right arc, k the top flat, k+1..2k the left arc, 2k+1 the bottom flat
    return _platens(outline, orientation, a, 2 * k + 1, k, 2.0 / (np.pi * 2.0 * R), 2.0 * R * np.cos(flat),
                    element, plane, platens, mesh, seed)


def interface_law(test: FHEMTest, E, tensile, cohesion, tan_phi, shear_breaks=False, alpha=1e3):
    """The interfaces' law: penalty ``alpha E / a`` (normal and tangential), tension
    cut-off ``tensile``, Mohr-Coulomb ``cohesion`` and ``tan_phi`` (residual friction
    alike), brittle in shear with ``shear_breaks`` (else perfectly plastic)."""
    kn = alpha * E / test.system.a
    return bond_params(test.system.spring_dofs.shape[0], kn=kn, kt=kn, tensile=tensile, cohesion=cohesion,
                       tan_phi=tan_phi, shear_breaks=shear_breaks)


CONFINE_STEPS = 10  # increments that bring a confinement up before the platen moves


def _run(test, params, law, strains, confinement=0.0):
    """``(load, intact)`` per platen increment of the secant run (hard law) along
    ``strains``; a ``confinement`` is first raised over :data:`CONFINE_STEPS` increments with
    the platens held (all at once, the glued corners' shear can make the first secant
    iteration cycle), then kept."""
    ramp = np.linspace(0.0, 1.0, CONFINE_STEPS + 1)[1:] if confinement else np.zeros(0)
    strains = np.concatenate([np.zeros(ramp.size), np.asarray(strains)])
    presc = np.zeros((len(strains), test.system.n_nodes, 2))
    presc[:, test.top, 1] = -strains[:, None] * test.height
    load = np.zeros(presc.shape)
    if confinement:  # the sides pressed inward
        left, right = test.sides
        sides = (traction_loads(test.system, left, (confinement, 0.0))
                 + traction_loads(test.system, right, (-confinement, 0.0)))
        load[:] = np.concatenate([ramp, np.ones(len(strains) - ramp.size)])[:, None, None] * sides
    path = LoadPath(jnp.asarray(load), jnp.asarray(presc))
    result = run_fhem(test.system, params, law, path, solver="secant", stop_after_drop=PAST_PEAK)
    reaction = -np.asarray(result.reaction)[ramp.size:, test.top, 1].sum(axis=1)  # the reaction follows the motion
    return np.where(np.asarray(result.converged)[ramp.size:], reaction, -np.inf), np.asarray(result.intact)[ramp.size:]


def fhem_strength(test: FHEMTest, E, nu, tensile, cohesion, tan_phi, shear_breaks=False, alpha=1e3,
                  steps: int = 40, resolution: float = 0.01, confinement: float = 0.0):
    """``(strength, modulus, broken)`` of ``test``: the peak platen stress (UCS, or BTS for a
    disc) on a path resolved to ``resolution`` of its peak strain, the secant modulus
    ``stress / (platen travel / height)`` of the fine path's first increment (to 70 % of
    the peak strain), and the share of the interface springs broken at the peak. The
    coarse path runs ``steps`` increments to 10, then 100, then 1 000 strains ``T / E``,
    until the peak lies inside it. The peak is the largest load of a converged increment
    on either path: where the secant iteration stops converging (a brittle loss of
    equilibrium, or a large first fine increment from zero: measured on random cells at
    tan phi = 2.5) the coarse path's equilibrium states still count. ``confinement``
    (a stress, compression positive) presses the rectangle's sides from the first increment
    on: the strength is then the peak axial stress under that confinement (a biaxial test;
    the modulus then includes the confinement's platen reaction)."""
    if confinement and len(test.sides) != 2:
        raise InvalidParameterError("a confinement needs a specimen with left and right faces (fhem_uniaxial)")
    params = fhem_params(test.system, E, nu, alpha)
    law = interface_law(test, E, tensile, cohesion, tan_phi, shear_breaks, alpha)
    for upto in (10.0, 100.0, 1000.0):
        strains = np.linspace(0.0, upto * tensile / E, steps + 1)
        coarse = _run(test, params, law, strains, confinement)
        at = int(np.argmax(coarse[0]))
        if at < steps:
            break
    else:
        raise InvalidParameterError(f"no peak within {upto:g} tensile strains: the interfaces barely fail")
    fine = np.concatenate([[0.0], np.linspace(0.7, 1.3, int(round(0.6 / resolution)) + 1) * strains[max(at, 1)]])
    load, intact = _run(test, params, law, fine, confinement)
    modulus = test.stress_per_load * (load[1] / fine[1] if np.isfinite(load[1]) else coarse[0][1] / strains[1])
    if coarse[0].max() > load.max():
        load, intact = coarse
    k = int(np.argmax(load))
    if k == 0 or not np.isfinite(load[k]):
        raise InvalidParameterError(
            "the secant iteration converged in no platen increment beyond zero: too few cells (a Voronoi disc of "
            "4 cells across, measured), or, under a confinement, cracks at the glued corners that leave a "
            "load-controlled side cell without support; use more cells or platens='sliding'")
    broken = float(np.mean(intact[k] < 0.5))
    return test.stress_per_load * load[k], modulus, broken


def mean_strength(tests, E, nu, tensile, cohesion, tan_phi, shear_breaks=False, alpha=1e3) -> float:
    """The mean strength over ``tests`` (e.g. one specimen cut at several orientations)."""
    return float(np.mean([fhem_strength(t, E, nu, tensile, cohesion, tan_phi, shear_breaks, alpha)[0]
                          for t in tests]))


def _check_lab(E, ucs, bts):
    for name, v in (("UCS", ucs), ("BTS", bts), ("E", E)):
        if not (np.isfinite(v) and v > 0):
            raise InvalidParameterError(f"lab {name} must be positive and finite, got {v}")


def mean_ratio(uniaxial, brazilian, E, nu, bts, c_over_t, tan_phi, shear_breaks, alpha):
    """``(UCS / BTS, BTS / T)`` of the mean strengths at ``T`` = the lab's BTS (jumps of the
    lab's order, far above the solvers' round-off floors)."""
    u = mean_strength(uniaxial, E, nu, bts, c_over_t * bts, tan_phi, shear_breaks, alpha)
    b = mean_strength(brazilian, E, nu, bts, c_over_t * bts, tan_phi, shear_breaks, alpha)
    return u / b, b / bts


def _ratio_root(ratio, bracket, target, tol, max_iter, name, log=None):
    """``(x, UCS / BTS, BTS / T, evaluations)``: regula falsi (Illinois) in ``log x`` on
    ``log(UCS / BTS)``, which ``ratio(x) -> (UCS / BTS, BTS / T)`` makes rise with ``x``
    inside ``bracket``, until the ratio is within ``tol`` of ``target``; ``log(x, ratio)``
    is called after each evaluation (progress of long fits)."""
    def evaluate(x):
        out = ratio(x)
        if log is not None:
            log(x, out[0])
        return out

    lo, hi = np.log(bracket[0]), np.log(bracket[1])
    (r_lo, _), (r_hi, _) = evaluate(np.exp(lo)), evaluate(np.exp(hi))
    if not r_lo <= target <= r_hi:
        raise InvalidParameterError(f"UCS/BTS = {target:.3g} lies outside {r_lo:.3g}..{r_hi:.3g}, what {name} in "
                                    f"{bracket} reaches")
    f_lo, f_hi, side = np.log(r_lo / target), np.log(r_hi / target), 0
    for step in range(max_iter):
        mid = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        r, b = evaluate(np.exp(mid))
        f = np.log(r / target)
        if abs(r / target - 1.0) <= tol:
            return np.exp(mid), r, b, step + 3  # the bracket's two ends and step + 1 inside
        if f < 0:
            lo, f_lo = mid, f
            f_hi, side = (0.5 * f_hi if side == -1 else f_hi), -1
        else:
            hi, f_hi = mid, f
            f_lo, side = (0.5 * f_lo if side == 1 else f_lo), 1
    raise InvalidParameterError(f"UCS/BTS {r:.4g} after {max_iter} steps, not within {tol:g} of {target:.4g}")


def fit_fhem_strengths(uniaxial, brazilian, E, nu, ucs, bts, tan_phi, shear_breaks=False, alpha=1e3,
                       bracket=(0.3, 30.0), tol=1e-2, max_iter=20, log=None):
    """``(tensile, cohesion, ratio reached, evaluations)`` of the interfaces that give the
    lab's ``ucs`` and ``bts`` as the mean strengths of the ``uniaxial`` and ``brazilian``
    tests (sequences of :class:`FHEMTest`, e.g. several orientations): ``c / T`` by
    regula falsi in ``log(c / T)`` on ``log(UCS / BTS)`` (which rises with it) within
    ``bracket`` until the ratio is within ``tol`` (default 1 %: the peaks are resolved to
    1 % of their strain, so the ratio moves in steps of that order), then ``T`` by the
    exact scaling of the peaks. Raises :class:`InvalidParameterError` if the lab's ratio
    lies outside what the bracket reaches, or is not met in ``max_iter`` steps.
    ``log(c_over_t, ratio)``: called after each evaluation."""
    _check_lab(E, ucs, bts)

    def ratio(c_over_t):
        return mean_ratio(uniaxial, brazilian, E, nu, bts, c_over_t, tan_phi, shear_breaks, alpha)

    c_over_t, r, b, evaluations = _ratio_root(ratio, bracket, ucs / bts, tol, max_iter,
                                              f"c/T (at tan(phi) = {tan_phi})", log)
    tensile = bts / b  # b: the mean BTS per unit T at this c / T
    return tensile, c_over_t * tensile, r, evaluations


def fit_fhem_friction(uniaxial, brazilian, E, nu, ucs, bts, c_over_t, shear_breaks=False, alpha=1e3,
                      bracket=(0.5, 5.0), tol=1e-2, max_iter=20, log=None):
    """``(tensile, cohesion, tan_phi, ratio reached, evaluations)``: as
    :func:`fit_fhem_strengths`, but ``tan phi`` is found (regula falsi in ``log tan phi``
    within ``bracket``) at a fixed ``c_over_t``. Where ``c / tan phi < T`` the Mohr-Coulomb
    line caps the interfaces' tension below the cut-off, both strengths scale with ``c``
    and UCS/BTS rises with the friction alone (measured on Voronoi cells, 8 meshes: 6.3,
    13.3 and 16.5 at tan phi = 1, 2, 2.5, c/T = 1; README). ``log(tan_phi, ratio)``: called after
    each evaluation."""
    _check_lab(E, ucs, bts)

    def ratio(tan_phi):
        return mean_ratio(uniaxial, brazilian, E, nu, bts, c_over_t, tan_phi, shear_breaks, alpha)

    tan_phi, r, b, evaluations = _ratio_root(ratio, bracket, ucs / bts, tol, max_iter, f"tan(phi) (at c/T = {c_over_t})",
                                             log)
    tensile = bts / b
    return tensile, c_over_t * tensile, tan_phi, r, evaluations
