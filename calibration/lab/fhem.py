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
sides are pressed (a biaxial test, for the envelope). :func:`saw_tooth_strength` reads
the peak of interfaces with a fracture energy (:class:`InterfaceLaw`) on the saw-tooth path
(:mod:`jaxdem.solve.sawtooth`), where the strength no longer depends on the cell size
through the energy a crack dissipates. :mod:`calibration.jobs.fhem_fit`
fits the interface strengths to a lab's UCS and BTS on these tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from calibration.lab.virtual_lab import PLATENS
from jaxdem.contact import bond_params
from jaxdem.contact.softening import SAW_TEETH
from jaxdem.errors import InvalidParameterError
from jaxdem.geometry.honeycomb import honeycomb_mesh
from jaxdem.geometry.voronoi import voronoi_mesh
from jaxdem.models.fhem import fhem_params, fhem_system, traction_loads
from jaxdem.solve.incremental import PAST_PEAK, LoadPath, run_fhem
from jaxdem.solve.sawtooth import fhem_saw_tooth

ARC_SIDES = 72  # polygon sides of a full circle (the disc's outline)
MESHES = ("honeycomb", "voronoi")
ALPHA = 1e3  # the interfaces' penalty factor: stiffness alpha E / a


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


@dataclass(frozen=True)
class InterfaceLaw:
    """The FHEM interfaces' softening law: tension cut-off ``tensile`` and Mohr-Coulomb
    ``cohesion`` (Pa), ``tan_phi`` (on the bond and, residual, on cracked interfaces),
    mode I ``fracture_energy`` (J/m^2; ``None``: brittle, eq. 8)."""

    tensile: float
    cohesion: float
    tan_phi: float
    fracture_energy: float | None

    def params(self, n_interfaces, E, a, alpha=ALPHA):
        """The :class:`~jaxdem.contact.bond.BondParams` on a penalty ``alpha E / a``."""
        k = alpha * E / a
        return bond_params(n_interfaces, kn=k, kt=k, tensile=self.tensile, cohesion=self.cohesion,
                           tan_phi=self.tan_phi, shear_breaks=False, fracture_energy=self.fracture_energy)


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


def interface_law(test: FHEMTest, E, tensile, cohesion, tan_phi, shear_breaks=False, alpha=ALPHA):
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


def fhem_strength(test: FHEMTest, E, nu, tensile, cohesion, tan_phi, shear_breaks=False, alpha=ALPHA,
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


def saw_tooth_strength(test: FHEMTest, E, nu, law: InterfaceLaw, alpha: float = ALPHA, teeth: int = SAW_TEETH,
                       pull: bool = False):
    """``(strength, first_crack, record)`` of ``test`` with the softening interfaces of
    ``law`` (:class:`InterfaceLaw`, penalty ``alpha E / a``; ``fracture_energy=None``: the
    brittle law of eq. 8, one tooth): the peak platen stress (UCS, or BTS for a disc) and the
    stress at the first event, from the saw-tooth path run until the load has fallen 30 %
    below its peak, and its :class:`~jaxdem.solve.sawtooth.SawToothRecord`. With ``pull`` the
    top platen moves up instead (the direct tension test of a rectangle between glued
    platens; the strength is then the direct tensile strength). Confinement is not offered:
    the saw-tooth path is proportional loading."""
    prescribed = np.zeros((test.system.n_nodes, 2))
    sign = 1.0 if pull else -1.0
    prescribed[test.top, 1] = sign * 1e-3 * test.height
    weights = np.zeros_like(prescribed)
    weights[test.top, 1] = sign
    record = fhem_saw_tooth(test.system, fhem_params(test.system, E, nu, alpha),
                            law.params(test.system.spring_dofs.shape[0], E, test.system.a, alpha), prescribed, weights,
                            teeth=teeth)
    return test.stress_per_load * record.peak_load, test.stress_per_load * float(record.load[0]), record


def mean_strength(tests, E, nu, tensile, cohesion, tan_phi, shear_breaks=False, alpha=ALPHA) -> float:
    """The mean strength over ``tests`` (e.g. one specimen cut at several orientations)."""
    return float(np.mean([fhem_strength(t, E, nu, tensile, cohesion, tan_phi, shear_breaks, alpha)[0]
                          for t in tests]))

