"""Algebraic multigrid (``method="amg"`` on the host, ``"amg_jax"`` in JAX) against CHOLMOD.

Exactness: the AMG answer equals the direct one to the tolerance its residual check
stands for (measured below), gradients match central differences and the CHOLMOD
adjoint, ``vmap`` equals a loop; robustness: ill-conditioned and nearly broken
assemblies either converge or come back as NaN / SingularAssemblyError, never as a
quiet wrong answer.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from cantilever import fhem_cantilever
from helpers import central_difference, compression, lattice_with_platens, random_with_platens, relative_error

import jaxdem as jd
from jaxdem.errors import InvalidParameterError, SingularAssemblyError
from jaxdem.linalg import amg, linear
from jaxdem.models.fhem import fhem_params
from jaxdem.solve import attach_amg, solve, solve_static
from jaxdem.solve.fhem_static import solve_fhem, solve_fhem_static

solve_jit = jax.jit(solve_static, static_argnames="method")


@pytest.fixture(autouse=True)
def fresh_hierarchies():
    amg.clear_cache()
    yield


@pytest.mark.parametrize("rotations", [True, False])
@pytest.mark.parametrize("method", ["amg", "amg_jax"])
def test_amg_equals_cholmod_on_a_random_packing(rotations, method):
    _, _, system = random_with_platens(150, 6, rotations=rotations)
    params = compression(system, kn=1e9, kt=3e8)
    ref = solve_jit(system, params, method="cholesky")
    if method == "amg_jax":
        system = attach_amg(system, params)
    sol = solve_jit(system, params, method=method)
    # tol 1e-10 on the relative residual; measured 2e-10 (amg) and 3e-10 (amg_jax) on the displacements
    assert relative_error(sol.displacement, ref.displacement) < 3e-9
    assert float(sol.residual) < 1e-9
    assert relative_error(sol.contact_force, ref.contact_force) < 3e-9


@pytest.mark.slow
def test_amg_serves_symmetric_fhem_cells():
    system, params, gauge = fhem_cantilever(2, "trefftz")
    ref = solve_fhem_static(system, params, "cholesky")
    sol = solve_fhem(system, params, "amg")
    # the penalty makes cond ~1e10: CG stops at the backward error 1e-13 (FHEM's own
    # residual 1e-16); the displacements differ by 7e-8 (amg) from CHOLMOD's
    assert float(sol.residual) < 1e-14
    assert relative_error(sol.displacement, ref.displacement) < 1e-6
    attached = attach_amg(system, params)
    sol = jax.jit(solve_fhem_static, static_argnums=2)(attached, params, "amg_jax")
    assert float(sol.residual) < 1e-14
    assert relative_error(sol.displacement, ref.displacement) < 1e-6


@pytest.mark.parametrize("method", ["amg", "amg_jax"])
def test_gradient_matches_central_differences_and_the_cholmod_adjoint(method):
    _, _, system = lattice_with_platens(6, 5)
    params = compression(system, kn=2.0, kt=0.7)
    if method == "amg_jax":
        system = attach_amg(system, params)
    w = jnp.linspace(-1.0, 1.0, system.n_dof).reshape(system.n_bodies, system.dpb)

    def gauge(theta, m=method):
        p = jd.spfc_params(system, theta[0], theta[1], prescribed=params.prescribed)
        return jnp.sum(w * solve_static(system, p, m).displacement)

    theta = jnp.array([2.0, 0.7])
    g = jax.jit(jax.grad(gauge))(theta)
    fd = central_difference(jax.jit(gauge), np.asarray(theta), 1e-4)
    assert relative_error(g, fd) < 1e-6  # measured 2e-9 (differences at step 1e-4)
    ref = jax.grad(lambda t: gauge(t, "cholesky"))(theta)
    assert relative_error(g, ref) < 1e-8  # measured 1e-10


def test_vmap_over_stiffness_fields_equals_a_loop_on_one_hierarchy():
    _, _, system = random_with_platens(120, 3)
    params = compression(system)
    rng = np.random.default_rng(0)
    kn = jnp.asarray(rng.uniform(0.5, 1.5, (4, system.n_contacts)))
    run = jax.jit(jax.vmap(lambda k: solve_static(system, jd.spfc_params(system, k, 0.4, prescribed=params.prescribed),
                                                   "amg").displacement))
    batched = run(kn)
    assert amg.stats["setups"] == 1 and amg.stats["reused"] == 3  # one hierarchy for all four fields
    for k, u in zip(kn, batched):
        p = jd.spfc_params(system, k, 0.4, prescribed=params.prescribed)
        assert relative_error(u, solve_jit(system, p, method="cholesky").displacement) < 3e-9


def test_a_changed_stiffness_reuses_the_hierarchy_until_it_stops_serving():
    """Reuse while PCG needs at most REBUILD_FACTOR x the set-up iterations (+ slack);
    a k_t / k_n moved by six orders makes the old hierarchy too weak: new set-up."""
    _, _, system = random_with_platens(150, 8)
    params = compression(system)
    solve_jit(system, params, method="amg")
    first = amg.stats["iterations"]
    solve_jit(system, compression(system, kn=1.3, kt=0.45), method="amg")
    assert amg.stats["setups"] == 1 and amg.stats["reused"] == 1
    assert amg.stats["iterations"] <= amg.REBUILD_FACTOR * first + amg.REBUILD_SLACK
    stiff = compression(system, kn=1.0, kt=1e-6)
    sol = solve_jit(system, stiff, method="amg")
    ref = solve_jit(system, stiff, method="cholesky")
    assert amg.stats["setups"] == 2
    assert relative_error(sol.displacement, ref.displacement) < 1e-6


@pytest.mark.parametrize("ratio", [1e-6, 1e6])
def test_extreme_stiffness_ratios_converge_or_say_so(ratio):
    _, _, system = random_with_platens(120, 4)
    params = compression(system, kn=1.0, kt=ratio)
    ref = solve_jit(system, params, method="cholesky")
    try:
        sol = solve(system, params, method="amg")
    except SingularAssemblyError as err:  # the honest outcome when it does not converge
        assert "Krylov solver did not converge" in str(err)
        return
    # measured: both ratios converge; the displacement error is 1e-7 at 1e-6 (cond ~1e9) and 1e-9 at 1e6
    assert relative_error(sol.displacement, ref.displacement) < 1e-5


def test_a_nearly_broken_assembly_is_solved_or_refused():
    """90 % of the bonds at 1e-9 of their stiffness: the assembly hangs by a thread."""
    _, _, system = random_with_platens(150, 6)
    rng = np.random.default_rng(1)
    kn = np.where(rng.uniform(size=system.n_contacts) < 0.9, 1e-9, 1.0)
    params = compression(system, kn=kn, kt=0.4 * kn)
    ref = solve_jit(system, params, method="cholesky")
    try:
        sol = solve(system, params, method="amg")
    except SingularAssemblyError:
        return
    assert relative_error(sol.contact_force, ref.contact_force) < 1e-4


def test_an_ill_conditioned_solve_says_so(monkeypatch):
    """Past ILL_CONDITIONED_ITERATIONS the host path warns that its displacements may be
    less accurate than its residual (measured on an 8 295-DOF random packing with half
    the bonds at 1e-9: 829 iterations, residual 9e-10, displacements 2.5e-2 off)."""
    _, _, system = random_with_platens(150, 6)
    params = compression(system, kn=1.0, kt=1e-6)
    monkeypatch.setattr(amg, "ILL_CONDITIONED_ITERATIONS", 0)
    with pytest.warns(amg.IllConditionedWarning, match="ill-conditioned"):
        jax.block_until_ready(solve_jit(system, params, method="amg"))


def test_a_singular_matrix_comes_back_as_nan_not_as_an_answer():
    _, _, system = lattice_with_platens(5, 4)
    values = system.pattern.assemble(system.stiffness_blocks(jnp.ones((system.n_contacts, 2))))  # no supports
    x = linear.linear_solve(system.pattern, values, jnp.ones(system.n_dof), "amg")
    assert np.isnan(np.asarray(x)).all() and amg.stats["failed"] == 1


def test_penalty_fhem_at_the_largest_penalty_is_exact_or_refused():
    system, params, _ = fhem_cantilever(2, "trefftz")
    stiff = fhem_params(system, params.E, params.nu, alpha=1e6, load=params.load)
    ref = solve_fhem_static(system, stiff, "cholesky")
    try:
        sol = solve_fhem(system, stiff, "amg")
    except SingularAssemblyError:
        return
    assert relative_error(sol.displacement, ref.displacement) < 1e-6  # measured 2e-9


def test_auto_picks_the_cheaper_solver_by_the_cost_model(monkeypatch):
    _, _, system = lattice_with_platens(6, 5)
    pattern = system.pattern
    cost = linear.predicted_seconds(pattern)
    assert cost["cholesky"] < cost["amg"] and linear.default_method(True, pattern) == "cholesky"
    for family in linear.COST_MODEL.values():  # the crossover of every family lies between 1e3 and 1e6 DOF
        (ac, pc), (aa, pa) = family["cholesky"], family["amg"]
        assert 1e3 < (aa / ac) ** (1.0 / (pc - pa)) < 1e6
    cheap = {k: dict(v, amg=(1e-12, 1.0)) for k, v in linear.COST_MODEL.items()}
    monkeypatch.setattr(linear, "COST_MODEL", cheap)
    assert linear.default_method(True, pattern) == "amg"
    assert linear.default_method(False, pattern) == "direct"
    assert linear.default_method(True, eqx.tree_at(lambda p: p.near_null, pattern, None)) == "cholesky"


def test_amg_jax_without_a_hierarchy_is_refused():
    _, _, system = lattice_with_platens(4, 3)
    with pytest.raises(InvalidParameterError, match="attach_amg"):
        solve_static(system, compression(system), "amg_jax")


def test_float32_solves_to_its_tolerance():
    _, topo, _ = random_with_platens(120, 3)
    ref_system = jd.spfc_system(topo)
    system = jd.spfc_system(topo, dtype=jnp.float32)
    ref = solve_jit(ref_system, compression(ref_system), method="cholesky")
    sol = solve_jit(system, compression(system), method="amg")
    assert sol.displacement.dtype == jnp.float32
    assert relative_error(sol.displacement, ref.displacement) < 1e-4  # measured 2e-6


@pytest.mark.parametrize("linear", ["cholesky", "amg"])
def test_secant_increments_on_symmetric_solvers_equal_klu(linear):
    """The paper's secant iteration (hard law) on a cracking Brazilian disc: its secant
    stiffness is SPD, so CHOLMOD and AMG serve; same cracks, displacements within 1e-7."""
    import equinox as eqx
    from fracture_cases import spfc_brazilian

    from jaxdem.solve.incremental import run_spfc

    system, law, path, _, _ = spfc_brazilian(11, steps=20, squeeze=8e-3 * 11)
    hard = eqx.tree_at(lambda p: p.width, law, jnp.asarray(0.0))
    ref = run_spfc(system, hard, path, solver="secant")
    run = run_spfc(system, hard, path, solver="secant", linear=linear)
    assert bool(np.asarray(run.converged).all()) and bool(np.asarray(ref.converged).all())
    np.testing.assert_array_equal(np.asarray(run.intact) > 0.5, np.asarray(ref.intact) > 0.5)
    assert np.abs(np.asarray(run.U - ref.U)).max() < 1e-7 * np.abs(np.asarray(ref.U)).max()  # measured 3e-11


def test_a_non_symmetric_matrix_is_solved_by_gmres_with_its_adjoint():
    """A Newton tangent with friction is non-symmetric: ``"amg"`` solves it by GMRES on
    the hierarchy of its symmetric part; the solve, the transposed solve and the gradient
    (through the transposed system) equal KLU's."""
    _, _, system = random_with_platens(150, 6)
    params = compression(system, kn=1e9, kt=3e8)
    values = jd.solve.static.reduce_to_free(system.pattern, jd.solve.static.scaled_problem(system, params).values,
                                            system.free)
    skew = 0.2 * jnp.sin(jnp.arange(values.size) * 0.7)  # a non-symmetric change of 20 % at most, on the same pattern
    rhs = jnp.cos(jnp.arange(system.n_dof) * 0.3)

    def solve_with(method, scale, transpose=False):
        return linear.linear_solve(system.pattern, values * (1.0 + scale * skew), rhs, method, symmetric=False,
                                   transpose=transpose)

    for transpose in (False, True):
        ref = solve_with("direct", 1.0, transpose)
        x = solve_with("amg", 1.0, transpose)
        assert relative_error(x, ref) < 1e-8  # measured 9e-12 (both)
    w = jnp.linspace(-1.0, 1.0, system.n_dof)
    grad = jax.grad(lambda a: jnp.sum(w * solve_with("amg", a)))(1.0)
    ref = jax.grad(lambda a: jnp.sum(w * solve_with("direct", a)))(1.0)
    assert abs(float(grad - ref)) < 1e-7 * abs(float(ref))  # measured 1e-12


