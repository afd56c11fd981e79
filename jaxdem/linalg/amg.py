"""Algebraic multigrid: smoothed-aggregation preconditioned conjugate gradients, from JAX.

A direct factorisation of a 2D assembly costs ~N^1.4 (nested-dissection fill); one
multigrid-preconditioned CG iteration costs ~N and the iteration count barely grows.
The hierarchy is pyamg's smoothed aggregation (Vanek, Mandel & Brezina 1996): nodes
are aggregated (the matrix as ``block x block`` BSR, the DOFs of one body or FHEM
node together), and the assembly's rigid-body modes (``pattern.near_null``: the two
translations and the rotation, :func:`jaxdem.geometry.rigid.rigid_body_modes`) span
every coarse space, as they must for elasticity. It serves the symmetric positive
definite systems: SPFC with or without rotations and FHEM with symmetric cells.

A non-symmetric matrix (a Newton tangent with friction, ``symmetric=False``) is solved
on the host by restarted GMRES, preconditioned by the hierarchy of its symmetric part;
its adjoint by GMRES on the transpose with the same hierarchy.

Two paths share one hierarchy:

- ``"amg"`` (host, CPU): a ``jax.pure_callback`` runs SciPy's CG (float64) with one
  V-cycle of the hierarchy as the preconditioner (:class:`VCycle`: forward and backward
  Gauss-Seidel smoothing, point-wise on CSR, in float32 where the matrix is
  well-scaled), inside
  ``lax.custom_linear_solve(symmetric=True)``: the gradient is one adjoint solve with
  the same hierarchy. Under ``vmap`` the batch members are solved one after another,
  on one hierarchy.
- ``"amg_jax"`` (device, GPU-capable): :func:`~jaxdem.solve.amg_system.attach_amg` turns the hierarchy into
  arrays on the system's pattern (:class:`AMGHierarchy`); the V-cycle (Chebyshev
  smoothing on the Jacobi-scaled operator, dense coarse solve) runs in JAX as the
  preconditioner of ``jax.scipy.sparse.linalg.cg`` on the *current* matrix. Its
  prolongators and coarse operators are those of the set-up matrix: a preconditioner
  only has to be close, CG makes the answer exact.

**Set-up reuse.** The host path keeps one hierarchy per sparsity pattern
(``CACHE_SIZE`` patterns). A solve with other values (a calibration step, a Newton
iteration, another realisation) runs PCG on the new matrix with the hierarchy it has.
A changed stiffness forces a new set-up from the current values when that PCG does
not converge within a budget: ``REBUILD_FACTOR`` times the iterations of the set-up
matrix plus ``REBUILD_SLACK``, about what a new set-up costs in iterations. So the
old hierarchy is kept as long as its extra iterations cost less than a new one:
through calibration steps and realisations of moderate scatter, not through a bond
field broken in places or ``k_t / k_n`` moved by orders of magnitude, whose smooth
modes the old aggregates no longer carry. ``stats`` counts set-ups, reuses,
iterations and failures.

**Convergence is checked.** CG stops at the relative residual ``tol`` or, where the
system is too ill-conditioned for that (``||r|| / ||b||`` cannot fall below about
``eps cond(K)``), at the normwise backward error ``BACKWARD_TOL``
(:func:`stopping_residual`). After every host solve the true residual is computed;
above ``CHECK_FACTOR`` times the stopping residual after a fresh set-up, the solve
returns NaN, which the checked front ends
(:func:`jaxdem.solve.solve`, :func:`jaxdem.solve.fhem_static.solve_fhem`) report as a
:class:`~jaxdem.errors.SingularAssemblyError`. The device path does the same in JAX.
The check is on the residual (the backward error). On an ill-conditioned assembly
(half the bonds at 1e-9 of the others: cond ~1e10) a met residual can leave the
displacements of the weakly held parts percent-level off CHOLMOD's; such solves need
hundreds of iterations, and above ``ILL_CONDITIONED_ITERATIONS`` the host path says so
(:class:`IllConditionedWarning`).

Shapes: ``rows, cols: (nnz,) int32``, ``values: (nnz,)``, ``rhs: (n,)``,
``near_null: (n, 3)``; float64 (float32 works, at ``tol = 1e-5``).
"""

