"""Sparse Cholesky solves (CHOLMOD, through ``cholespy``) callable from JAX.

For symmetric positive definite systems (SPFC stiffness with its supports) a
supernodal Cholesky factorisation is the fastest direct solve on CPU. CHOLMOD
runs on the host through ``jax.pure_callback``, wrapped in
``lax.custom_linear_solve``: JAX then differentiates the solve implicitly
(forward and reverse mode, w.r.t. the right-hand side and the matrix values),
and because ``K`` is symmetric the adjoint system is solved with ``K`` itself.

Factorisations are kept in a small host-side cache (``CACHE_SIZE`` entries,
least recently used out) keyed by the matrix itself, so the adjoint solve of a
gradient, the tangent solves of a Jacobian and repeated right-hand sides reuse
the forward factor instead of factorising again. Every solve takes one step of
iterative refinement (``x += K^-1 (b - K x)`` with the same factor): it costs a
sparse mat-vec and a back-substitution and brings the residual of stiff,
penalty-dominated systems (FHEM with ``alpha = 1e6``) from ~1e-8 to round-off. ``vmap`` runs the callbacks
in one host call: right-hand sides sharing a matrix are solved together as the
columns of one back-substitution, other batch members one factorisation each. A matrix that is not positive
definite yields NaN, which the checked front end reports.

Shapes: ``rows, cols: (nnz,) int32`` (both triangles), ``values: (nnz,)``,
``rhs: (n,)``, float64 or float32 (``values`` and ``rhs`` of one dtype).
"""

from __future__ import annotations

import threading
from collections import OrderedDict

import jax
import numpy as np
import scipy.sparse

from jaxdem.linalg.sparse import coo_matvec

try:
    import cholespy
except ImportError:  # pragma: no cover - cholespy is a declared dependency
    cholespy = None

CACHE_SIZE = 4
_cache: OrderedDict[tuple, tuple] = OrderedDict()
# one host solve at a time: devices of a sharded program call back from their own threads,
# and the cache and CHOLMOD's supernodal BLAS calls are not safe to run concurrently
# (two at once deadlock on 2 cores)
_lock = threading.Lock()


def available() -> bool:
    """Whether the CHOLMOD backend can be used."""
    return cholespy is not None


def clear_cache() -> None:
    """Forget every cached factorisation (benchmarks time cold solves this way)."""
    _cache.clear()


def _factor(n, rows, cols, values):
    solver = cholespy.CholeskySolverF if values.dtype == np.float32 else cholespy.CholeskySolverD
    try:
        return solver(n, rows, cols, values, cholespy.MatrixType.COO)
    except (RuntimeError, ValueError):  # not positive definite
        return None


def _solver_for(n, rows, cols, values):
    """The cached factor of this exact matrix, or a new one."""
    key = (n, values.dtype.str, values.size, hash(values.tobytes()))
    hit = _cache.get(key)
    if hit is not None and np.array_equal(hit[0], values) and np.array_equal(hit[1], rows) and np.array_equal(hit[2], cols):
        _cache.move_to_end(key)
        return hit[3]
    # callback buffers are read-only; cholespy wants writable C arrays
    rows, cols, values = np.array(rows, dtype=np.int32), np.array(cols, dtype=np.int32), np.array(values)
    solver = _factor(n, rows, cols, values)
    if solver is not None:
        solver = (solver, scipy.sparse.csr_matrix((values, (rows, cols)), shape=(n, n)))
    _cache[key] = (values, rows, cols, solver)
    while len(_cache) > CACHE_SIZE:
        _cache.popitem(last=False)
    return solver


def _solve_columns(rows, cols, values, b):
    """``K^{-1} b`` for ``b`` ``(n, k)``: one factor (cached), one step of refinement."""
    solver = _solver_for(b.shape[0], rows, cols, values)
    if solver is None:
        return np.full(b.shape, np.nan, dtype=b.dtype)
    factor, K = solver
    b = np.array(b, dtype=b.dtype, order="C")
    x, dx = np.zeros_like(b), np.zeros_like(b)
    factor.solve(b, x)
    factor.solve(np.ascontiguousarray(b - K @ x, dtype=b.dtype), dx)  # iterative refinement
    return x + dx


def _host_solve(rows, cols, values, rhs):
    """Host side of :func:`cholesky_solve`. Under ``vmap`` (``expand_dims``) the arguments
    carry leading batch axes (size 1 where unbatched): right-hand sides that share one
    matrix are solved together as columns, others one matrix at a time.

    The arguments become NumPy arrays before the lock is taken: XLA runs independent
    callbacks of one program (several assemblies solved side by side) on its own threads,
    and a JAX operation on a callback argument while another callback waits for the lock
    would wait for a thread that never comes (a deadlock)."""
    rows, cols, values, rhs = (np.asarray(a) for a in (rows, cols, values, rhs))
    with _lock:
        return _solve_batch(rows, cols, values, rhs)


def _solve_batch(rows, cols, values, rhs):
    lead = np.broadcast_shapes(rows.shape[:-1], cols.shape[:-1], values.shape[:-1], rhs.shape[:-1])
    n = rhs.shape[-1]
    b = np.broadcast_to(rhs, lead + (n,)).reshape(-1, n)
    if values.size == values.shape[-1] and rows.size == rows.shape[-1] and cols.size == cols.shape[-1]:
        x = _solve_columns(rows.reshape(-1), cols.reshape(-1), values.reshape(-1), b.T).T
    else:
        flat = [np.broadcast_to(a, lead + a.shape[-1:]).reshape(-1, a.shape[-1]) for a in (rows, cols, values)]
        x = np.stack([_solve_columns(r, c, v, bk[:, None])[:, 0] for r, c, v, bk in zip(*flat, b)])
    return x.reshape(lead + (n,)).astype(rhs.dtype)


def cholesky_solve(rows, cols, values, rhs):
    """``x = K^{-1} rhs`` for symmetric positive definite ``K`` given in COO form."""
    n = rhs.shape[0]

    def matvec(v):
        return coo_matvec(values, rows, cols, v, n)

    def solve(_, b):
        return jax.pure_callback(_host_solve, jax.ShapeDtypeStruct(b.shape, b.dtype),
                                 rows, cols, values, b, vmap_method="expand_dims")

    return jax.lax.custom_linear_solve(matvec, rhs, solve, symmetric=True)
