"""The solver layer on its own: non-symmetric systems (as FHEM will need), batching, dispatch."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.sparse.linalg as spla
from helpers import central_difference, lattice_with_platens, relative_error

from jaxdem.solve import build_pattern, linear_solve


@pytest.fixture(scope="module")
def nonsymmetric():
    """A diagonally dominant non-symmetric matrix on a random block pattern."""
    rng = np.random.default_rng(4)
    n, m = 40, 4
    dofs = np.stack([rng.choice(n, m, replace=False) for _ in range(60)])
    pattern = build_pattern(dofs, n)
    values = rng.normal(size=pattern.nnz)
    values = np.where(np.asarray(pattern.rows) == np.asarray(pattern.cols), 20.0 + np.abs(values), values)
    return pattern, jnp.asarray(values), jnp.asarray(rng.normal(size=n))


def test_direct_solve_of_a_nonsymmetric_matrix_matches_superlu(nonsymmetric):
    pattern, values, rhs = nonsymmetric
    A = pattern.to_scipy(values)
    assert spla.norm(A - A.T) > 1.0
    x = linear_solve(pattern, values, rhs, "direct", symmetric=False)
    assert relative_error(x, spla.spsolve(A, np.asarray(rhs))) < 1e-13


def test_nonsymmetric_gradient_is_the_transposed_adjoint(nonsymmetric):
    pattern, values, rhs = nonsymmetric
    w = jnp.linspace(-1.0, 1.0, pattern.n)

    def f(v):
        return jnp.dot(w, linear_solve(pattern, v, rhs, "auto", symmetric=False))

    g = jax.grad(f)(values)
    fd = central_difference(jax.jit(f), np.asarray(values), 1e-6)
    assert relative_error(g, fd) < 1e-7  # measured ~1e-10
    # closed form: dJ/dA_rc = -lambda_r x_c with A^T lambda = w
    A = pattern.to_scipy(values)
    lam = spla.spsolve(A.T.tocsc(), np.asarray(w))
    x = spla.spsolve(A, np.asarray(rhs))
    assert relative_error(g, -lam[np.asarray(pattern.rows)] * x[np.asarray(pattern.cols)]) < 1e-12


@pytest.mark.parametrize("method", ["cholesky", "cg"])
def test_symmetric_only_backends_refuse_nonsymmetric_systems(nonsymmetric, method):
    pattern, values, rhs = nonsymmetric
    with pytest.raises(ValueError, match="needs a symmetric matrix"):
        linear_solve(pattern, values, rhs, method, symmetric=False)


def test_unknown_method_is_named(nonsymmetric):
    pattern, values, rhs = nonsymmetric
    with pytest.raises(ValueError, match="unknown linear solver 'lu'"):
        linear_solve(pattern, values, rhs, "lu")


@pytest.mark.parametrize("method", ["cholesky", "direct", "cg"])
def test_vmap_over_matrices_and_right_hand_sides(method):
    _, _, system = lattice_with_platens(4, 3)
    pattern = system.pattern
    k = jnp.ones((system.n_contacts, 2)).at[:, 1].set(0.5)
    values = pattern.assemble(system.stiffness_blocks(k))
    values = values + jnp.zeros_like(values).at[pattern.diag].set(1.0)  # make it SPD without supports
    batch_v = jnp.stack([values, 2.0 * values, 3.0 * values])
    batch_b = jnp.stack([jnp.ones(pattern.n), jnp.arange(pattern.n, dtype=float), -jnp.ones(pattern.n)])
    batched = jax.vmap(lambda v, b: linear_solve(pattern, v, b, method))(batch_v, batch_b)
    looped = jnp.stack([linear_solve(pattern, v, b, method) for v, b in zip(batch_v, batch_b)])
    assert relative_error(batched, looped) < 1e-10
    assert relative_error(pattern.matvec(batch_v[1], batched[1]), batch_b[1]) < 1e-10


SIDE_BY_SIDE = """
import jax, jax.numpy as jnp, numpy as np
jax.config.update("jax_enable_x64", True)
import jaxdem as jd
from calibration.lab.material import Material
cells = [Material().periodic_cell(seed)[0] for seed in range(8)]
def mean(x):
    return jnp.mean(jnp.stack([jnp.stack(jd.periodic_moduli(c, x[0], x[1])[:2]) for c in cells]), axis=0)
x = jnp.array([8.7e10, 3e10])
jacobian = jax.jit(lambda x: jax.vmap(jax.vjp(mean, x)[1])(jnp.eye(2))[0])(x)
forward = jax.jit(mean)
for k in range(2):
    h = 1e-6 * x[k]
    fd = (forward(x.at[k].add(h)) - forward(x.at[k].add(-h))) / (2 * h)
    assert np.allclose(jacobian[:, k], fd, rtol=1e-6), (jacobian, fd)
print("ok")
"""


@pytest.mark.slow
def test_independent_cholesky_solves_in_one_program_do_not_deadlock():
    """The Jacobian of the mean moduli of eight periodic cells (the main job's elastic
    ensemble) in one jitted program: XLA runs the eight CHOLMOD callbacks on several
    threads at once. A callback that touched a JAX array while holding the solver lock
    deadlocked there (measured: no answer in 150 s; now 18 s, the Jacobian matching
    central differences to 1e-6). Run in a subprocess, so that a hang fails this test
    instead of stalling the suite."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", SIDE_BY_SIDE], capture_output=True, text=True, timeout=240)
    assert done.returncode == 0 and done.stdout.strip().endswith("ok"), done.stderr[-2000:]
