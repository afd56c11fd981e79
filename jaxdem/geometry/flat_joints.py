"""Bonds with width: every disk-disk bond split into a flat joint of ``m`` elements.

A contact bond acts at one point, so a bonded disk resists relative rotation only
through its tangential spring, and loses it when the bond breaks. A bond with width
(the parallel bond's and the flat joint's interface, Potyondy 2012) spans
``2 lambda r`` across the contact, ``r = min(r_i, r_j)`` and ``lambda`` the radius
multiplier, and carries a moment. Here the interface is ``m`` equal elements, each an
ordinary contact of :class:`~jaxdem.geometry.ContactTopology`: its own normal and
tangential springs, its own point

    x_k = x_c + lambda r s_k t,   s_k = -1 + (2 k + 1) / m,   k = 0 .. m - 1,

on the joint's tangent ``t = (-n_y, n_x)`` through the contact point ``x_c``, and its own
law with history. The jump operator of eq. (17a) takes the lever arm of each element
point, so a relative rotation ``omega = phi_j - phi_i`` opens element ``k`` by
``-lambda r s_k omega``, and the joint's moment stiffness is
``k_n (lambda r)^2 (m^2 - 1) / (3 m^2)`` (the parallel bond's ``k_n I / A =
k_n (lambda r)^2 / 3`` as ``m`` grows). Each element holds the share ``1 / m`` of the
joint's stiffnesses and strengths, so ``m = 1`` is today's contact bond exactly, and a
broken element still carries compression and friction: a cracked joint keeps its
rolling resistance as long as part of it is closed.

Wall contacts keep one point (platens are not bonds). Ghost-padded topologies
(:func:`~jaxdem.geometry.padded_with_ghosts`) expand like any other, so the joints of an
ensemble share one shape. The element points enter the assembly linearly through the
lever arm ``lambda r s_k``, so :meth:`FlatJoints.widened` gives the system at another
``lambda`` as a JAX function: strengths and stiffnesses are differentiable in
``lambda``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from jaxdem.errors import InvalidParameterError
from jaxdem.geometry.contacts import ContactTopology


@dataclass(frozen=True)
class FlatJoints:
    """The element contacts of every joint (module docstring).

    - `topology`: the element slots, their points placed at radius multiplier `width`.
    - `bond`: ``(n_elements,)`` the slot of the bond topology each element belongs to.
    - `lever`: ``(n_elements,)`` ``r s_k``: the element's offset along ``t`` per unit
      ``lambda`` (0 for wall contacts).
    - `share`: ``(n_elements,)`` its share of its joint's stiffness and strength (``1 / m``;
      1 for wall contacts).
    - `radius`: ``(n_elements,)`` ``r = min(r_i, r_j)`` of its joint (0 for wall contacts).
    - `elements`: ``m``; `width`: ``lambda``.
    """

    topology: ContactTopology
    bond: np.ndarray
    lever: np.ndarray
    share: np.ndarray
    radius: np.ndarray
    elements: int
    width: float

    def per_element(self, value) -> np.ndarray | jnp.ndarray:
        """A per-bond quantity (scalar or ``(n_bonds,)``: stiffness, strength) as the
        ``(n_elements,)`` values of the elements, each its share (JAX in, JAX out)."""
        xp = jnp if isinstance(value, jnp.ndarray) or hasattr(value, "aval") else np
        value = xp.asarray(value)
        return (value[self.bond] if value.ndim else value) * self.share

    def per_unit_width(self, value, width=None):
        """Element values from a quantity per unit width of the joint (a stiffness per
        unit length, as the flat joint's ``k_n`` per unit area in PFC): ``value 2 lambda r
        / m``, so that wider joints are stiffer; ``width`` (``lambda``, default
        ``width``) may be traced (differentiable). Wall contacts keep ``value``."""
        width = self.width if width is None else width
        wall = self.radius == 0.0
        return jnp.where(wall, 1.0, 2.0 * width * self.radius) * self.share * jnp.asarray(value)

    @property
    def n_joints(self) -> int:
        """Slots of the bond topology the elements came from."""
        return int(self.bond.max()) + 1 if self.bond.size else 0

    @property
    def first(self) -> np.ndarray:
        """``(n_joints,)`` the first element slot of every joint (its ``i``, ``j``, mask)."""
        return np.unique(self.bond, return_index=True)[1]

    def per_joint(self, values) -> np.ndarray:
        """``(n_joints, ...)`` sums over each joint's elements of a per-element array."""
        values = np.asarray(values, dtype=np.float64)
        out = np.zeros((self.n_joints,) + values.shape[1:])
        np.add.at(out, self.bond, values)
        return out

    def moment(self, force) -> np.ndarray:
        """``(n_joints,)`` the moment of each joint on its disk ``i`` about the contact
        point, counter-clockwise positive: ``-sum_k lambda r s_k N_k`` (``force``: the
        elements' ``(N, Q)``)."""
        return -self.per_joint(self.width * self.lever * np.asarray(force)[:, 0])

    def intact_fraction(self, intact) -> np.ndarray:
        """``(n_joints,)`` the share of each joint's width still bonded (1 intact, between
        0 and 1 partly cracked, 0 broken)."""
        return self.per_joint(self.share * np.asarray(intact, dtype=np.float64))

    def widened(self, system, width):
        """``system`` (built on ``topology``) at the radius multiplier ``width``
        instead of ``width`` (:func:`widen`)."""
        return widen(system, self.lever, width, self.width)


def slit_joints(joints: FlatJoints, fraction: float, seed: int = 0, eligible=None) -> np.ndarray:
    """``(n_elements,)`` the elements of a share ``fraction`` of the joints, slit: cracks from
    the start (the flat-joint model's slit contacts, with no installation gap), that carry
    compression and friction but no tension or cohesion. Give them zero tensile strength
    and cohesion: the bond law of the incremental runs then breaks them at the first
    demand (a vanished strength counts as broken), and they act as closed or open cracks
    from the first increment. With an installation gap (the flat-joint model's gapped
    contacts) they are open cracks until the gap has closed: give them the eigenforces of
    :func:`jaxdem.contact.gap_eigenforces` (``calibration.lab.virtual_lab.squeeze`` takes
    ``gap``). Joints of ``eligible`` elements (default every disk-disk joint; a glued
    platen's own bonds should be left out) are drawn without replacement by NumPy's
    ``default_rng(seed)``, so the choice depends on the topology and the seed only, not
    on the machine."""
    if not 0.0 <= fraction < 1.0:
        raise InvalidParameterError(f"the slit fraction must lie in [0, 1), got {fraction}")
    disk = joints.radius > 0.0
    eligible = disk if eligible is None else np.asarray(eligible, dtype=bool) & disk
    candidates = np.unique(joints.bond[eligible])
    chosen = np.random.default_rng(seed).permutation(candidates)[: int(round(fraction * candidates.size))]
    return np.isin(joints.bond, chosen) & eligible


def widen(system, lever, width, reference: float):
    """``system``, built with its joints at radius multiplier ``reference``, moved to
    ``width``: only the normal rows' rotation columns change, by ``(width - reference)
    lever`` (module docstring), so this is exact and differentiable in ``width``
    (``lever``: ``FlatJoints.lever``, padded with zeros to the system's slots)."""
    if not system.rotations:
        return system  # without rotations the element points carry no lever arm
    dpb = system.dpb
    shift = (jnp.asarray(width, system.dtype) - reference) * jnp.asarray(lever, system.dtype) / system.length
    b = system.b.at[:, 0, dpb - 1].add(shift).at[:, 0, 2 * dpb - 1].add(-shift)
    return eqx.tree_at(lambda s: s.b, system, b * system.mask[:, None, None])


def flat_joints(topology: ContactTopology, elements: int = 1, width: float = 1.0) -> FlatJoints:
    """Split every disk-disk bond of ``topology`` into a joint of ``elements`` elements
    across ``2 width r`` (module docstring). ``elements = 1`` returns the same contacts
    (one element at the contact point, share 1)."""
    if int(elements) != elements or elements < 1:
        raise InvalidParameterError(f"a joint needs a whole number of elements >= 1, got {elements}")
    if not np.isfinite(width) or width < 0:
        raise InvalidParameterError(f"the joint's radius multiplier must be finite and >= 0, got {width}")
    m = int(elements)
    disk = topology.j < topology.n_disks
    copies = np.where(disk, m, 1)
    bond = np.repeat(np.arange(topology.n_contacts), copies)
    k = np.arange(bond.size) - np.repeat(np.cumsum(copies) - copies, copies)  # element index in its joint
    s = np.where(disk[bond], -1.0 + (2.0 * k + 1.0) / m, 0.0)
    radius = np.concatenate([topology.radius, np.zeros(topology.n_bodies - topology.n_disks)])
    r = np.where(disk[bond], np.minimum(radius[topology.i[bond]], radius[topology.j[bond]]), 0.0)
    lever = r * s
    normal = topology.normal[bond]
    tangent = np.stack([-normal[:, 1], normal[:, 0]], axis=1)
    expanded = replace(
        topology, i=topology.i[bond], j=topology.j[bond], normal=normal,
        point=topology.point[bond] + (width * lever)[:, None] * tangent, branch=topology.branch[bond],
        shift=topology.shift[bond], gap=topology.gap[bond], mask=topology.mask[bond])
    share = np.where(disk[bond], 1.0 / m, 1.0)
    return FlatJoints(expanded, bond, lever, share, r, m, float(width))
