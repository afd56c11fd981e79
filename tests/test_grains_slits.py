"""Slit joints and grains (jaxdem.geometry.slit_joints, grain_clusters, inner_bonds).

Selection: whole joints slit, the share asked for, from the seed alone; grains of at most
`size` disks, connected through their bonds, inner bonds exactly those inside a grain.
Physics: a slit joint (zero strengths) carries no tension but full compression, and
shear up to Coulomb friction under it; with an installation gap, only once the gap has
closed (the incremental hard law on a two-disk joint); a bond installed across a gap
spans it while intact and, once broken, carries compression only after the gap has closed."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

import jaxdem as jd
from calibration.lab.material import Material
from jaxdem.contact import bond_params, gap_eigenforces
from jaxdem.errors import InvalidParameterError
from jaxdem.solve.incremental import LoadPath, run_spfc

MATERIAL = Material()


def _topology(n=120):
    (cut,), _ = MATERIAL.strength_specimens("disc", n, (0,))
    return jd.detect_contacts(cut.packing, contact_tol=MATERIAL.bond_gap)


@pytest.mark.parametrize("elements", [1, 3])
def test_slits_are_whole_joints_in_the_share_asked_from_the_seed_alone(elements):
    joints = jd.geometry.flat_joints(_topology(), elements, 1.0)
    eligible = np.ones(joints.topology.n_contacts, dtype=bool)
    eligible[joints.bond == 0] = False  # one joint left out
    slit = jd.geometry.slit_joints(joints, 0.3, seed=4, eligible=eligible)
    per_joint = joints.per_joint(slit.astype(float))
    assert set(np.unique(per_joint)) <= {0.0, float(elements)}  # all of a joint's elements, or none
    assert per_joint[0] == 0.0
    assert (per_joint > 0).sum() == round(0.3 * (joints.n_joints - 1))
    np.testing.assert_array_equal(slit, jd.geometry.slit_joints(joints, 0.3, seed=4, eligible=eligible))
    assert not np.array_equal(slit, jd.geometry.slit_joints(joints, 0.3, seed=5, eligible=eligible))
    with pytest.raises(InvalidParameterError, match="slit fraction"):
        jd.geometry.slit_joints(joints, 1.0)


KN, KT, MU = 1e9, 4e8, 0.5  # the two-disk joint's stiffnesses and friction


def _two_disk_joint(steps, gap=None):
    """Two unit disks, a joint of 4 elements with zero strengths (``KN, KT`` per joint,
    friction ``MU``), the second disk moved by prescribed ``(normal, tangential)`` steps;
    ``gap`` gives every element that installation gap. Returns the joint's summed element
    forces ``N, Q`` per step, after checking that every step converged."""
    packing = jd.geometry.Packing(np.array([[0.0, 0.0], [2.0, 0.0]]), np.array([1.0, 1.0]))
    joints = jd.geometry.flat_joints(jd.detect_contacts(packing), 4, 1.0)
    assert jd.geometry.slit_joints(joints, 0.9).all()  # one joint: round(0.9) of it is the whole joint
    system = jd.spfc_system(joints.topology, fixed=np.ones((2, 3), dtype=bool))
    law = bond_params(system.n_contacts, kn=KN / 4, kt=KT / 4, tensile=0.0, cohesion=0.0, tan_phi=MU)
    eigen = None if gap is None else gap_eigenforces(law.kn, jnp.full(system.n_contacts, gap))
    presc = np.zeros((len(steps), 2, 3))
    presc[:, 1, :2] = steps
    result = run_spfc(system, law, LoadPath(jnp.zeros(presc.shape), jnp.asarray(presc)), eigen=eigen,
                      solver="secant")
    assert bool(np.asarray(result.converged).all())
    return np.asarray(result.force).sum(axis=1).T


def test_a_slit_joint_carries_compression_and_friction_but_no_tension():
    """Opened (no force but the residual), closed by 1e-6 (``k_n`` times the closure), then
    sheared under that closure by ten times the stick limit (``|Q| = tan(phi) |N|``)."""
    closure = 1e-6
    N, Q = _two_disk_joint([(1e-6, 0.0), (-closure, 0.0), (-closure, 10.0 * MU * KN * closure / KT)])
    assert abs(N[0]) <= 1e-5 * KN * 1e-6  # the residual stiffness only
    assert N[1] == pytest.approx(-KN * closure, rel=1e-9)
    assert N[2] == pytest.approx(-KN * closure, rel=1e-9)
    assert abs(Q[2]) == pytest.approx(MU * KN * closure, rel=1e-5)


def test_a_gapped_joint_closes_its_gap_before_it_carries_compression():
    """The same joint with an installation gap ``g`` (:func:`jaxdem.contact.gap_eigenforces`,
    as ``calibration.lab.virtual_lab.squeeze`` applies them): closed by ``g / 2`` it carries
    nothing but the residual, closed by ``3 g`` it carries ``k_n (3 g - g)``, and sheared
    there by ten times the stick limit, ``tan(phi)`` times that. A negative gap is refused."""
    gap = 1e-6
    N, Q = _two_disk_joint([(-0.5 * gap, 0.0), (-3.0 * gap, 0.0), (-3.0 * gap, 10.0 * MU * KN * 2.0 * gap / KT)], gap)
    assert abs(N[0]) <= 1e-5 * KN * gap  # the residual stiffness only
    assert N[1] == pytest.approx(-KN * 2.0 * gap, rel=1e-9)
    assert N[2] == pytest.approx(-KN * 2.0 * gap, rel=1e-9)
    assert abs(Q[2]) == pytest.approx(MU * KN * 2.0 * gap, rel=1e-5)
    with pytest.raises(InvalidParameterError, match="gap must be finite and non-negative"):
        gap_eigenforces(KN, -gap)


def test_a_bond_across_a_gap_carries_compression_after_breaking_only_once_closed():
    """Two unit disks ``G`` apart, bonded across the gap by a joint of 4 elements
    (``BondParams.gap``, as the platen tests' ``span_gaps`` builds it): intact it is elastic
    from the installed state (tension and compression), pulled past its strength it
    breaks, and pushed back it carries nothing but the residual until closed by ``G``,
    then ``k_n (closure - G)``."""
    G, tensile = 0.1, 1e3
    packing = jd.geometry.Packing(np.array([[0.0, 0.0], [2.0 + G, 0.0]]), np.array([1.0, 1.0]))
    joints = jd.geometry.flat_joints(jd.detect_contacts(packing, contact_tol=1.5 * G), 4, 1.0)
    assert np.allclose(joints.topology.gap, G)
    system = jd.spfc_system(joints.topology, fixed=np.ones((2, 3), dtype=bool))
    law = bond_params(system.n_contacts, kn=KN / 4, kt=KT / 4, tensile=tensile / 4, cohesion=tensile / 4, tan_phi=MU,
                      gap=jnp.asarray(joints.topology.gap))
    opening = tensile / KN  # the bond's failure opening
    steps = [0.5 * opening, -0.5 * opening, 2.0 * opening, -0.5 * G, -2.0 * G]
    presc = np.zeros((len(steps), 2, 3))
    presc[:, 1, 0] = steps
    result = run_spfc(system, law, LoadPath(jnp.zeros(presc.shape), jnp.asarray(presc)), solver="secant")
    assert bool(np.asarray(result.converged).all())
    N = np.asarray(result.force).sum(axis=1)[:, 0]
    assert N[:2] == pytest.approx([0.5 * tensile, -0.5 * tensile], rel=1e-9)  # intact: the gap is spanned
    assert abs(N[2]) <= 1e-5 * 2.0 * tensile and abs(N[3]) <= 1e-5 * KN * G  # broken, open: the residual only
    assert N[4] == pytest.approx(-KN * G, rel=1e-5)  # closed by 2 G: k_n (2 G - G)


def test_platen_tests_pass_each_bond_its_gap():
    """``span_gaps``: a platen test bonding neighbours within 1 mean radius gives every
    element its surface gap, and no gap without the option."""
    from calibration.lab.virtual_lab import platen_system, uniaxial_test

    (rect,), _ = MATERIAL.strength_specimens("rectangle", 60, (0,))
    plain = uniaxial_test(rect, bond_gap=1.0, joint=(2, 1.0))
    spanned = uniaxial_test(rect, bond_gap=1.0, joint=(2, 1.0), span_gaps=True)
    elements = platen_system(rect, 1.0, joint=(2, 1.0))[3].topology
    assert plain.setup.spans is None
    np.testing.assert_array_equal(np.asarray(spanned.setup.spans), np.maximum(elements.gap, 0.0))
    assert (elements.gap > 0.5 * rect.packing.r.mean()).any()  # neighbours that do not touch are bonded


def test_grains_are_connected_clusters_of_at_most_size_disks():
    topology = _topology()
    grain = jd.geometry.grain_clusters(topology, 5, seed=2)
    np.testing.assert_array_equal(grain, jd.geometry.grain_clusters(topology, 5, seed=2))
    sizes = np.bincount(grain)
    assert sizes.max() <= 5 and sizes.min() >= 1 and sizes.mean() > 2.0
    inner = jd.geometry.inner_bonds(topology, grain)
    disk = topology.mask & (topology.j < topology.n_disks)
    np.testing.assert_array_equal(inner, disk & (grain[topology.i] == grain[np.where(disk, topology.j, 0)]))
    for g in np.flatnonzero(sizes > 1):  # every grain is one piece through its inner bonds
        members = set(np.flatnonzero(grain == g))
        reached, frontier = set(), {min(members)}
        while frontier:
            reached |= frontier
            frontier = {int(b) for c in np.flatnonzero(inner) for a, b in ((topology.i[c], topology.j[c]),
                                                                           (topology.j[c], topology.i[c]))
                        if a in frontier and b not in reached}
        assert reached == members
    assert np.unique(jd.geometry.grain_clusters(topology, 1)).size == topology.n_disks
    with pytest.raises(InvalidParameterError, match="whole number"):
        jd.geometry.grain_clusters(topology, 0)