@pytest.mark.slow
def test_newton_increments_on_amg_equal_klu():
    """Newton with the smoothed law (tangent predictor, Newton and the adjoint all on
    AMG's GMRES) on a cracking Brazilian disc: same path as KLU, and the same gradient
    of the peak load in the bond strength."""
    import equinox as eqx
    from fracture_cases import spfc_brazilian

    from jaxdem.solve.incremental import run_spfc

    system, law, path, _, _ = spfc_brazilian(7, steps=8, squeeze=6e-3 * 7, width=0.05)

    def peak(tensile, linear):
        res = run_spfc(system, eqx.tree_at(lambda p: p.tensile, law, tensile), path, linear=linear)
        return jnp.max(jnp.abs(res.reaction[..., 1]).sum(axis=-1)), res

    (p_amg, run), g_amg = jax.value_and_grad(peak, has_aux=True)(law.tensile, "amg")
    (p_klu, ref), g_klu = jax.value_and_grad(peak, has_aux=True)(law.tensile, "direct")
    assert bool(np.asarray(run.converged).all()) and bool(np.asarray(ref.converged).all())
    assert int(np.asarray(ref.intact < 0.5).sum()) > 0  # it cracks
    # Newton converges past its tolerance on both: measured 5e-16
    assert np.abs(np.asarray(run.U - ref.U)).max() < 1e-7 * np.abs(np.asarray(ref.U)).max()
    assert amg.stats["setups"] <= amg.stats["solves"] // 5  # measured 1 set-up for 91 solves, 42 cracks
    assert relative_error(g_amg, g_klu) < 1e-6  # measured 2e-9


def test_patterns_that_share_the_hashed_sample_are_told_apart():
    """The pattern cache hashes a sample of the indices; a pattern that agrees with a cached
    one on the sample but not elsewhere must get its own CSR layout."""
    n = 3 * amg.PATTERN_SAMPLE
    rows = np.arange(n, dtype=np.int32)
    A = amg._entry(n, rows, rows)
    cols = rows.copy()
    cols[1], cols[2] = 2, 1  # off the sample (every PATTERN_SAMPLE-th index)
    B = amg._entry(n, rows, cols)
    assert B is not A and np.array_equal(B["indices"], cols)
    assert amg._entry(n, rows, rows) is not B
