"""Sparse linear solves ``K x = b`` that work under ``jit``, ``grad`` and ``vmap``.

Three backends, chosen in one place (:func:`linear_solve`):

- ``"cholesky"`` (default on CPU for symmetric systems such as SPFC): CHOLMOD
  supernodal Cholesky through ``cholespy`` in a host callback, with an adjoint
  that reuses the forward factor (:mod:`jaxdem.solve.cholesky`).
- ``"direct"`` (default on CPU for non-symmetric systems): KLU sparse LU through
  ``klujax``. Its JAX primitive has a transpose rule, so reverse mode costs one
  transposed solve (the adjoint), never an unrolled factorisation, and it
  batches under ``vmap``.
- ``"cg"`` (default on GPU): Jacobi-preconditioned conjugate gradients on the
  sparse mat-vec, for symmetric positive definite ``K``. JAX's ``cg`` is built on
  ``lax.custom_linear_solve``, so its gradient is again an (iterative) adjoint
  solve. Convergence is checked: the true relative residual is returned and the
  caller turns a miss into :class:`SingularAssemblyError`.

- ``"amg"`` (default on CPU for symmetric systems of more than ``AMG_MIN_DOF``
  DOFs whose pattern knows its rigid-body modes): smoothed-aggregation multigrid
  (pyamg) preconditioned CG on the host, adjoint by the same hierarchy (GMRES for
  non-symmetric matrices: Newton tangents with friction);
  ``"amg_jax"``: the same V-cycle in JAX, for accelerators, on a hierarchy attached
  with :func:`jaxdem.solve.amg.attach_amg` (:mod:`jaxdem.solve.amg`). Both check
  their true residual and return NaN when they miss it.

All take the matrix as values on a :class:`SparsePattern`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import klujax
from jaxtyping import Array, Float

from . import amg, cholesky
from .sparse import SparsePattern

METHODS = ("auto", "cholesky", "direct", "cg", "amg", "amg_jax")
SCENE_METHODS = METHODS[:-1]  # "amg_jax" needs a hierarchy attached in Python (amg.attach_amg)
# above this many DOFs "auto" picks "amg" for symmetric systems on CPU. Measured
# (benchmarks/bench_amg.py, forward + gradient, set-up included): AMG is faster than
# CHOLMOD from 3e4 DOF on lattices, but only from ~1e5 on random packings (fewer contacts
# per disk, so sparser factors: at 1.4e5 CHOLMOD 1.6-1.9 s, AMG 1.3-2.0 s in two runs;
# at 3.1e5 4.7-5.0 s and 3.1-4.2 s)
AMG_MIN_DOF = 150_000


def default_method(symmetric: bool = True, pattern: SparsePattern | None = None) -> str:
    """CPU: ``"cholesky"`` for symmetric systems (when cholespy is present; ``"amg"``
    above ``AMG_MIN_DOF`` DOFs where the pattern has its rigid-body modes), else
    ``"direct"``; accelerators: ``"amg_jax"`` where a hierarchy is attached, else ``"cg"``."""
    if jax.default_backend() != "cpu":
        return "amg_jax" if pattern is not None and pattern.hierarchy is not None else "cg"
    if symmetric and pattern is not None and pattern.near_null is not None and pattern.n > AMG_MIN_DOF:
        return "amg"
    return "cholesky" if symmetric and cholesky.available() else "direct"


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
    from ..errors import InvalidParameterError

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

