"""Equilibrium residuals, reaction balance, rigid-body modes and the paper's Fig. 3."""

import jax.numpy as jnp
import numpy as np
import pytest
from helpers import compression, lattice_with_platens, random_with_platens, relative_error

import jaxdem as jd
from jaxdem.solve import solve, solve_static


def _rigid_motion(system, translation, angle):
    """Rigid translation + small rotation about the origin of every body (eq. 17a)."""
    c = np.asarray(system.centre)
    U = np.zeros((system.n_bodies, system.dpb))
    U[:, 0] = translation[0] - angle * c[:, 1]
    U[:, 1] = translation[1] + angle * c[:, 0]
    if system.dpb == 3:
        U[:, 2] = angle
    return U


def test_rigid_translation_and_rotation_give_zero_contact_forces():
    packing, topo, system = random_with_platens(120, seed=4)
    params = jd.spfc_params(system, 1e9, 3e8)
    for translation, angle in [((1e-3, -2e-3), 0.0), ((0.0, 0.0), 1e-3), ((1e-3, 5e-4), -2e-3)]:
        U = _rigid_motion(system, translation, angle)
        F = system.contact_forces(jnp.asarray(U), params)
        assert float(jnp.abs(F).max()) < 1e-12 * 1e9 * 1e-3  # measured: ~1e-10 N vs 1e6 N scale
        # prescribing the same motion on the walls moves the disks rigidly
        sol = solve(system, jd.spfc_params(system, 1e9, 3e8, prescribed=U))
        assert np.allclose(sol.displacement, U, rtol=0, atol=1e-14)
        assert float(jnp.abs(sol.contact_force).max()) < 1e-3  # N, vs kn * |u| = 1e6 N


def test_without_rotations_rigid_rotation_strains_tangential_springs():
    # docs/theory.md, "Corrections to the paper": 2 DOF per disk breaks rotation invariance when k_t > 0
    _, topo, system = random_with_platens(80, seed=2, rotations=False)
    U = jnp.asarray(_rigid_motion(system, (0.0, 0.0), 1e-3))
    F_t = system.contact_forces(U, jd.spfc_params(system, 1.0, 0.5))
    F_0 = system.contact_forces(U, jd.spfc_params(system, 1.0, 0.0))
    assert float(jnp.abs(F_t[:, 1]).max()) > 1e-4  # r * phi * k_t ~ 5e-4
    # with k_t = 0 only the walls notice: they translate but cannot rotate without phi
    assert float(jnp.abs(F_0[~topo.is_wall_contact]).max()) < 1e-15


@pytest.mark.parametrize("rotations", [True, False])
def test_residual_and_reaction_balance_with_loads_and_gravity(rotations):
    packing, topo, system = random_with_platens(150, seed=6, rotations=rotations)
    rng = np.random.default_rng(0)
    load = np.zeros((system.n_bodies, system.dpb))
    load[: packing.n, :2] = rng.normal(size=(packing.n, 2))
    if rotations:
        load[: packing.n, 2] = 0.3 * rng.normal(size=packing.n)
    eigen = 0.1 * rng.normal(size=(topo.n_contacts, 2))
    params = jd.spfc_params(system, 2.0e3, 7.0e2, load=load, eigen=eigen, body_force=[0.0, -2.5])
    sol = solve(system, params)
    assert float(sol.residual) <= 1e-10  # measured ~1e-15
    # global balance: applied forces + gravity + support reactions = 0
    weight = np.array([0.0, -2.5]) * np.pi * np.sum(packing.r**2)
    total = load[:, :2].sum(axis=0) + weight + np.asarray(sol.reaction)[:, :2].sum(axis=0)
    assert np.linalg.norm(total) < 1e-10 * np.abs(load).sum()
    # free DOFs carry no reaction; eigenforces are self-equilibrated
    assert np.all(np.asarray(sol.reaction)[: packing.n] == 0.0)
    # per-disk balance from the contact forces themselves (eq. 19)
    imbalance = np.asarray(system.generalised_forces(sol.contact_force) - system.external_forces(params))
    assert np.abs(imbalance[: packing.n]).max() < 1e-10 * np.abs(load).max()


def test_moment_balance_about_origin():
    packing, topo, system = lattice_with_platens(6, 5)
    load = np.zeros((system.n_bodies, 3))
    load[7] = [2.0, -1.0, 0.5]
    load[20] = [-1.0, 0.0, -0.2]
    sol = solve(system, jd.spfc_params(system, 1.0, 0.4, load=load))
    c, R = np.asarray(system.centre), np.asarray(sol.reaction)
    f = load + R
    moment = np.sum(c[:, 0] * f[:, 1] - c[:, 1] * f[:, 0] + f[:, 2])
    assert abs(moment) < 1e-12


def test_fig3_three_disks_on_a_support_under_weight():
    # Fig. 3: two disks on a floor, a third resting on both; weight only.
    r = 1.0
    packing = jd.Packing([[-1.0, 0.0], [1.0, 0.0], [0.0, np.sqrt(3.0)]], [r, r, r])
    floor = jd.Wall((0.0, -1.0), (0.0, 1.0), "floor")
    topo = jd.detect_contacts(packing, [floor])
    assert topo.n_contacts == 5
    system = jd.spfc_system(topo)
    params = jd.spfc_params(system, 1.0e6, 0.0 + 2.0e5, body_force=[0.0, -1.0 / np.pi])  # weight 1 per disk
    sol = solve(system, params)
    R = np.asarray(sol.reaction)
    assert R[3, 1] == pytest.approx(3.0, rel=1e-12)  # floor carries all three weights
    assert abs(R[3, 0]) < 1e-12
    F = np.asarray(sol.contact_force)
    upper = (topo.j == 2) & (topo.i < 2)
    # the top disk hangs on its two supports symmetrically: vertical parts sum to its weight
    vertical = np.sum(-F[upper, 0] * topo.normal[upper, 1] - F[upper, 1] * (topo.normal[upper, 0]))
    assert vertical == pytest.approx(1.0, rel=1e-10)
    assert F[upper, 0][0] == pytest.approx(F[upper, 0][1], rel=1e-10)


@pytest.mark.parametrize("method", ["cg", "cholesky"])
def test_backends_agree_with_klu(method):
    packing, topo, system = random_with_platens(150, seed=8)
    params = compression(system, kn=1e9, kt=2.5e8)
    direct = solve(system, params, method="direct")
    other = solve(system, params, method=method)
    assert relative_error(other.displacement, direct.displacement) < 1e-9  # measured: cg 1e-12, cholesky 1e-15
    assert float(other.residual) < 1e-9


def test_krylov_that_cannot_converge_is_reported():
    packing, topo, system = random_with_platens(150, seed=8)
    params = compression(system)
    sol = solve_static(system, params, method="cg", maxiter=3)
    assert float(sol.residual) > 1e-3
    with pytest.raises(jd.errors.SingularAssemblyError, match="did not converge"):
        solve(system, params, method="cg", maxiter=3)


def test_padded_topology_gives_the_same_answer():
    packing, topo, system = lattice_with_platens(5, 4)
    padded = jd.spfc_system(topo.padded(topo.n_contacts + 9))
    a = solve(system, compression(system))
    b = solve(padded, compression(padded))
    assert np.allclose(a.displacement, b.displacement, rtol=0, atol=1e-15)
    assert np.all(np.asarray(b.contact_force)[topo.n_contacts:] == 0.0)
