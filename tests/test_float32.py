"""float32 systems: accuracy against float64, measured, and the backends that support it."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import compression, random_with_platens, relative_error

import jaxdem as jd
from jaxdem.solve import solve, solve_static


@pytest.fixture(scope="module")
def pair():
    packing, topo, system64 = random_with_platens(150, seed=8)
    return topo, system64, jd.spfc_system(topo, dtype=jnp.float32)


@pytest.mark.parametrize("method", [pytest.param("cholesky", marks=pytest.mark.slow), "cg"])
def test_float32_solution_and_gradient_against_float64(pair, method):
    topo, s64, s32 = pair
    ref = solve(s64, compression(s64, kn=1e9, kt=2.5e8))
    sol = solve(s32, compression(s32, kn=1e9, kt=2.5e8), method)
    assert sol.displacement.dtype == jnp.float32
    assert float(sol.residual) < 1e-5  # measured 5e-7 (cholesky), 2e-6 (cg)
    assert relative_error(sol.displacement, ref.displacement) < 1e-4  # measured ~1e-6
    assert relative_error(sol.contact_force, ref.contact_force) < 1e-4

    def gauge(system, kn):
        return jnp.sum(solve_static(system, compression(system, kn=kn, kt=2.5e8), method).displacement[:, 1])

    g64 = jax.grad(lambda kn: gauge(s64, kn))(jnp.full(topo.n_contacts, 1e9))
    g32 = jax.grad(lambda kn: gauge(s32, kn))(jnp.full(topo.n_contacts, 1e9, dtype=jnp.float32))
    assert relative_error(g32, g64) < 1e-3  # measured ~1e-5


def test_klu_is_float64_only(pair):
    _, _, s32 = pair
    with pytest.raises(ValueError, match="float64 only"):
        solve_static(s32, compression(s32), "direct")
    with pytest.raises(ValueError, match="float32 or float64"):
        jd.spfc_system(pair[0], dtype=np.int32)
