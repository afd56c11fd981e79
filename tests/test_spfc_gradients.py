"""Reverse-mode gradients (adjoint solve) against central differences; vmap against a loop."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import central_difference, lattice_with_platens, relative_error

import jaxdem as jd
from jaxdem.solve import solve_static

GRAD_TOL = 1e-6  # issue requirement; measured 1e-9 .. 1e-11


@pytest.fixture(scope="module")
def setup():
    packing, topo, system = lattice_with_platens(5, 4)
    rng = np.random.default_rng(1)
    load = np.zeros((system.n_bodies, 3))
    load[: packing.n] = rng.normal(size=(packing.n, 3)) * [1.0, 1.0, 0.3]
    prescribed = np.zeros((system.n_bodies, 3))
    prescribed[-1] = [2e-3, -1e-3, 1e-4]  # top platen slides, settles and tilts
    eigen = 0.05 * rng.normal(size=(topo.n_contacts, 2))
    kn = 1.0 + 0.2 * rng.random(topo.n_contacts)
    kt = 0.4 + 0.1 * rng.random(topo.n_contacts)
    return system, dict(kn=kn, kt=kt, load=load, prescribed=prescribed, eigen=eigen)


def _gauge(system, method="direct", **p):
    """A 'gauge reading': a weighted sum of disk displacements and rotations."""
    weights = jnp.linspace(-1.0, 2.0, system.n_bodies * 3).reshape(system.n_bodies, 3)

    def f(**changes):
        params = jd.spfc_params(system, **{**p, **changes})
        return jnp.sum(weights * solve_static(system, params, method).displacement)

    return f


@pytest.mark.parametrize("method", ["cholesky", "direct"])
@pytest.mark.parametrize("name", ["kn", "kt", "load", "prescribed", "eigen"])
def test_gradient_per_entry_matches_central_differences(setup, name, method):
    system, p = setup
    f = _gauge(system, method, **p)
    grad = jax.jit(jax.grad(lambda v: f(**{name: v})))(jnp.asarray(p[name]))
    fd = central_difference(jax.jit(lambda v: f(**{name: v})), p[name], 1e-5)
    assert relative_error(grad, fd) < GRAD_TOL


@pytest.mark.parametrize("name", ["kn", "kt"])
def test_gradient_wrt_scalar_stiffness(setup, name):
    system, p = setup
    f = _gauge(system, **p)
    g = jax.grad(lambda v: f(**{name: v}))(1.3)
    fd = central_difference(lambda v: f(**{name: v}), 1.3, 1e-5)
    assert float(g) == pytest.approx(float(fd), rel=GRAD_TOL)
    # a uniform stiffness scale: d/ds u(s kn, s kt) = -u / s for loads (not for prescribed motion)
    no_presc = {**p, "prescribed": np.zeros_like(p["prescribed"]), "eigen": None}
    h = _gauge(system, **no_presc)
    s_grad = jax.grad(lambda s: h(kn=s * p["kn"], kt=s * p["kt"]))(1.0)
    assert float(s_grad) == pytest.approx(-float(h()), rel=1e-10)


@pytest.mark.parametrize("method", ["cg", "cholesky"])
def test_gradient_of_each_backend_matches_klu(setup, method):
    system, p = setup
    g_direct = jax.grad(lambda v: _gauge(system, "direct", **p)(kn=v))(jnp.asarray(p["kn"]))
    g = jax.grad(lambda v: _gauge(system, method, **p)(kn=v))(jnp.asarray(p["kn"]))
    assert relative_error(g, g_direct) < 1e-8  # measured: cholesky 1e-15, cg 1e-11


def test_forward_mode_equals_reverse_mode(setup):
    system, p = setup

    def gauges(kt):
        params = jd.spfc_params(system, **{**p, "kt": kt})
        return solve_static(system, params, "cholesky").displacement[:4].reshape(-1)

    kt = jnp.asarray(p["kt"])
    assert relative_error(jax.jacfwd(gauges)(kt), jax.jacrev(gauges)(kt)) < 1e-12


def test_cholesky_gradient_reuses_the_forward_factor(setup, monkeypatch):
    from jaxdem.linalg import cholesky

    system, p = setup
    calls = []
    factor = cholesky._factor
    monkeypatch.setattr(cholesky, "_factor", lambda *a: calls.append(1) or factor(*a))
    cholesky.clear_cache()
    jax.grad(lambda v: _gauge(system, "cholesky", **p)(kn=v))(jnp.asarray(p["kn"]) * 1.01)
    assert len(calls) == 1  # forward and adjoint share one factorisation


def test_vmap_over_stiffness_batch_equals_python_loop(setup):
    system, p = setup
    base = jd.spfc_params(system, **p)
    scales = jnp.array([0.5, 1.0, 2.0, 7.0])

    def run(s):
        params = jd.spfc_params(system, kn=base.kn * s, kt=base.kt / s, load=base.load,
                                prescribed=base.prescribed, eigen=base.eigen)
        return solve_static(system, params).displacement

    batched = jax.jit(jax.vmap(run))(scales)
    looped = jnp.stack([jax.jit(run)(s) for s in scales])
    assert np.allclose(batched, looped, rtol=0, atol=1e-13 * float(jnp.abs(looped).max()))
    # and the gradient vmaps too
    grads = jax.vmap(jax.grad(lambda s: jnp.sum(run(s))))(scales)
    assert relative_error(grads[1], jax.grad(lambda s: jnp.sum(run(s)))(1.0)) < 1e-12
