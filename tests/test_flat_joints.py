"""Bonds with width (jaxdem.geometry.flat_joints): a joint of m elements across 2 lambda r.

Against exact answers: one element is the contact bond to the bit; a two-disk joint's
moment stiffness and moment at first crack are the closed forms of m point springs
(the parallel bond's k_n I / A and N+ R / 3 as m grows); its partial cracking under
combined opening and bending follows the hand calculation break by break; rigid motions
load nothing; equilibrium holds; moving lambda by `widen` equals rebuilding the joints;
the strength's gradient in lambda, the stiffnesses and strengths equals central
differences."""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import central_difference

import jaxdem as jd
from calibration.lab.material import Material
from calibration.lab.strength import StrengthEnsemble, _between_platens
from jaxdem.contact.bond import RESIDUAL
from jaxdem.solve import brittle_peak as bp
from jaxdem.solve.static import solve_static

MATERIAL = Material()
KN, KT, TENSILE, COHESION, TAN_PHI = 9.24e10, 3.2e10, 4.8e5, 8.4e5, 0.5
ANGLE = np.radians(30.0)
N = np.array([np.cos(ANGLE), np.sin(ANGLE)])


def _pair(elements, width, r_i=1.0, r_j=0.8):
    """Two touching disks along ``N``: the joint, its system (disk 0 held) and the
    contact point."""
    packing = jd.geometry.Packing(np.array([[0.0, 0.0], (r_i + r_j) * N]), np.array([r_i, r_j]))
    joints = jd.geometry.flat_joints(jd.detect_contacts(packing), elements, width)
    fixed = np.ones((2, 3), dtype=bool)
    return joints, jd.spfc_system(joints.topology, fixed=fixed), r_i * N


def _motion(centre_j, point, delta, omega):
    """Disk 1 opened by ``delta`` along ``N`` and rotated by ``omega`` about ``point``."""
    arm = centre_j - point
    U = np.zeros((2, 3))
    U[1] = [delta * N[0] - omega * arm[1], delta * N[1] + omega * arm[0], omega]
    return U


def _specimen(kind, joint, seed=0, n=60):
    (s,), _ = MATERIAL.strength_specimens(kind, n, (seed,))
    return _between_platens(s, MATERIAL.bond_gap, 120, "uniaxial" if kind == "rectangle" else "brazilian",
                            joint=joint)


def test_one_element_is_the_contact_bond():
    """``m = 1`` leaves every array of the topology as it was, whatever the width, so every
    solver sees today's contact bonds; the strength test equals it to the bit."""
    (cut,), _ = MATERIAL.strength_specimens("disc", 60, (0,))
    topology = jd.detect_contacts(cut.packing, contact_tol=MATERIAL.bond_gap)
    joints = jd.geometry.flat_joints(topology, 1, 0.7)
    for name in ("i", "j", "normal", "point", "branch", "shift", "gap", "mask"):
        np.testing.assert_array_equal(getattr(joints.topology, name), getattr(topology, name))
    assert (joints.share == 1.0).all() and (joints.lever == 0.0).all()
    law = (KN, KT, TENSILE, COHESION, TAN_PHI)
    plain, _ = _specimen("disc", (1, 0.0)).peak(*law)
    widened, _ = _specimen("disc", (1, 0.7)).peak(*law, joint_width=0.9)
    assert float(widened) == float(plain)


@pytest.mark.parametrize("elements", [1, 2, 3, 4, 16])
def test_moment_stiffness_of_a_joint_has_its_closed_form(elements):
    """Bending about the contact point (no opening, no slip): ``M = k_n (lambda r)^2
    (m^2 - 1) / (3 m^2) omega`` with ``r = min(r_i, r_j)``, no net force, no shear; at
    ``m = 16`` within 0.4 % of the parallel bond's ``k_n I / A = k_n (lambda r)^2 / 3``."""
    width, omega = 0.7, 1e-3
    joints, system, point = _pair(elements, width)
    U = _motion(np.asarray(system.centre)[1], point, 0.0, omega)
    solution = solve_static(system, jd.spfc_params(system, joints.per_element(KN), joints.per_element(KT),
                                                   prescribed=U))
    R = width * 0.8
    moment = KN * R**2 * (elements**2 - 1) / (3.0 * elements**2) * omega
    reaction = np.asarray(solution.reaction)
    np.testing.assert_allclose(reaction[1, 2], moment, rtol=1e-12, atol=1e-12 * KN * R**2 * omega)
    np.testing.assert_allclose(reaction[1, :2], 0.0, atol=1e-12 * KN * R * omega)
    np.testing.assert_allclose(np.asarray(solution.contact_force)[:, 1], 0.0, atol=1e-12 * KN * R * omega)
    if elements == 16:
        assert reaction[1, 2] / (KN * R**2 / 3.0 * omega) - 1.0 == pytest.approx(-1.0 / 256, rel=1e-9)