from __future__ import annotations

import contextlib
import functools
import threading
import warnings
from collections import OrderedDict

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse
import scipy.sparse.linalg as spla
from jaxtyping import Array, Float, Int

from jaxdem.errors import InvalidParameterError
from jaxdem.linalg.sparse import coo_matvec

CACHE_SIZE = 4
PATTERN_SAMPLE = 97  # every how many-th index the pattern cache hashes (_entry)
REBUILD_FACTOR = 2.0
REBUILD_SLACK = 30  # about the cost of a set-up, in V-cycle iterations, at 1e5-1e6 DOF (bench_amg.py)
CHECK_FACTOR = 10.0
ILL_CONDITIONED_ITERATIONS = 300  # a well-posed assembly needs 18-30 (bench_amg.py); far more means cond >~ 1e9
BACKWARD_TOL = {"float64": 1e-13, "float32": 5e-5}  # about 500 eps
MAX_COARSE = 300  # unknowns on the coarsest level (sparse LU on the host, dense pseudo-inverse on the device)
FLOAT32_DIAGONAL_RANGE = 1e3  # VCycle runs in float32 where max/min |diag K| is below (well-posed: 5-28 measured)
PROLONGATOR_SMOOTHING = ("jacobi", {"omega": 4.0 / 3.0, "degree": 1})
CHEBYSHEV_DEGREE = 3
GMRES_RESTART = 60  # Krylov vectors kept by GMRES (non-symmetric tangents)
RHO_STEPS, RHO_MARGIN = 10, 1.05  # the prolongator smoothing's spectral radius estimate (_short_spectral_radius)

stats = {"setups": 0, "solves": 0, "reused": 0, "iterations": 0, "failed": 0}
_cache: OrderedDict[tuple, dict] = OrderedDict()
_lock = threading.Lock()
_setup_lock = threading.Lock()


class IllConditionedWarning(UserWarning):
    """AMG-CG needed far more iterations than a well-posed assembly: its residual is met,
    but its displacements may be much less accurate than the residual suggests."""


def default_tol(dtype) -> float:
    """Relative residual that the CG solves stop at: 1e-10 in float64, 1e-5 in float32."""
    return 1e-10 if jnp.dtype(dtype) == jnp.float64 else 1e-5


def clear_cache() -> None:
    """Forget every hierarchy and zero ``stats`` (benchmarks time cold set-ups this way)."""
    _cache.clear()
    stats.update(setups=0, solves=0, reused=0, iterations=0, failed=0)


@contextlib.contextmanager
def _short_spectral_radius():
    """pyamg's prolongator smoothing scales by ``1 / rho(D^-1 A)``, which it estimates by
    up to six restarted Arnoldi cycles of 15 steps, the larger part of the set-up. One
    cycle of ``RHO_STEPS`` steps (its own routine, no restart) comes within 5 % below the
    converged value; raised by ``RHO_MARGIN``, it gives the same CG iterations at a third
    of the estimate's cost (``docs/theory.md``, "Solvers"). pyamg looks the routine up in
    its module at call time, so it is swapped there for the set-up only. pyamg is
    imported here, on first use: it is slow to import."""
    import pyamg.aggregation.smooth as smooth

    with _setup_lock:
        full = smooth.approximate_spectral_radius
        smooth.approximate_spectral_radius = lambda A, **_: RHO_MARGIN * full(A, maxiter=RHO_STEPS, restart=0)
        try:
            yield
        finally:
            smooth.approximate_spectral_radius = full


