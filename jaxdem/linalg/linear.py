"""Sparse linear solves ``K x = b`` that work under ``jit``, ``grad`` and ``vmap``.

Three backends, chosen in one place (:func:`linear_solve`):

- ``"cholesky"`` (default on CPU for symmetric systems such as SPFC): CHOLMOD
  supernodal Cholesky through ``cholespy`` in a host callback, with an adjoint
  that reuses the forward factor (:mod:`jaxdem.linalg.cholesky`).
- ``"direct"`` (default on CPU for non-symmetric systems): KLU sparse LU through
  ``klujax``. Its JAX primitive has a transpose rule, so reverse mode costs one
  transposed solve (the adjoint), never an unrolled factorisation, and it
  batches under ``vmap``.
- ``"cg"`` (default on GPU): Jacobi-preconditioned conjugate gradients on the
  sparse mat-vec, for symmetric positive definite ``K``. JAX's ``cg`` is built on
  ``lax.custom_linear_solve``, so its gradient is again an (iterative) adjoint
  solve. Convergence is checked: the true relative residual is returned and the
  caller turns a miss into :class:`~jaxdem.errors.SingularAssemblyError`.

- ``"amg"`` (default on CPU for symmetric systems whose pattern knows its rigid-body
  modes, where the cost model :data:`COST_MODEL` predicts it faster than CHOLMOD):
  smoothed-aggregation multigrid
  (pyamg) preconditioned CG on the host, adjoint by the same hierarchy (GMRES for
  non-symmetric matrices: Newton tangents with friction);
  ``"amg_jax"``: the same V-cycle in JAX, for accelerators, on a hierarchy attached
  with :func:`jaxdem.solve.amg_system.attach_amg` (:mod:`jaxdem.linalg.amg`). Both check
  their true residual and return NaN when they miss it.

All take the matrix as values on a :class:`SparsePattern`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import klujax
import numpy as np
from jaxtyping import Array, Float

from jaxdem.errors import InvalidParameterError
from jaxdem.linalg import amg, cholesky
from jaxdem.linalg.sparse import SparsePattern

METHODS = ("auto", "cholesky", "direct", "cg", "amg", "amg_jax")
SCENE_METHODS = METHODS[:-1]  # "amg_jax" needs a hierarchy attached in Python (jaxdem.solve.attach_amg)
# The cost model of "auto" on CPU: per family of assemblies, the cold time of a forward
# solve with its gradient, t = a N^p (seconds on 2 cores, N the DOFs), of CHOLMOD
# (cholespy, factorisation included) and of AMG (set-up included), fitted by
# ``benchmarks/bench_amg.py`` (``results/amg.json``, "cost_model"). A pattern takes the
# family of its DOFs per node with the nearest entries per DOF (the assembly's connectivity).
COST_MODEL = {
    "lattice": {"block": 3, "nnz_per_dof": 20.95, "cholesky": (1.873e-07, 1.4166), "amg": (9.195e-06, 1.0025)},
    "random": {"block": 3, "nnz_per_dof": 16.37, "cholesky": (2.132e-07, 1.3426), "amg": (9.556e-06, 1.0039)},
}


def _family(pattern: SparsePattern) -> dict | None:
    """The :data:`COST_MODEL` family of ``pattern``: same DOFs per node, nearest entries per DOF."""
    density = pattern.nnz / max(pattern.n, 1)
    same = [f for f in COST_MODEL.values() if f["block"] == pattern.block]
    return min(same, key=lambda f: abs(np.log(density / f["nnz_per_dof"])), default=None)


def predicted_seconds(pattern: SparsePattern) -> dict[str, float]:
    """``{"cholesky": s, "amg": s}``: the cost model's forward-plus-gradient time of a
    symmetric system on ``pattern`` (empty where no family has its DOFs per node)."""
    family = _family(pattern)
    if family is None:
        return {}
    return {m: family[m][0] * pattern.n ** family[m][1] for m in ("cholesky", "amg")}


def default_method(symmetric: bool = True, pattern: SparsePattern | None = None) -> str:
    """CPU: for symmetric systems whose pattern has its rigid-body modes, ``"amg"`` or
    ``"cholesky"``, whichever :func:`predicted_seconds` finds faster; other symmetric
    systems ``"cholesky"`` (when cholespy is present); non-symmetric ones ``"direct"``.
    Accelerators: ``"amg_jax"`` where a hierarchy is attached, else ``"cg"``. Host-side
    and static: the choice depends on the pattern's shape, never on traced values."""
    if jax.default_backend() != "cpu":
        return "amg_jax" if pattern is not None and pattern.hierarchy is not None else "cg"
    if not symmetric:
        return "direct"
    if pattern is not None and pattern.near_null is not None:
        cost = predicted_seconds(pattern)
        if cost and (cost["amg"] < cost["cholesky"] or not cholesky.available()):
            return "amg"
    return "cholesky" if cholesky.available() else "direct"


def linear_solve(
    pattern: SparsePattern,
    values: Float[Array, " nnz"],
    rhs: Float[Array, " n"],
    method: str = "auto",
    tol: float | None = None,
    maxiter: int | None = None,
    symmetric: bool = True,
    transpose: bool = False,
) -> Float[Array, " n"]:
    """Solve ``K x = rhs`` for ``K`` given by ``values`` on ``pattern``.

    **Arguments:**

    - `pattern`, `values`: the matrix.
    - `rhs`: right-hand side, shape ``(n,)``.
    - `method`: ``"auto"``, ``"cholesky"``, ``"direct"``, ``"cg"``, ``"amg"`` or
      ``"amg_jax"`` (module docstring).
    - `tol`, `maxiter`: Krylov stopping rule: relative residual (default 1e-12 in
      float64, 1e-6 in float32) and iteration cap (default ``10 n``).
    - `symmetric`: whether ``K`` is symmetric (required by every method but ``"direct"``
      and ``"amg"``, which solves a non-symmetric ``K`` by GMRES).
    - `transpose`: solve ``K^T x = rhs`` instead (adjoint solves of non-symmetric systems).

    **Returns:** ``x``, shape ``(n,)``.
    """
    if method not in METHODS:
        raise InvalidParameterError(f"unknown linear solver {method!r}; use one of {METHODS}")
    if method == "auto":
        method = default_method(symmetric, pattern)
    if method not in ("direct", "amg") and not symmetric:
        raise InvalidParameterError(f"linear solver {method!r} needs a symmetric matrix; use 'direct' or 'amg'")
    if method == "direct":
        if values.dtype != jnp.float64:
            raise InvalidParameterError("the KLU backend ('direct') is float64 only; use 'cholesky' or 'cg' in float32")
        rows, cols = (pattern.cols, pattern.rows) if transpose else (pattern.rows, pattern.cols)
        return klujax.solve(rows, cols, values, rhs)
    if method == "cholesky":
        return cholesky.cholesky_solve(pattern.rows, pattern.cols, values, rhs)
    if method == "amg":
        return amg.amg_solve(pattern, values, rhs, tol, maxiter, symmetric, transpose)
    if method == "amg_jax":
        return amg.amg_jax_solve(pattern, values, rhs, tol, maxiter)
    inv_diag = 1.0 / pattern.diagonal(values)
    if tol is None:
        tol = 1e-12 if values.dtype == jnp.float64 else 1e-6
    x, _ = jax.scipy.sparse.linalg.cg(
        lambda v: pattern.matvec(values, v), rhs, tol=tol, atol=0.0,
        maxiter=maxiter or 10 * pattern.n, M=lambda v: inv_diag * v,
    )
    return x