def _search_pair(elements, width, delta, omega, reading):
    joints, system, point = _pair(elements, width)
    U = _motion(np.asarray(system.centre)[1], point, delta, omega)
    weights = np.zeros((2, 3))
    weights[1] = reading
    return joints, bp.search(system, joints.per_element(KN), joints.per_element(KT), joints.per_element(TENSILE),
                             joints.per_element(20.0 * TENSILE), TAN_PHI, TAN_PHI, weights, U,
                             breakable=np.ones(elements, bool), max_breaks=elements)


@pytest.mark.parametrize("elements", [2, 4, 16])
def test_first_crack_moment_of_a_joint_has_its_closed_form(elements):
    """Pure bending: the outer element in tension reaches ``N+ / m`` first, at
    ``M_1 = N+ lambda r (m + 1) / (3 m)``: the parallel bond's ``sigma_t I / R = N+ R / 3``
    as ``m`` grows (``sigma = N / A + M R / I``)."""
    width = 0.7
    _, found = _search_pair(elements, width, 0.0, 1.0, [0.0, 0.0, 1.0])
    R = width * 0.8
    np.testing.assert_allclose(found.loads[0], TENSILE * R * (elements + 1) / (3.0 * elements), rtol=1e-10)


def test_partial_cracking_under_opening_and_bending_follows_the_hand_calculation():
    """Four elements at ``s = -3/4, -1/4, 1/4, 3/4`` of the half width ``R``, opened by
    ``delta = R / 2`` and bent by ``omega = 1`` (the platen moves both together): element
    ``k`` opens by ``d_k = R (1/2 - s_k)`` per unit travel, so the elements at ``s = -3/4,
    -1/4, 1/4`` break, in that order, at travel ``N+ / (k_n d_k)`` (each holds
    ``k_n / 4``), and the normal force then is ``travel k_n / 4 (sum of intact d_k +
    residual * broken d_k)``; the fourth, closed, never reaches a limit. The joint's peak is
    its first crack, and the search stops at the second, whose load is 37.5 % below it
    (:data:`~jaxdem.solve.brittle_peak.CASCADE_DROP`)."""
    width = 0.7
    R = width * 0.8
    s = np.array([-0.75, -0.25, 0.25, 0.75])
    d = R * (0.5 - s)
    _, found = _search_pair(4, width, R / 2, 1.0, [N[0], N[1], 0.0])
    travel = TENSILE / (KN * d[:2])
    load = [t * KN / 4 * (d[k:].sum() + RESIDUAL * d[:k].sum()) for k, t in enumerate(travel)]
    assert load[1] / load[0] == pytest.approx(0.625, rel=1e-5)
    np.testing.assert_allclose(found.multipliers, travel, rtol=1e-10)
    np.testing.assert_allclose(found.loads, load, rtol=1e-10, atol=1e-10 * load[0])
    assert found.breaks == 0 and (found.crack == bp.INTACT).all()


def test_rigid_motions_load_no_element_and_equilibrium_holds():
    """A random packing's joints (m = 4, lambda = 0.8): a rigid translation and rotation
    opens no element (jumps within 1e-14 of the motion); a static solve between glued
    platens is in equilibrium (residual measured 1e-16)."""
    (cut,), _ = MATERIAL.strength_specimens("rectangle", 60, (1,))
    topology = jd.detect_contacts(cut.packing, contact_tol=MATERIAL.bond_gap)
    joints = jd.geometry.flat_joints(topology, 4, 0.8)
    system = jd.spfc_system(joints.topology)
    x = cut.packing.x
    t, w = np.array([2e-4, -1e-4]), 3e-3
    U = np.column_stack([t[0] - w * x[:, 1], t[1] + w * x[:, 0], np.full(len(x), w)])
    scale = np.abs(U).max()
    assert np.abs(np.asarray(system.jumps(jnp.asarray(U)))).max() <= 1e-14 * scale
    platens = _specimen("rectangle", (4, 0.8), seed=1)
    solution = solve_static(platens.system, jd.spfc_params(platens.system, platens.share * KN, platens.share * KT,
                                                           prescribed=platens.unit))
    assert float(solution.residual) <= 1e-10


