"""The VEM hexagon: exact patch test and rigid modes on the BEM hexagon's DOFs."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import central_difference, relative_error

from jaxdem.elements import hexagon_boundary, vem_hexagon_stiffness
from jaxdem.errors import InvalidParameterError


def _uniform_stress_case(n, nu, orientation="flat", plane="strain"):
    boundary = hexagon_boundary(n, orientation)
    eps = np.array([[0.7, -0.4], [-0.4, 0.2]])
    nu_k = nu if plane == "strain" else nu / (1 + nu)
    lam = 2 * nu_k / (1 - 2 * nu_k)  # mu = 1
    sigma = lam * np.trace(eps) * np.eye(2) + 2 * eps
    K = np.asarray(vem_hexagon_stiffness(2 * (1 + nu), nu, 1.0, n=n, orientation=orientation, plane=plane))
    return boundary, K, (boundary.nodes @ eps.T).ravel(), (boundary.normals @ sigma.T).ravel()


@pytest.mark.parametrize("n", [1, 2, 4])
@pytest.mark.parametrize("orientation", ["flat", "pointy"])
@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_patch_test_is_exact(n, orientation, plane):
    _, K, u, p = _uniform_stress_case(n, 0.3, orientation, plane)
    assert relative_error(K @ u, p) < 1e-13  # measured 2e-16


@pytest.mark.parametrize("n", [1, 3])
def test_rigid_modes_symmetry_and_equilibrium(n):
    boundary, K, _, _ = _uniform_stress_case(n, 0.25)
    lengths = np.repeat(boundary.lengths, 2)
    K_force = lengths[:, None] * K  # nodal forces per displacement
    x, y = boundary.nodes[:, 0], boundary.nodes[:, 1]
    rigid = [np.tile([1.0, 0.0], 6 * n), np.tile([0.0, 1.0], 6 * n), np.stack([-y, x], 1).ravel()]
    for mode in rigid:
        assert np.abs(K_force @ mode).max() < 1e-14 * np.abs(K_force).max()
    assert np.abs(K_force - K_force.T).max() < 1e-14 * np.abs(K_force).max()
    eig = np.linalg.eigvalsh(K_force)
    assert np.all(eig[:3] < 1e-13 * eig[-1]) and eig[3] > 1e-3 * eig[-1]  # exactly three zero modes
    f = K_force @ np.random.default_rng(0).normal(size=12 * n)  # any displacement: self-equilibrated forces
    fx, fy = f[0::2], f[1::2]
    assert abs(fx.sum()) + abs(fy.sum()) + abs(np.sum(x * fy - y * fx)) < 1e-13 * np.abs(f).max()


def test_stabilisation_scale_leaves_the_patch_test_alone():
    boundary, _, u, p = _uniform_stress_case(1, 0.2)
    for tau in (0.1, 1.0, 10.0):
        K = np.asarray(vem_hexagon_stiffness(2.4, 0.2, 1.0, tau=tau))
        assert relative_error(K @ u, p) < 1e-13


def test_gradients_and_scale():
    u = np.random.default_rng(3).normal(size=12)

    def energy(x):
        E, nu, a, tau = x
        return jnp.dot(u, vem_hexagon_stiffness(E, nu, a, tau=tau) @ u)

    x = np.array([3.0, 0.21, 0.7, 0.8])
    assert relative_error(jax.grad(energy)(jnp.asarray(x)), central_difference(energy, x, 1e-6)) < 1e-8
    K1 = np.asarray(vem_hexagon_stiffness(69e9, 0.25, 1.0))
    assert relative_error(np.asarray(vem_hexagon_stiffness(69e9, 0.25, 1e-3)) * 1e-3, K1) < 1e-14


def test_bad_constants():
    with pytest.raises(InvalidParameterError, match="outside"):
        vem_hexagon_stiffness(1.0, 0.5, 1.0)
