"""One static equilibrium solve of a linear assembly (paper eq. 19).

``solve_static(system, params)`` is a pure function: jit it, ``jax.grad`` through
it (one adjoint solve), ``jax.vmap`` it over parameter batches. Prescribed DOFs
keep their rows and columns in the fixed pattern: their couplings are moved to
the right-hand side and a unit pivot is put on their diagonal, so the matrix
shape never changes.

Scaling: the system is solved for ``u / L`` and ``phi`` with forces divided by
``k_ref L`` (moments by ``k_ref L^2``), ``L`` the system's length scale and
``k_ref`` the mean active normal stiffness. Scaling stiffnesses and loads by any
factor, or all lengths, changes nothing but round-off.

:func:`solve` is the checked front end used by scenes and the CLI: it validates
the parameters, rejects assemblies with unconstrained rigid-body modes before
solving and turns a failed solve into :class:`~jaxdem.errors.SingularAssemblyError`.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from jaxdem.errors import SingularAssemblyError, is_traced
from jaxdem.linalg.linear import default_method, linear_solve
from jaxdem.models.checks import check_params, check_supports
from jaxdem.models.spfc import SPFCParams, SPFCSystem, solver_units

# relative equilibrium residual above which :func:`solve` refuses the answer, per dtype
RESIDUAL_TOL = {"float64": 1e-8, "float32": 1e-3}


class StaticSolution(eqx.Module):
    """Result of a static solve (user units).

    - `displacement`: ``(n_bodies, dpb)`` ``(u_x, u_y[, phi])`` of every body.
    - `contact_force`: ``(nc, 2)`` ``(N, Q)``, tension positive.
    - `reaction`: ``(n_bodies, dpb)`` force (and moment) that the supports apply on
      each body at its prescribed DOFs; zero on free DOFs.
    - `residual`: relative equilibrium residual on the free DOFs,
      ``||B^T F - f_ext|| / (||f_ext|| + ||K_fp u_p|| + ||reactions||)`` (scaled units).
    """

    displacement: Float[Array, "nb dpb"]
    contact_force: Float[Array, "nc 2"]
    reaction: Float[Array, "nb dpb"]
    residual: Float[Array, ""]


def reduce_to_free(pattern, values, free, shift=0.0):
    """The free-free block of ``K`` in the fixed pattern: prescribed rows and columns are
    zeroed and get a unit pivot; ``shift`` is added to the free diagonal.

    Where the pattern and ``free`` are concrete (a system closed over by a jitted
    function), the masks are index work on the host, done here with NumPy: traced, a
    gather of constants by constants is folded by XLA at compile time, element by element
    (seconds at 10^6 DOF)."""
    if is_traced(free, pattern.rows, pattern.cols, pattern.diag):
        keep = free[pattern.rows] & free[pattern.cols]
        pivot = jnp.zeros_like(values).at[pattern.diag].set(jnp.where(free, shift, 1.0))
        return jnp.where(keep, values, 0.0) + pivot
    free, rows, cols, diag = (np.asarray(a) for a in (free, pattern.rows, pattern.cols, pattern.diag))
    keep = free[rows] & free[cols]
    free_diag = np.zeros(values.shape, dtype=bool)
    free_diag[diag[free]] = True
    unit = np.zeros(values.shape, dtype=values.dtype)
    unit[diag[~free]] = 1.0
    return jnp.where(keep, values, 0.0) + jnp.where(free_diag, shift, 0.0) + unit


def constrained_solve(pattern, values, load, free, u_presc, method="auto", maxiter=None, symmetric=True):
    """Solve ``K u = load`` on the free DOFs with ``u = u_presc`` on the others.

    Prescribed rows and columns stay in the fixed pattern (:func:`reduce_to_free`):
    their couplings move to the right-hand side. Returns ``u`` and the coupling
    forces ``K u_presc`` (the forces the prescribed motion alone would cause).
    """
    # the barrier keeps XLA from folding ``u_presc[cols]`` at compile time where the prescribed
    # values are constants (a system and its loads closed over): a gather of nnz entries
    coupling = pattern.matvec(values, jax.lax.optimization_barrier(u_presc))
    rhs = jnp.where(free, load - coupling, u_presc)
    reduced = reduce_to_free(pattern, values, free)
    return linear_solve(pattern, reduced, rhs, method, maxiter=maxiter, symmetric=symmetric), coupling


class ScaledProblem(NamedTuple):
    """The scaled linear problem of an SPFC assembly (module docstring): ``k_ref`` the
    mean active ``k_n``, ``force_unit`` per DOF kind, the matrix ``values`` on the
    system's pattern, the scaled ``load`` (external forces less eigenforces) and the
    prescribed values ``u_presc``, both ``(n_dof,)``."""

    k_ref: Float[Array, ""]
    force_unit: Float[Array, " dpb"]
    values: Float[Array, " nnz"]
    load: Float[Array, " n"]
    u_presc: Float[Array, " n"]


def scaled_problem(system: SPFCSystem, params: SPFCParams) -> ScaledProblem:
    """Assemble the scaled problem that :func:`solve_static` solves."""
    k_ref, force_unit = solver_units(params.kn, system.mask, system.length, system.dpb)
    values = system.pattern.assemble(system.stiffness_blocks(jnp.stack([params.kn, params.kt], axis=1) / k_ref))
    load = system.external_forces(params) / force_unit
    if params.eigen is not None:
        load = load - system.generalised_forces(params.eigen) / force_unit
    u_presc = jnp.where(system.free, 0.0, (params.prescribed / system.dof_scale()).reshape(-1))
    return ScaledProblem(k_ref, force_unit, values, load.reshape(-1), u_presc)


def solve_static(
    system: SPFCSystem, params: SPFCParams, method: str = "auto", maxiter: int | None = None
) -> StaticSolution:
    """Static equilibrium of ``system`` under ``params`` (see module docstring).

    **Arguments:**

    - `system`: from :func:`jaxdem.models.spfc_system`.
    - `params`: stiffnesses, loads, prescribed values, eigenforces, gravity.
    - `method`: linear solver, ``"auto"``, ``"cholesky"``, ``"direct"``, ``"cg"``,
      ``"amg"`` or ``"amg_jax"`` (:func:`jaxdem.solve.linear_solve`).
    - `maxiter`: iteration cap of the Krylov solver (default ``10 n``).

    **Returns:** a :class:`StaticSolution`.
    """
    free = system.free
    k_ref, force_unit, values, load, u_presc = scaled_problem(system, params)
    u, coupling = constrained_solve(system.pattern, values, load, free, u_presc, method, maxiter)

    U = u.reshape(system.n_bodies, system.dpb) * system.dof_scale()
    F = system.contact_forces(U, params)
    imbalance = system.generalised_forces(F) - system.external_forces(params)
    reaction = jnp.where(free.reshape(U.shape), 0.0, imbalance)
    scaled = (imbalance / force_unit).reshape(-1)
    scale = jnp.linalg.norm(load) + jnp.linalg.norm(jnp.where(free, coupling, 0.0)) + jnp.linalg.norm(
        jnp.where(free, 0.0, scaled))
    residual = jnp.linalg.norm(jnp.where(free, scaled, 0.0)) / jnp.where(scale > 0, scale, 1.0)
    return StaticSolution(U, F, reaction, residual)


def solve(
    system: SPFCSystem, params: SPFCParams, method: str = "auto", maxiter: int | None = None
) -> StaticSolution:
    """Checked, jitted :func:`solve_static` for concrete inputs (host front end).

    Raises :class:`~jaxdem.errors.InvalidParameterError` for negative or non-finite
    inputs, :class:`~jaxdem.errors.RigidBodyModeError` naming bodies that are not
    held, and :class:`~jaxdem.errors.SingularAssemblyError` when the solve returns
    non-finite values or a residual above ``RESIDUAL_TOL`` (of its dtype).
    """
    check_params(system, params)
    check_supports(system, params)
    cause = (
        "the Krylov solver did not converge (raise maxiter or use method='cholesky')"
        if (default_method(True, system.pattern) if method == "auto" else method) in ("cg", "amg", "amg_jax")
        else "the stiffness matrix is singular or too ill-conditioned (a mechanism the support checks did not catch)"
    )
    return checked_run(lambda: solve_static_jit(system, params, method, maxiter),
                       RESIDUAL_TOL[jnp.dtype(system.dtype).name], cause)


def checked_run(run, tol: float, cause: str):
    """Call ``run()`` (a jitted solve returning ``displacement`` and ``residual``) and
    raise :class:`~jaxdem.errors.SingularAssemblyError`, ending with ``cause``, when the sparse LU
    meets a singular pivot, the displacements are not finite or the residual
    exceeds ``tol``."""
    try:
        sol = run()
    except jax.errors.JaxRuntimeError as err:
        if "singular" not in str(err):
            raise
        raise SingularAssemblyError(f"the sparse LU factorisation found the matrix singular; {cause}") from None
    residual = float(sol.residual)
    finite = bool(np.isfinite(np.asarray(sol.displacement)).all())
    if not finite or not residual <= tol:
        raise SingularAssemblyError(
            f"the static solve failed: relative residual {residual:.3g}, finite values: {finite}; {cause}"
        )
    return sol


# the jitted solve, one compilation per structure (used by ``solve``, the studies and benchmarks)
solve_static_jit = eqx.filter_jit(solve_static)