def setup_hierarchy(A, near_null, block: int):
    """pyamg smoothed-aggregation hierarchy of the SPD matrix ``A`` (scipy sparse).

    Aggregation and the prolongator smoothing (one damped Jacobi step, the classic SA)
    work on ``block x block`` nodes (``block`` must divide ``n``) with ``near_null``
    ``(n, k)`` as the modes to keep. They are exact rigid-body modes, so pyamg's
    candidate improvement (relaxation sweeps on them) is skipped. Afterwards every level
    is converted to CSR, for :class:`VCycle`'s point-wise smoothing (5x cheaper than
    pyamg's block sweep). Energy-minimising prolongators and evolution strength save
    iterations but cost more set-up than they save (``docs/theory.md``, "Solvers")."""
    import pyamg

    A = scipy.sparse.csr_matrix(A)
    matrix = A.tobsr(blocksize=(block, block)) if block > 1 else A
    B = np.asarray(near_null, dtype=A.dtype) if near_null is not None else np.ones((A.shape[0], 1), dtype=A.dtype)
    with _short_spectral_radius():
        ml = pyamg.smoothed_aggregation_solver(matrix, B=B, symmetry="symmetric", smooth=PROLONGATOR_SMOOTHING,
                                               improve_candidates=None, max_coarse=MAX_COARSE, coarse_solver="splu",
                                               keep=False)
    for level in ml.levels:
        level.A = level.A.tocsr()
        if hasattr(level, "P"):
            level.P, level.R = level.P.tocsr(), level.R.tocsr()
    return ml


class VCycle:
    """One V-cycle of a pyamg hierarchy ``ml``, the preconditioner of the host solves.

    On every level but the coarsest: a forward Gauss-Seidel sweep from zero, the
    residual, restriction, the level below, prolongation, a backward sweep (the
    forward one's adjoint, so the cycle is a symmetric operator, as CG needs); on the
    coarsest, pyamg's sparse LU. A forward sweep from zero solves ``(D + L) x = b``, so
    its residual is ``-U x`` with ``U`` the strict upper triangle: half a product (``U``
    kept per level).
    pyamg's own ``aspreconditioner`` computes two fine-level residuals per application
    that a preconditioner does not need.

    The levels run in float32 where the fine diagonal spans less than
    ``FLOAT32_DIAGONAL_RANGE`` (a preconditioner only has to be close; the Krylov
    iteration and its residuals stay float64, the coarse solve too), else in float64
    (``dtype`` overrides): where stiffnesses span orders of magnitude (``k_t / k_n`` far
    from 1, bonds broken to a residual stiffness), float32 sweeps lose the weak parts and
    the contact forces drift from the direct solve's. GMRES (non-symmetric tangents) gets
    float64: its Arnoldi residual estimate assumes a linear preconditioner, and with a
    float32 cycle it stops short of the true residual. The measurements behind these
    choices are in ``docs/theory.md``, "Solvers"."""

    def __init__(self, ml, dtype=None):
        if dtype is None:
            diagonal = np.abs(ml.levels[0].A.diagonal())
            well_scaled = diagonal.max() < FLOAT32_DIAGONAL_RANGE * diagonal.min()
            dtype = np.float32 if well_scaled else np.float64
        self.dtype = np.dtype(dtype)
        self.levels = []  # (A, its strict upper triangle U, P, R) of every level but the coarsest
        for lv in ml.levels[:-1]:
            A = lv.A.astype(dtype, copy=False)
            self.levels.append((A, scipy.sparse.triu(A, k=1, format="csr"), lv.P.astype(dtype, copy=False),
                                lv.R.astype(dtype, copy=False)))
        self.coarse_A, self.coarse_solve = ml.levels[-1].A, ml.coarse_solver
        self.n = ml.levels[0].A.shape[0]
        self.operator_complexity = float(ml.operator_complexity())

    def _cycle(self, level: int, b):
        from pyamg.relaxation.relaxation import gauss_seidel

        if level == len(self.levels):
            return self.coarse_solve(self.coarse_A, b.astype(np.float64)).astype(self.dtype)
        A, U, P, R = self.levels[level]
        x = np.zeros_like(b)
        gauss_seidel(A, x, b, iterations=1, sweep="forward")
        x += P @ self._cycle(level + 1, R @ -(U @ x))
        gauss_seidel(A, x, b, iterations=1, sweep="backward")
        return x

    def __call__(self, r):
        return self._cycle(0, np.asarray(r, dtype=self.dtype).ravel()).astype(np.float64)

    def aslinearoperator(self):
        return spla.LinearOperator((self.n, self.n), matvec=self, dtype=np.float64)


