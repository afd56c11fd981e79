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

Both take the matrix as values on a :class:`SparsePattern`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import klujax
from jaxtyping import Array, Float

from . import cholesky
from .sparse import SparsePattern

METHODS = ("auto", "cholesky", "direct", "cg")


def default_method(symmetric: bool = True) -> str:
    """CPU: ``"cholesky"`` for symmetric systems (when cholespy is present), else
    ``"direct"``; accelerators: ``"cg"``."""
    if jax.default_backend() != "cpu":
        return "cg"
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
    - `method`: ``"auto"``, ``"cholesky"``, ``"direct"`` or ``"cg"`` (module docstring).
    - `tol`, `maxiter`: Krylov stopping rule: relative residual (default 1e-12 in
      float64, 1e-6 in float32) and iteration cap (default ``10 n``).
    - `symmetric`: whether ``K`` is symmetric (required by ``"cholesky"`` and ``"cg"``).
    - `transpose`: solve ``K^T x = rhs`` instead (adjoint solves of non-symmetric systems).

    **Returns:** ``x``, shape ``(n,)``.
    """
    from ..errors import InvalidParameterError

    if method not in METHODS:
        raise InvalidParameterError(f"unknown linear solver {method!r}; use one of {METHODS}")
    if method == "auto":
        method = default_method(symmetric)
    if method != "direct" and not symmetric:
        raise InvalidParameterError(f"linear solver {method!r} needs a symmetric matrix; use 'direct'")
    if method == "direct":
        if values.dtype != jnp.float64:
            raise InvalidParameterError("the KLU backend ('direct') is float64 only; use 'cholesky' or 'cg' in float32")
        rows, cols = (pattern.cols, pattern.rows) if transpose else (pattern.rows, pattern.cols)
        return klujax.solve(rows, cols, values, rhs)
    if method == "cholesky":
        return cholesky.cholesky_solve(pattern.rows, pattern.cols, values, rhs)
    inv_diag = 1.0 / pattern.diagonal(values)
    if tol is None:
        tol = 1e-12 if values.dtype == jnp.float64 else 1e-6
    x, _ = jax.scipy.sparse.linalg.cg(
        lambda v: pattern.matvec(values, v), rhs, tol=tol, atol=0.0,
        maxiter=maxiter or 10 * pattern.n, M=lambda v: inv_diag * v,
    )
    return x