def test_widen_equals_rebuilding_the_joints():
    """The system at lambda = 0.5 moved to 0.9 by ``widen`` is the one built at 0.9 (jump
    operators of order 1 within 1.3e-15)."""
    (cut,), _ = MATERIAL.strength_specimens("disc", 60, (2,))
    topology = jd.detect_contacts(cut.packing, contact_tol=MATERIAL.bond_gap)
    at = {w: jd.geometry.flat_joints(topology, 3, w) for w in (0.5, 0.9)}
    moved = at[0.5].widened(jd.spfc_system(at[0.5].topology), 0.9)
    rebuilt = jd.spfc_system(at[0.9].topology)
    np.testing.assert_allclose(np.asarray(moved.b), np.asarray(rebuilt.b), rtol=0, atol=1e-14)  # measured 1.3e-15


def test_strength_gradient_in_width_stiffness_and_strength_matches_central_differences():
    """UCS of a 60-disk rectangle with joints of 2 elements: the derivative of the exact
    peak in lambda, k_n and N+ equals central differences (steps 1e-6)."""
    specimen = _specimen("rectangle", (2, 0.8))

    def ucs(x):
        return specimen.peak(KN * x[0], KT, TENSILE * x[1], COHESION, TAN_PHI, joint_width=0.8 * x[2])[0]

    f = jax.jit(ucs)
    x = np.ones(3)
    g = np.asarray(jax.grad(f)(jnp.asarray(x)))
    fd = central_difference(f, x, 1e-6)
    assert abs(fd[2]) > 1e-3 * abs(float(f(x)))  # the width moves the strength
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-9 * abs(float(f(x))))


@pytest.mark.slow
def test_an_ensemble_of_joints_equals_its_members():
    """Ghost-padded joints (m = 3) of two packings under one ``lax.map`` give each member's
    own strength."""
    (a, b), _ = MATERIAL.strength_specimens("disc", 60, (0, 1))
    ensemble = StrengthEnsemble([a, b], "brazilian", MATERIAL.bond_gap, steps=120, joint=(3, 0.6))
    law = (KN, KT, TENSILE, COHESION, TAN_PHI)
    together = np.asarray(ensemble(*law))
    alone = [float(_specimen("disc", (3, 0.6), seed).peak(*law)[0]) for seed in (0, 1)]
    np.testing.assert_allclose(together, alone, rtol=1e-9)


@pytest.mark.parametrize("kind", ["rectangle", pytest.param("disc", marks=pytest.mark.slow)])
def test_incremental_hard_law_on_joints_reaches_the_exact_peak(kind, monkeypatch):
    """Every element breaks on its own in the incremental solver too: the hard law (the
    paper's secant iteration) on joints of 2 elements (lambda = 0.8), on a path resolved to
    0.5 % of the peak strain, against the exact search. Measured: -0.07 % (rectangle),
    -0.23 % (disc), the path's resolution."""
    import calibration.lab.virtual_lab as lab
    from calibration.lab.virtual_lab import brazilian_test, uniaxial_test

    monkeypatch.setattr(lab, "PAST_PEAK", bp.CASCADE_DROP)
    (s,), _ = MATERIAL.strength_specimens(kind, 60, (0,))
    law = (KN, KT, TENSILE, COHESION, TAN_PHI)
    make = uniaxial_test if kind == "rectangle" else brazilian_test
    test = make(s, width=0.0, bond_gap=MATERIAL.bond_gap, resolution=0.005, window=(0.5, 2.0),
                joint=(2, 0.8)).locate(*law)
    result = test(*law)
    assert test.bracketed(result)
    hard = float(test.strength(result))
    exact = float(_specimen(kind, (2, 0.8)).peak(*law)[0])
    assert -0.01 <= hard / exact - 1.0 <= 0.002


