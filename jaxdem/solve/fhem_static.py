"""One static solve of an FHEM assembly (:mod:`jaxdem.models.fhem`).

Pure and differentiable in ``E``, ``nu``, the penalty and the loads. The
material and geometry scaling is taken out before the solve: values are in units
of ``E``, lengths of ``a``, so the same physical problem in m/Pa or mm/MPa gives
the same numbers. BEM cells make the matrix non-symmetric, so ``"auto"`` picks KLU.
VEM cells keep it symmetric, and ``"auto"`` picks Cholesky.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from jaxdem.elements import SYMMETRIC
from jaxdem.models.checks import check_fhem_supports
from jaxdem.solve.static import RESIDUAL_TOL, checked_run, constrained_solve


class FHEMSolution(eqx.Module):
    """``displacement`` ``(nodes, 2)``; ``interface_traction`` ``(ni, 2)`` normal and
    tangential, tension positive; ``reaction`` ``(nodes, 2)`` nodal forces of the
    supports; ``residual`` the normwise backward error of equilibrium on the free DOFs,
    ``|K u - f| / (|f| + ||K| |u||)``."""

    displacement: Float[Array, "nodes 2"]
    interface_traction: Float[Array, "ni 2"]
    reaction: Float[Array, "nodes 2"]
    residual: Float[Array, ""]


def fhem_matrix(system, params) -> Float[Array, " nnz"]:
    """The stiffness values (units of ``E``) of cells and interface springs on the pattern."""
    return system.pattern.assemble(*system.cell_blocks(params), system.spring_blocks(params))


def solve_fhem_static(system, params, method: str = "auto") -> FHEMSolution:
    """Static equilibrium of an FHEM assembly (module docstring)."""
    values = fhem_matrix(system, params)
    force_unit = params.E * system.a
    load = system.nodal_loads(params)
    u_presc = jnp.where(system.free, 0.0, (params.prescribed / system.a).reshape(-1))
    u, coupling = constrained_solve(system.pattern, values, load, system.free, u_presc, method,
                                    symmetric=system.element in SYMMETRIC)
    imbalance = system.pattern.matvec(values, u) - load
    free = system.free
    # normwise backward error: the residual against the size of the terms it balances
    scale = jnp.linalg.norm(jnp.where(free, load, 0.0)) + jnp.linalg.norm(
        jnp.where(free, system.pattern.matvec(jnp.abs(values), jnp.abs(u)), 0.0))
    residual = jnp.linalg.norm(jnp.where(free, imbalance, 0.0)) / jnp.where(scale > 0, scale, 1.0)
    U = u.reshape(-1, 2) * system.a
    stiff = params.alpha * jnp.stack([jnp.ones_like(params.kt_ratio), params.kt_ratio])  # (k_n, k_t) a / E
    traction = params.E * stiff * system.jumps(U) / system.a
    reaction = jnp.where(free, 0.0, imbalance).reshape(-1, 2) * force_unit
    return FHEMSolution(U, traction, reaction, residual)


def solve_fhem(system, params, method: str = "auto") -> FHEMSolution:
    """Checked, jitted :func:`solve_fhem_static` for concrete inputs.

    Before the solve, :func:`~jaxdem.models.checks.check_fhem_supports` names a
    cluster of cells left free to move rigidly. Raises
    :class:`~jaxdem.errors.SingularAssemblyError` when the solve itself fails (a
    singular factorisation, non-finite values or a residual above
    ``RESIDUAL_TOL``), e.g. a mechanism between cells with ``kt_ratio = 0``.
    """
    check_fhem_supports(system)
    cause = "the assembly is singular: a mechanism between cells (kt_ratio = 0?) or too few prescribed DOFs"
    return checked_run(lambda: solve_fhem_jit(system, params, method), RESIDUAL_TOL[system.dtype], cause)

# jitted, one compilation per structure: the solve (used by ``solve_fhem``, the studies and
# benchmarks) and the mean cell stresses of a solution (``FHEMSystem.cell_stress``)
solve_fhem_jit = eqx.filter_jit(solve_fhem_static)


@eqx.filter_jit
def cell_stress(system, params, U):
    """The mean stress ``(n_cells, 3)`` of every cell for the nodal displacements ``U``
    (:meth:`~jaxdem.models.fhem.FHEMSystem.cell_stress`), jitted once per structure."""
    return system.cell_stress(params, U)
