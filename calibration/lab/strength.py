"""Brittle bonded specimens between glued platens, solved exactly by sequentially linear analysis.

A :class:`BrittleSpecimen` is a specimen between glued platens (the set-up of
:mod:`calibration.lab.virtual_lab`) solved by the sequentially linear analysis of
:mod:`jaxdem.solve.sequential`: the strength of the hard brittle bond law exactly, one
linear solve per break, no increment size to choose and one compilation for every
strength field. Its measures of one test:

- ``peak_load`` ``P`` (per unit thickness) and ``strength``: the BTS ``2 P / (pi D)``, the
  UCS or the tensile strength ``P / w``;
- ``first_crack``: the same at the first broken bond (the weakest-link strength);
- ``peak_step``: breaks up to the peak (``steps - 1`` means the run stopped before it:
  raise ``steps``);
- ``bracketed``: whether the load fell :data:`~jaxdem.solve.incremental.PAST_PEAK` below
  the peak within the ``steps`` breaks (otherwise ``strength`` is a lower bound: raise
  ``steps``);
- crack summary at the peak: ``broken`` bonds, ``tensile_fraction`` of them broken in
  tension, ``crack_spread`` their rms distance from the loading axis over the specimen's
  half width (a central splitting crack has a small spread).

:func:`specimen_ensemble` pads the specimens of many packings to one shape (fixed ghost
disks and masked contact slots, ``geometry.padded_with_ghosts``) and stacks them;
:class:`StrengthEnsemble` evaluates the ensemble-mean strengths and their gradient in one
compiled program. The Monte Carlo studies over random bond strengths are in
:mod:`calibration.studies.strength_mc`.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float

import jaxdem as jd
from calibration.lab.virtual_lab import (
    disks_of,
    ensemble_padding,
    platen_motion,
    platen_system,
    specimen_diameter,
    specimen_span,
)
from jaxdem.contact.bond import bond_params
from jaxdem.geometry.flat_joints import widen
from jaxdem.geometry.lattice import triangular_periodic_cell
from jaxdem.solve.brittle_peak import CASCADE_DROP, GO_ON, StateRule, brittle_strength
from jaxdem.solve.incremental import PAST_PEAK
from jaxdem.solve.sawtooth import SawToothRecord, spfc_saw_tooth
from jaxdem.solve.sequential import failure_multipliers, flexibility_matrix, sequentially_linear


class BrittleSpecimen(eqx.Module):
    """A packing between platens, the top one moved by one unit along ``direction``
    (-1 compression, +1 tension), solved by SLA.

    Arrays: ``top`` ``(nb,)`` 1 on the top platen's disks, ``points`` ``(nc, 2)`` the
    contact points relative to the specimen's vertical axis; ``stress_per_load`` converts the platen load to the strength measure
    (``2 / (pi D)`` for a disc, ``1 / w`` for a block); ``half_width`` normalises the
    crack spread; ``share`` and ``lever`` the contacts' :class:`~jaxdem.geometry.FlatJoints`
    shares and lever arms (bonds with width; ones and zeros for contact bonds) at the
    radius multiplier ``joint_width``. All are array leaves, so specimens of one shape
    stack (:func:`specimen_ensemble`). ``open_only``: the bonds installed across a gap
    wider than the specimen's closing gap, open once broken; ``go_on``: the
    :class:`~jaxdem.solve.brittle_peak.StateRule` the search goes on with where the crack
    states cycle (:func:`~jaxdem.solve.brittle_peak.search`; ``None``: it stops there)."""

    system: jd.SPFCSystem
    unit: Float[Array, "nb 3"]
    top: Float[Array, " nb"]
    points: Float[Array, "nc 2"]
    breakable: Bool[Array, " nc"]
    stress_per_load: Float[Array, ""]
    half_width: Float[Array, ""]
    share: Float[Array, " nc"]
    lever: Float[Array, " nc"]
    open_only: Bool[Array, " nc"]
    direction: float = eqx.field(static=True)
    steps: int = eqx.field(static=True)
    joint_width: float = eqx.field(static=True, default=0.0)
    go_on: StateRule | None = eqx.field(static=True, default=None)

    @property
    def n_bonds(self) -> int:
        return self.system.n_contacts

    def run(self, kn, kt, tensile, cohesion, tan_phi, flexibility=None, update: str = "low_rank"):
        """The :class:`~jaxdem.solve.sequential.SequentialResult` of ``steps`` breaks
        (``flexibility``: :meth:`flexibility` at these ``kn, kt``, for speed; ``update``
        as in :func:`~jaxdem.solve.sequential.sequentially_linear`)."""
        return sequentially_linear(
            self.system, kn, kt, tensile, cohesion, tan_phi,
            reading=lambda sol: self.direction * jnp.sum(self.top * sol.reaction[:, 1]), steps=self.steps,
            prescribed=self.unit, breakable=self.breakable, update=update, flexibility=flexibility)

    @property
    def weights(self):
        """``(n_bodies, dpb)``: the reading (the platen load) as weights on the reactions."""
        weights = jnp.zeros((self.system.n_bodies, self.system.dpb), self.system.dtype)
        return weights.at[:, 1].set(self.direction * self.top)

    def peak(self, kn, kt, tensile, cohesion, tan_phi, tan_phi_r=None, joint_width=None):
        """``(strength, info)`` of the hard brittle law with Coulomb friction ``tan_phi_r``
        (default ``tan_phi``) on closed cracks, exactly
        (:func:`~jaxdem.solve.brittle_peak.brittle_strength`: the break sequence searched
        on the host up to ``steps`` breaks, the peak's value and gradient from one solve);
        a pure function of the parameters and of the specimen's arrays, so that stacked
        specimens run under ``lax.map`` (:class:`StrengthEnsemble`). Stiffnesses and
        strengths are per bond (each element of a joint takes its share);
        ``joint_width`` moves the joints' radius multiplier (differentiably)."""
        system = self.system if joint_width is None else widen(self.system, self.lever, joint_width, self.joint_width)
        kn, kt, tensile, cohesion = (self.share * jnp.asarray(v) for v in (kn, kt, tensile, cohesion))
        peak, info = brittle_strength(system, self.weights, self.unit, kn, kt, tensile, cohesion, tan_phi,
                                      tan_phi if tan_phi_r is None else tan_phi_r, breakable=self.breakable,
                                      max_breaks=self.steps, open_only=self.open_only, go_on=self.go_on)
        return self.stress_per_load * peak, info

    def record(self, kn, kt, tensile, cohesion, tan_phi, past_peak: float = CASCADE_DROP,
               rule: StateRule = GO_ON, probes=None) -> SawToothRecord:
        """The saw-tooth record of the hard brittle law (host; one unstacked specimen): every
        break in order, the load read at each, the cracks at the peak, run until the load
        has fallen ``past_peak`` below the peak, past unsettled events under ``rule``;
        ``probes`` ``(m, n_bodies, 3)``: displacement functionals recorded at every break
        (:func:`~calibration.lab.crack_initiation.lateral_gauge`)."""
        kn, kt, tensile, cohesion = (np.asarray(self.share) * np.asarray(v) for v in (kn, kt, tensile, cohesion))
        law = bond_params(self.system.n_contacts, kn, kt, tensile, cohesion, tan_phi)
        return spfc_saw_tooth(self.system, law, np.asarray(self.weights), np.asarray(self.unit),
                              breakable=np.asarray(self.breakable), max_events=self.steps, past_peak=past_peak,
                              open_only=np.asarray(self.open_only), rule=rule, probes=probes)

    def first_crack(self, kn, kt, tensile, cohesion, tan_phi, joint_width=None):
        """The strength reading at the first break of the hard law (the first step of
        :meth:`peak`'s saw-tooth), exactly and differentiably: one linear solve under the unit
        platen motion gives every bond's ``(N, Q)`` per unit load, and the smallest
        :func:`~jaxdem.solve.sequential.failure_multipliers` over the breakable bonds scales
        the platen's reading. Linear in the strengths while one criterion governs; the
        Brazilian disc's tensile strength where it splits at its first crack."""
        system = self.system if joint_width is None else widen(self.system, self.lever, joint_width, self.joint_width)
        kn, kt, tensile, cohesion = (self.share * jnp.asarray(v) for v in (kn, kt, tensile, cohesion))
        sol = jd.solve.solve_static(system, jd.spfc_params(system, kn, kt, prescribed=self.unit))
        lam_t, lam_s = failure_multipliers(sol.contact_force, tensile, cohesion, tan_phi, self.breakable)
        reading = jnp.sum(self.weights * sol.reaction)
        return self.stress_per_load * jnp.min(jnp.minimum(lam_t, lam_s)) * reading

    def flexibility(self, kn, kt):
        """:func:`~jaxdem.solve.sequential.flexibility_matrix` of the specimen (jitted)."""
        return eqx.filter_jit(flexibility_matrix)(self.system, kn, kt)

    def measures(self, result) -> dict:
        """The measures of the module docstring from one run."""
        load = result.load
        dropped = load < (1.0 - PAST_PEAK) * jax.lax.cummax(load)
        end = jnp.where(jnp.any(dropped), jnp.argmax(dropped), self.steps)
        upto = jnp.arange(self.steps) < end
        peak = jnp.argmax(jnp.where(upto, load, -jnp.inf))
        upto = upto & (jnp.arange(self.steps) <= peak) & (result.mode >= 0)
        broken = jnp.sum(upto)
        x = self.points[result.broken, 0]
        return {
            "peak_load": load[peak],
            "strength": self.stress_per_load * load[peak],
            "first_crack": self.stress_per_load * result.first_break_load,
            "peak_step": peak,
            "bracketed": jnp.any(dropped),
            "broken": broken,
            "tensile_fraction": jnp.sum(upto & (result.mode == 0)) / jnp.maximum(broken, 1),
            "crack_spread": jnp.sqrt(jnp.sum(jnp.where(upto, x**2, 0.0)) / jnp.maximum(broken, 1)) / self.half_width,
        }


def _brittle(system, joints, top, stress_per_load, half_width, direction, steps, axis_x, closing_gap=None,
             rule: StateRule = GO_ON):
    """The :class:`BrittleSpecimen` of ``system`` (built on ``joints.topology``) whose
    ``top`` disks move by ``direction`` (``axis_x``: the abscissa of the loading axis);
    ``closing_gap`` (length): broken bonds across wider gaps stay open, and the search goes
    on under ``rule`` (:data:`~jaxdem.solve.brittle_peak.GO_ON`) where the crack states cycle
    (default: every broken bond closes, and the search stops there)."""
    topology = joints.topology
    open_only = np.zeros(topology.n_contacts, bool) if closing_gap is None else topology.spanned_gaps() > closing_gap
    unit, breakable = platen_motion(system, topology, top, direction)
    jd.solve.solve(system, jd.spfc_params(system, 1.0, 1.0, prescribed=unit))  # named errors, not NaN, for mechanisms
    top_mask = np.zeros(system.n_bodies)
    top_mask[top] = 1.0
    return BrittleSpecimen(system, jnp.asarray(unit), jnp.asarray(top_mask), jnp.asarray(topology.point - [axis_x, 0.0]),
                           jnp.asarray(breakable), jnp.asarray(float(stress_per_load)), jnp.asarray(float(half_width)),
                           jnp.asarray(joints.share), jnp.asarray(joints.lever), jnp.asarray(open_only),
                           float(direction), int(steps), joints.width, None if closing_gap is None else rule)


def _between_platens(specimen, bond_gap, steps, kind, capacity=None, length=None, joint=(1, 0.0), closing_gap=None,
                     arc=None, rule: StateRule = GO_ON):
    system, (_, top, _, _), _, joints = platen_system(specimen, bond_gap, capacity, length, joint, arc=arc)
    packing = disks_of(specimen)
    axis_x = 0.5 * (packing.x[:, 0].min() + packing.x[:, 0].max())
    half_width = np.max(np.abs(packing.x[:, 0] - axis_x) + packing.r)
    if kind == "brazilian":
        stress_per_load = 2.0 / (np.pi * specimen_diameter(specimen))
    elif kind in ("uniaxial", "tension"):
        stress_per_load = 1.0 / specimen_span(specimen)
    else:
        raise ValueError(f"unknown specimen kind {kind!r}; use 'brazilian', 'uniaxial' or 'tension'")
    return _brittle(system, joints, top, stress_per_load, half_width, 1.0 if kind == "tension" else -1.0, steps,
                    axis_x, closing_gap, rule)


def brazilian_specimen(packing, bond_gap: float = 1e-6, steps: int = 64, closing_gap=None,
                       arc=None) -> BrittleSpecimen:
    """The Brazilian test of a flattened disc centred at the origin (``lattice_disc``,
    ``geometry.random_disc``) between glued platens; ``strength`` is the BTS
    ``2 P / (pi D)``; ``closing_gap``: :func:`_brittle`'s; ``arc`` (rad): the platens hold
    only the disks within this half-angle of the loading axis (a loading arc of ``2 arc``,
    :func:`~calibration.lab.virtual_lab.platen_system`), else every disk of the flats."""
    return _between_platens(packing, bond_gap, steps, "brazilian", closing_gap=closing_gap, arc=arc)


def uniaxial_specimen(packing, bond_gap: float = 1e-6, steps: int = 64, closing_gap=None) -> BrittleSpecimen:
    """Uniaxial compression of a block (``triangular_packing``, ``geometry.random_specimen``)
    between glued platens; ``strength`` is the UCS ``P / w``; ``closing_gap``:
    :func:`_brittle`'s."""
    return _between_platens(packing, bond_gap, steps, "uniaxial", closing_gap=closing_gap)


def tension_specimen(packing, bond_gap: float = 1e-6, steps: int = 64, closing_gap=None) -> BrittleSpecimen:
    """Direct tension of a block between glued platens, the top one pulled up; ``strength``
    is the direct tensile strength ``P / w``; ``closing_gap``: :func:`_brittle`'s."""
    return _between_platens(packing, bond_gap, steps, "tension", closing_gap=closing_gap)


def specimen_ensemble(packings, kind: str, bond_gap: float = 0.15, steps: int = 64,
                      joint=(1, 0.0), closing_gap=None, rule: StateRule = GO_ON) -> BrittleSpecimen:
    """The :class:`BrittleSpecimen` (``kind``: ``"brazilian"``, ``"uniaxial"`` or
    ``"tension"``; ``closing_gap`` and ``rule``: :func:`_brittle`'s) of every
    packing, padded to the largest disk and contact counts (plus the ghosts needed for the
    extra slots) with the common length unit of the mean radius, stacked along a leading
    axis: one compiled study serves them all. ``joint``: ``(elements, radius multiplier)``
    of the bonds (:func:`jaxdem.geometry.flat_joints`)."""
    capacity, length = ensemble_padding(packings, bond_gap)  # packings: Packing or Specimen
    specimens = []
    for index, packing in enumerate(packings):
        try:
            specimens.append(_between_platens(packing, bond_gap, steps, kind, capacity, length, joint, closing_gap,
                                              rule=rule))
        except jd.errors.JaxdemError as exc:
            raise type(exc)(f"packing {index}: {exc}") from exc
    return jax.tree.map(lambda *a: jnp.stack(a), *specimens)


class StrengthEnsemble:
    """The exact brittle strengths (:meth:`BrittleSpecimen.peak`) of one test on the
    specimens of several packings of one material (:func:`specimen_ensemble`: padded to
    one shape, stacked, run under one ``lax.map``): ``ensemble(kn, kt, tensile, cohesion,
    tan_phi)`` gives the ``(K,)`` strengths, a jitted function whose gradient (of their mean, say) is ``K``
    adjoint solves; :meth:`StrengthEnsemble.info` the members' :class:`~jaxdem.solve.brittle_peak.PeakInfo`
    (breaks, bracketed, the saw-tooth curves); :meth:`StrengthEnsemble.run` both."""

    def __init__(self, specimens, kind: str, bond_gap: float, steps: int = 400, joint=(1, 0.0), closing_gap=None,
                 rule: StateRule = GO_ON):
        self.stacked = specimen_ensemble(specimens, kind, bond_gap, steps, joint, closing_gap, rule)
        # lax.map, not vmap: the members' sparsity patterns differ, and KLU batches one pattern only
        self._run = jax.jit(lambda stacked, *law: jax.lax.map(lambda s: s.peak(*law), stacked))
        self._first = jax.jit(lambda stacked, *law: jax.lax.map(lambda s: s.first_crack(*law), stacked))

    def __len__(self) -> int:
        return int(self.stacked.stress_per_load.shape[0])

    def run(self, kn, kt, tensile, cohesion, tan_phi, tan_phi_r=None, joint_width=None):
        """``(strengths, info)`` of every member, one call (``joint_width``: the bonds'
        radius multiplier, default the ensemble's own)."""
        return self._run(self.stacked, kn, kt, tensile, cohesion, tan_phi,
                         tan_phi if tan_phi_r is None else tan_phi_r, joint_width)

    def __call__(self, *law, **joint):
        return self.run(*law, **joint)[0]

    def first_crack(self, kn, kt, tensile, cohesion, tan_phi, joint_width=None):
        """``(K,)``: every member's :meth:`BrittleSpecimen.first_crack` (jitted, ``lax.map``)."""
        return self._first(self.stacked, kn, kt, tensile, cohesion, tan_phi, joint_width)

    def info(self, *law, **joint):
        return self.run(*law, **joint)[1]


def tension_strip(nx: int, ny: int, steps: int = 64) -> BrittleSpecimen:
    """Direct tension of a strip of the triangular lattice (radius 1), ``nx`` disks wide
    and periodic across its width, ``ny`` rows (even) high, its bottom and top rows glued
    to platens pulled apart. The strain is uniform (``u_x = 0``, ``u_y`` linear: the
    affine state of the lattice, no free edges and no grip corners), so with equal bond
    strengths every inclined bond reaches its strength at the same load at every size;
    ``strength`` is the tensile strength ``P / (2 nx)``."""
    packing, cell = triangular_periodic_cell(nx, ny)
    topology = jd.detect_contacts(packing, contact_tol=1e-6, cell=np.array([cell[0], 4.0 * cell[1]]))
    y = packing.x[:, 1]
    fixed = np.zeros((packing.n, 3), dtype=bool)
    fixed[(y < y.min() + 0.5) | (y > y.max() - 0.5)] = True
    top = np.flatnonzero(y > y.max() - 0.5)
    return _brittle(jd.spfc_system(topology, fixed=fixed), jd.geometry.flat_joints(topology), top, 1.0 / cell[0],
                    cell[0] / 2.0, 1.0, steps, cell[0] / 2.0)