JOINT_SCENE = """
title = "Bonded lattice with flat joints, sheared and pulled apart"
[packing]
lattice = {nx = 8, ny = 6, radius = 0.005}
[springs]
kn = 2.0e8
kt = 5.0e7
ELEMENTS
[[disks]]
near = "bottom"
ux = 0.0
uy = 0.0
phi = 0.0
[[disks]]
near = "top"
ux = 6.0e-5
uy = 2.0e-5
phi = 0.0
[law]
tensile = 1.0e3
cohesion = 2.0e3
tan_phi = 0.5
[increments]
steps = 40
stop_after_drop = 0.5
"""


@pytest.mark.slow
def test_scene_keys_give_joints_in_the_incremental_run_and_its_outputs(tmp_path):
    """``[springs] elements, radius_multiplier``: ``elements = 1`` is the plain scene to the
    bit (incremental hard law); 3 elements give three springs per bond, each with a third
    of the stiffness and strengths, a run whose VTK has one line per joint with its moment
    ``M`` and bonded share (partly cracked joints between 0 and 1), and a crack map."""
    import meshio

    from jaxdem.runner import run_scene
    from jaxdem.scene import load_scene

    paths = {}
    for name, keys in (("plain", ""), ("one", "elements = 1\nradius_multiplier = 0.8"),
                       ("three", "elements = 3\nradius_multiplier = 0.8")):
        paths[name] = tmp_path / f"{name}.toml"
        paths[name].write_text(JOINT_SCENE.replace("ELEMENTS", keys))
    plain, one, three = (load_scene(paths[k]) for k in ("plain", "one", "three"))
    assert one.joints is None and three.joints.elements == 3
    assert three.topology.n_contacts == 3 * plain.topology.n_contacts
    np.testing.assert_allclose(three.law.tensile, np.asarray(plain.law.tensile)[three.joints.bond] / 3, rtol=1e-15)
    runs = {k: s.run(s.path()) for k, s in (("plain", plain), ("one", one), ("three", three))}
    np.testing.assert_array_equal(np.asarray(runs["one"].U), np.asarray(runs["plain"].U))
    bonded = np.array([three.joints.intact_fraction(i >= 0.5) for i in np.asarray(runs["three"].intact)])
    assert ((bonded > 0) & (bonded < 1)).any()  # joints crack element by element
    run_scene(paths["three"], tmp_path / "out", progress=False)
    mesh = meshio.read(sorted((tmp_path / "out").glob("*.vtu"))[-1])
    line = [b.type for b in mesh.cells].index("line")
    np.testing.assert_allclose(np.sort(mesh.cell_data["intact"][line]),
                               np.sort(bonded[-1][np.asarray(plain.topology.mask) & (plain.topology.j < 48)]))
    assert len(mesh.cell_data["M"][line]) == plain.topology.n_active and (tmp_path / "out" / "cracks.png").exists()


@pytest.mark.slow
def test_scene_key_span_gaps_gives_the_bonds_their_gaps(tmp_path):
    """``[law] span_gaps``: with ``contact_tol = 1.5`` the lattice's second neighbours
    (``2 (sqrt 3 - 1) r`` apart) are bonded too, and ``span_gaps = true`` gives each bond
    its surface gap (``BondParams.gap``: 0 for touching pairs), which the incremental run
    then uses; without the key the law has no gaps. An FHEM scene does not take it."""
    from jaxdem.scene import load_scene

    scene = JOINT_SCENE.replace("lattice = {nx = 8, ny = 6, radius = 0.005}",
                                "lattice = {nx = 8, ny = 6, radius = 0.005}\ncontact_tol = 1.5")
    (tmp_path / "plain.toml").write_text(scene.replace("ELEMENTS", ""))
    (tmp_path / "spanned.toml").write_text(scene.replace("ELEMENTS", "").replace("tan_phi = 0.5",
                                                                                "tan_phi = 0.5\nspan_gaps = true"))
    plain, spanned = load_scene(tmp_path / "plain.toml"), load_scene(tmp_path / "spanned.toml")
    assert plain.law.gap is None
    gaps = np.asarray(spanned.law.gap)
    second = spanned.topology.gap > 0.5 * 0.005
    assert second.sum() > 0 and not second.all()
    np.testing.assert_allclose(gaps[second], 2.0 * (np.sqrt(3.0) - 1.0) * 0.005, rtol=1e-12)
    assert np.abs(gaps[~second]).max() < 1e-15
    runs = [s.run(s.path()) for s in (plain, spanned)]
    assert all(bool(np.asarray(r.converged)[:5].all()) for r in runs)
    np.testing.assert_allclose(np.asarray(runs[1].U)[1], np.asarray(runs[0].U)[1], rtol=1e-12)  # intact: the same
    fhem = (Path(jd.__file__).parent / "data" / "fhem_plate.toml").read_text()
    (tmp_path / "fhem.toml").write_text(fhem + "\n[law]\ntensile = 1.0e6\ncohesion = 2.0e6\nspan_gaps = true\n")
    with pytest.raises(jd.errors.SceneError, match="span_gaps"):
        load_scene(tmp_path / "fhem.toml")