def _pcg(cycle: VCycle, A, b, tol, maxiter, symmetric: bool = True):
    """``(x, iterations, converged)`` of CG (``symmetric``; else restarted GMRES) on
    ``A x = b`` preconditioned by ``cycle``, stopped at the relative
    residual ``tol`` or at the backward error ``BACKWARD_TOL``
    (:func:`stopping_residual`); ``converged`` is the true residual's verdict."""
    count = [0]

    def step(_):
        count[0] += 1

    if not np.any(b):
        return np.zeros_like(b), 0, True
    M = cycle.aslinearoperator()
    b_norm = np.linalg.norm(b)
    abs_A = scipy.sparse.csr_matrix((np.abs(A.data), A.indices, A.indptr), shape=A.shape)
    stop = stopping_residual(b_norm, np.linalg.norm(abs_A @ np.abs(M @ b)), tol, BACKWARD_TOL["float64"])
    if not np.isfinite(stop):  # the coarse solve met a singular matrix
        return np.full_like(b, np.nan), 0, False
    if symmetric:
        x, _ = spla.cg(A, b, rtol=0.0, atol=stop, maxiter=maxiter, M=M, callback=step)
    else:  # one callback per inner iteration; maxiter counts restart cycles
        x, _ = spla.gmres(A, b, rtol=0.0, atol=stop, restart=GMRES_RESTART, maxiter=-(-maxiter // GMRES_RESTART),
                          M=M, callback=step, callback_type="pr_norm")
    verdict = stopping_residual(b_norm, np.linalg.norm(abs_A @ np.abs(x)), tol, BACKWARD_TOL["float64"])
    return x, count[0], bool(np.linalg.norm(b - A @ x) <= CHECK_FACTOR * verdict)


def stopping_residual(b_norm, ax_norm, tol, backward, xp=np):
    """The residual norm a solve may stop at: ``tol ||b||``, or the backward error
    ``backward (||b|| + || |A| |x| ||)`` where that is larger (an ill-conditioned system,
    a stiff penalty: ``||b - A x|| / ||b||`` cannot fall much below ``eps cond(A)``,
    however exact the answer), but never above ``sqrt(tol) ||b||``. CG stops at it with
    ``|x|`` estimated by one V-cycle; the verdict uses the answer's own ``|x|``, so that a
    preconditioner blown up by a singular matrix cannot pass a zero answer."""
    return xp.minimum(xp.maximum(tol * b_norm, backward * (b_norm + ax_norm)), tol**0.5 * b_norm)


def _same_pattern(entry, rows, cols) -> bool:
    """Whether ``rows, cols`` is the pattern of ``entry`` (in CSR order it is its layout)."""
    if entry["unordered"] is not None:
        return np.array_equal(entry["unordered"][0], rows) and np.array_equal(entry["unordered"][1], cols)
    indptr = entry["indptr"]
    return (np.array_equal(entry["indices"], cols)
            and np.array_equal(np.repeat(np.arange(indptr.size - 1), np.diff(indptr)), rows))


def _entry(n, rows, cols):
    """The cached CSR layout (and hierarchy, once set up) of this sparsity pattern: found
    by the sizes and a hash of every ``PATTERN_SAMPLE``-th index, then checked against the
    whole pattern (a comparison costs a fraction of hashing 10^7 indices)."""
    key = (n, rows.size, hash(rows[::PATTERN_SAMPLE].tobytes()), hash(cols[::PATTERN_SAMPLE].tobytes()))
    entry = _cache.get(key)
    if entry is not None and not _same_pattern(entry, rows, cols):
        _cache.pop(key)  # another pattern with the same sample: this one takes the slot
        entry = None
    if entry is None:
        flat = rows.astype(np.int64) * n + cols
        order = None if np.all(flat[1:] > flat[:-1]) else np.argsort(flat)  # build_pattern's order is CSR's
        ordered_rows, ordered_cols = (rows, cols) if order is None else (rows[order], cols[order])
        indptr = np.searchsorted(ordered_rows, np.arange(n + 1)).astype(np.int32)
        entry = {"order": order, "indptr": indptr, "indices": ordered_cols.astype(np.int32), "cycle": None,
                 "unordered": None if order is None else (rows.copy(), cols.copy())}
        _cache[key] = entry
        while len(_cache) > CACHE_SIZE:
            _cache.popitem(last=False)
    _cache.move_to_end(key)
    return entry


def _solve_one(rows, cols, values, near_null, b, block, tol, maxiter, symmetric=True, transpose=False):
    """Host solve of one system (of its transpose with ``transpose``): reuse the pattern's
    hierarchy while it serves, else set up anew (module docstring; a non-symmetric
    matrix's from its symmetric part); NaN where even a fresh hierarchy does not converge."""
    n = b.shape[0]
    entry = _entry(n, rows, cols)
    data = values if entry["order"] is None else values[entry["order"]]
    A = scipy.sparse.csr_matrix((data, entry["indices"], entry["indptr"]), shape=(n, n))
    if transpose:
        A = A.T.tocsr()
    maxiter = maxiter or max(200, n // 10)
    stats["solves"] += 1
    reused = False
    if entry["cycle"] is not None:
        budget = min(entry["budget"], maxiter)
        x, its, converged = _pcg(entry["cycle"], A, b, tol, budget, symmetric)
        reused = converged and its < budget
    if reused:
        stats["reused"] += 1
    else:
        entry["cycle"] = VCycle(setup_hierarchy(A if symmetric else 0.5 * (A + A.T), near_null, block),
                                None if symmetric else np.float64)
        stats["setups"] += 1
        x, its, converged = _pcg(entry["cycle"], A, b, tol, maxiter, symmetric)
        entry["budget"] = int(REBUILD_FACTOR * its) + REBUILD_SLACK
    stats["iterations"] = its
    if not converged:
        stats["failed"] += 1
        return np.full_like(b, np.nan)
    if its > ILL_CONDITIONED_ITERATIONS:
        warnings.warn(f"AMG-CG needed {its} iterations: the assembly is ill-conditioned (nearly broken, or extreme "
                      "stiffness ratios); equilibrium is met to its tolerance, but displacements of weakly held parts "
                      "may be far less accurate (compare method='cholesky')", IllConditionedWarning, stacklevel=2)
    return x


def _host_solve(block, tol, maxiter, symmetric, transpose, rows, cols, values, near_null, rhs):
    """Host side of :func:`amg_solve`; under ``vmap`` (``expand_dims``) the arguments carry
    leading batch axes, solved one member at a time."""
    rows, cols, rhs = np.asarray(rows), np.asarray(cols), np.asarray(rhs)
    values, near_null = np.asarray(values, dtype=np.float64), np.asarray(near_null, dtype=np.float64)
    with _lock:
        lead = np.broadcast_shapes(rows.shape[:-1], cols.shape[:-1], values.shape[:-1], near_null.shape[:-2],
                                   rhs.shape[:-1])
        flat = [np.broadcast_to(a, lead + a.shape[-1:]).reshape(-1, a.shape[-1]) for a in (rows, cols, values, rhs)]
        modes = np.broadcast_to(near_null, lead + near_null.shape[-2:]).reshape((-1,) + near_null.shape[-2:])
        x = [_solve_one(r, c, v, m, np.asarray(b, dtype=np.float64), block, tol, maxiter, symmetric, transpose)
             for r, c, v, m, b in zip(*flat[:3], modes, flat[3])]
        return np.stack(x).reshape(lead + rhs.shape[-1:]).astype(rhs.dtype)


def amg_solve(pattern, values: Float[Array, " nnz"], rhs: Float[Array, " n"], tol: float | None = None,
              maxiter: int | None = None, symmetric: bool = True, transpose: bool = False) -> Float[Array, " n"]:
    """``x = K^{-1} rhs`` by AMG-preconditioned CG on the host (module docstring). A
    non-symmetric ``K`` (``symmetric=False``: a Newton tangent with friction) is solved
    by restarted GMRES, preconditioned by the hierarchy of its symmetric part, and its
    adjoint by GMRES on ``K^T`` with the same hierarchy; ``transpose`` solves ``K^T x = rhs``."""
    tol = default_tol(values.dtype) if tol is None else float(tol)
    near_null = pattern.near_null if pattern.near_null is not None else jnp.ones((pattern.n, 1), values.dtype)
    symmetric = bool(symmetric)

    def host_solve(flip):
        host = functools.partial(_host_solve, pattern.block, tol, maxiter, symmetric, flip)

        def solve(_, b):
            return jax.pure_callback(host, jax.ShapeDtypeStruct(b.shape, b.dtype), pattern.rows, pattern.cols,
                                     values, near_null, b, vmap_method="expand_dims")

        return solve

    if symmetric:
        return jax.lax.custom_linear_solve(lambda v: pattern.matvec(values, v), rhs, host_solve(False),
                                           symmetric=True)
    rows, cols = (pattern.cols, pattern.rows) if transpose else (pattern.rows, pattern.cols)

    def matvec(v):
        return coo_matvec(values, rows, cols, v, pattern.n)

    return jax.lax.custom_linear_solve(matvec, rhs, host_solve(transpose), transpose_solve=host_solve(not transpose))


class AMGLevel(eqx.Module):
    """One level below the finest of the device hierarchy: the prolongator ``P`` from
    this level to the one above (COO, ``(n_above, n)``), this level's operator ``A``
    (COO), the inverse of its diagonal and the Chebyshev interval's upper end
    ``lmax`` of ``D^-1 A``."""

    p_rows: Int[Array, " np"]
    p_cols: Int[Array, " np"]
    p_vals: Float[Array, " np"]
    a_rows: Int[Array, " na"]
    a_cols: Int[Array, " na"]
    a_vals: Float[Array, " na"]
    inv_diag: Float[Array, " n"]
    lmax: Float[Array, ""]
    n: int = eqx.field(static=True)
    n_above: int = eqx.field(static=True)

    def prolong(self, e):
        return coo_matvec(self.p_vals, self.p_rows, self.p_cols, e, self.n_above)

    def restrict(self, r):
        return coo_matvec(self.p_vals, self.p_cols, self.p_rows, r, self.n)  # P^T r

    def matvec(self, x):
        return coo_matvec(self.a_vals, self.a_rows, self.a_cols, x, self.n)


class AMGHierarchy(eqx.Module):
    """The device-side hierarchy (module docstring): ``levels`` below the finest, the
    finest level's ``lmax`` (its operator and diagonal are the current matrix's) and the
    pseudo-inverse of the coarsest operator."""

    levels: tuple[AMGLevel, ...]
    fine_lmax: Float[Array, ""]
    coarse_inverse: Float[Array, "nc nc"]


def _lmax(A) -> float:
    """Largest eigenvalue of ``D^-1 A`` (a few Lanczos steps; 10 % margin added)."""
    d = 1.0 / np.sqrt(np.abs(A.diagonal()))
    S = scipy.sparse.diags(d) @ A @ scipy.sparse.diags(d)
    if S.shape[0] <= 50:
        return 1.1 * float(np.linalg.eigvalsh(S.toarray())[-1])
    return 1.1 * float(spla.eigsh(S, k=1, which="LA", tol=1e-2, return_eigenvectors=False)[0])


def device_hierarchy(A, near_null, block: int, dtype=jnp.float64) -> AMGHierarchy:
    """:class:`AMGHierarchy` of the SPD matrix ``A`` (host set-up by :func:`setup_hierarchy`)."""
    ml = setup_hierarchy(A, near_null, block)
    levels = []
    for above, level in zip(ml.levels[:-1], ml.levels[1:]):
        P, Ac = above.P.tocoo(), level.A.tocoo()
        levels.append(AMGLevel(
            p_rows=jnp.asarray(P.row, jnp.int32), p_cols=jnp.asarray(P.col, jnp.int32),
            p_vals=jnp.asarray(P.data, dtype), a_rows=jnp.asarray(Ac.row, jnp.int32),
            a_cols=jnp.asarray(Ac.col, jnp.int32), a_vals=jnp.asarray(Ac.data, dtype),
            inv_diag=jnp.asarray(1.0 / level.A.diagonal(), dtype), lmax=jnp.asarray(_lmax(level.A), dtype),
            n=int(level.A.shape[0]), n_above=int(above.A.shape[0])))
    coarse = ml.levels[-1].A.toarray()
    return AMGHierarchy(levels=tuple(levels), fine_lmax=jnp.asarray(_lmax(ml.levels[0].A), dtype),
                        coarse_inverse=jnp.asarray(np.linalg.pinv(coarse, hermitian=True), dtype))


def chebyshev(matvec, inv_diag, lmax, b, x, degree: int = CHEBYSHEV_DEGREE):
    """``degree`` steps of Chebyshev iteration on ``D^-1 A x = D^-1 b`` from ``x`` over
    the interval ``[lmax / 30, lmax]`` (Saad, *Iterative Methods*, alg. 12.1): a
    symmetric smoother that needs no sequential sweep."""
    lo, hi = lmax / 30.0, lmax
    theta, delta = (hi + lo) / 2.0, (hi - lo) / 2.0
    sigma = theta / delta
    rho = 1.0 / sigma
    r = inv_diag * (b - matvec(x))
    d = r / theta
    for _ in range(degree):
        x = x + d
        r = r - inv_diag * matvec(d)
        rho_next = 1.0 / (2.0 * sigma - rho)
        d = rho_next * rho * d + 2.0 * rho_next / delta * r
        rho = rho_next
    return x


def v_cycle(hierarchy: AMGHierarchy, matvec, inv_diag, r):
    """One symmetric V-cycle (Chebyshev pre- and post-smoothing, Galerkin coarse levels,
    dense coarse solve) applied to the residual ``r`` of the finest operator ``matvec``."""
    ops = [(matvec, inv_diag, hierarchy.fine_lmax)] + [(lv.matvec, lv.inv_diag, lv.lmax) for lv in hierarchy.levels]

    def cycle(level, b):
        A, D, lmax = ops[level]
        if level == len(ops) - 1:
            return hierarchy.coarse_inverse @ b
        x = chebyshev(A, D, lmax, b, jnp.zeros_like(b))
        below = hierarchy.levels[level]
        x = x + below.prolong(cycle(level + 1, below.restrict(b - A(x))))
        return chebyshev(A, D, lmax, b, x)

    return cycle(0, r)


def amg_jax_solve(pattern, values, rhs, tol: float | None = None, maxiter: int | None = None):
    """``x = K^{-1} rhs`` by CG preconditioned with the JAX V-cycle of ``pattern.hierarchy``
    (module docstring); NaN where the true residual misses ``CHECK_FACTOR`` times the
    stopping residual (:func:`stopping_residual`)."""
    if pattern.hierarchy is None:
        raise InvalidParameterError("method 'amg_jax' needs a hierarchy on the system: system = attach_amg(system, params)")
    tol = default_tol(values.dtype) if tol is None else float(tol)
    inv_diag = 1.0 / pattern.diagonal(values)

    def matvec(v):
        return pattern.matvec(values, v)

    def precondition(r):
        return v_cycle(pattern.hierarchy, matvec, inv_diag, r)

    backward = BACKWARD_TOL[jnp.dtype(values.dtype).name]

    def stop_at(x):
        ax_norm = jnp.linalg.norm(pattern.matvec(jnp.abs(values), jnp.abs(x)))
        return stopping_residual(jnp.linalg.norm(rhs), ax_norm, tol, backward, jnp)

    stop = jax.lax.stop_gradient(stop_at(precondition(rhs)))
    x, _ = jax.scipy.sparse.linalg.cg(matvec, rhs, tol=0.0, atol=stop, maxiter=maxiter or max(200, pattern.n // 10),
                                      M=precondition)
    verdict = jax.lax.stop_gradient(jnp.linalg.norm(rhs - matvec(x)) <= CHECK_FACTOR * stop_at(x))
    return jnp.where(verdict, x, jnp.nan)