def test_envelope_fits_recover_their_criteria_and_name_bad_input():
    """Peaks made by a Mohr-Coulomb line (phi = 50 degrees, c = 30 MPa) and by Hoek-Brown
    (m_i = 28, sigma_c = 200 MPa) give back their parameters to round-off; one confinement,
    a slope below 1 or NaN are named errors."""
    from calibration.studies.envelope import hoek_brown, mohr_coulomb

    s3 = np.array([0.0, 5e6, 1e7, 2e7])
    phi, c = np.radians(50.0), 3e7
    q, sigma_c = (1 + np.sin(phi)) / (1 - np.sin(phi)), 2 * c * np.cos(phi) / (1 - np.sin(phi))
    np.testing.assert_allclose(mohr_coulomb(s3, sigma_c + q * s3), [50.0, c, sigma_c], rtol=1e-10)
    hb = s3 + 2e8 * np.sqrt(28.0 * s3 / 2e8 + 1.0)
    np.testing.assert_allclose(hoek_brown(s3, hb), [28.0, 2e8], rtol=1e-10)
    for bad in ((s3[:1], hb[:1]), (s3, 1e8 + 0.5 * s3), (s3, np.full(4, np.nan))):
        with pytest.raises(jd.errors.InvalidParameterError):
            mohr_coulomb(*bad)


@pytest.mark.slow
def test_biaxial_envelope_of_the_material_rises_with_confinement():
    """Biaxial tests of the hard law on a 60-disk rectangle at 0, 4 and 8 MN/m: the peak
    rises with the confinement, and the material's friction angle and m_i come out
    (measured 20.8 degrees and 2.4 for contact bonds: far below granite's ~50 degrees and
    m_i ~ 28, the bond model's limit)."""
    from calibration.studies.envelope import envelope

    specimens, _ = MATERIAL.strength_specimens("rectangle", 60, seeds=(0,))
    found = envelope(specimens, [0.0, 4e6, 8e6], (KN, KT, 1.9862e5, 4.5384e5, TAN_PHI), MATERIAL.bond_gap)
    peaks = found.sigma_1[:, 0]
    assert peaks[0] < peaks[1] < peaks[2]
    assert 10.0 < found.phi < 35.0 and 1.0 < found.m_i < 6.0


def test_stiffness_per_unit_width_scales_with_the_joint_and_is_differentiable():
    """``per_unit_width``: an element of a joint across ``2 lambda r`` holds ``k 2 lambda r /
    m``; its derivative in ``lambda`` is ``k 2 r / m`` (exact, traced)."""
    joints, _, _ = _pair(4, 0.7)
    np.testing.assert_allclose(np.asarray(joints.per_unit_width(1e11)), 1e11 * 2 * 0.7 * 0.8 / 4, rtol=1e-15)
    slope = jax.grad(lambda w: jnp.sum(joints.per_unit_width(1e11, w)))(0.7)
    np.testing.assert_allclose(float(slope), 1e11 * 2 * 0.8, rtol=1e-15)


@pytest.mark.parametrize("elements, width, message", [(0, 1.0, "whole number of elements"),
                                                      (2.5, 1.0, "whole number of elements"),
                                                      (2, -0.1, "radius multiplier"),
                                                      (2, float("nan"), "radius multiplier")])
def test_bad_joints_are_named_errors(elements, width, message):
    joints, _, _ = _pair(1, 0.0)
    with pytest.raises(jd.errors.InvalidParameterError, match=message):
        jd.geometry.flat_joints(joints.topology, elements, width)
