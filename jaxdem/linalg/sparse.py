"""Sparse matrices with a fixed pattern, assembled from per-contact blocks.

A stiffness matrix ``K`` of size ``n x n`` is stored as COO values on a pattern
``(rows, cols)`` of ``nnz`` unique entries, built once on the host from the DOF
lists of the element blocks (contacts, hexagons, interface springs; one or
several groups of equal block size). Assembly inside ``jit`` is a ``segment_sum``
of the ``(n_blocks, m, m)`` block values of each group into the ``nnz`` slots, so
``K``'s shape never changes and one compiled function serves every parameter
value, batch member and load step. The pattern always holds the full diagonal,
which is where prescribed DOFs get their unit pivot.

Shapes: ``rows, cols: (nnz,) int32``; ``slots``: one ``(n_blocks, m*m) int32``
array per group, mapping entry ``(a, b)`` of block ``e`` to ``slots[e, a*m + b]``;
``diag: (n,) int32``.

A pattern may also carry what multigrid needs (:mod:`jaxdem.linalg.amg`): the
assembly's rigid-body modes ``near_null`` ``(n, 3)`` in the solver's DOFs and the
DOFs per node ``block`` (host path), and a device-side ``hierarchy``
(:func:`jaxdem.solve.amg_system.attach_amg`).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp
from jaxtyping import Array, Float, Int


def coo_matvec(values, rows, cols, x, n: int):
    """``A @ x`` for the ``n``-row COO matrix ``A[rows, cols] = values`` (inside ``jit``;
    ``cols, rows`` swapped give ``A^T @ x``)."""
    return jax.ops.segment_sum(values * x[cols], rows, num_segments=n)


class SparsePattern(eqx.Module):
    """A fixed COO sparsity pattern with the scatter map of its blocks."""

    rows: Int[Array, " nnz"]
    cols: Int[Array, " nnz"]
    slots: tuple[Int[Array, "blocks mm"], ...]
    diag: Int[Array, " n"]
    n: int = eqx.field(static=True)
    near_null: Float[Array, "n 3"] | None = None
    block: int = eqx.field(static=True, default=1)
    hierarchy: eqx.Module | None = None

    @property
    def nnz(self) -> int:
        return int(self.rows.shape[0])

    def assemble(self, *blocks: Float[Array, "blocks m m"]) -> Float[Array, " nnz"]:
        """Sum the block values of each group (in build order) into the ``nnz`` slots."""
        values = jnp.concatenate([b.reshape(-1) for b in blocks])
        slots = jnp.concatenate([s.reshape(-1) for s in self.slots])
        return jax.ops.segment_sum(values, slots, num_segments=self.nnz)

    def assemble_group(self, group: int, blocks: Float[Array, "blocks m m"]) -> Float[Array, " nnz"]:
        """Scatter the blocks of one group only (the others count as zero)."""
        return jax.ops.segment_sum(blocks.reshape(-1), self.slots[group].reshape(-1), num_segments=self.nnz)

    def matvec(self, values: Float[Array, " nnz"], x: Float[Array, " n"]) -> Float[Array, " n"]:
        """``K @ x`` for ``K`` given by ``values`` on this pattern."""
        return coo_matvec(values, self.rows, self.cols, x, self.n)

    def diagonal(self, values: Float[Array, " nnz"]) -> Float[Array, " n"]:
        return values[self.diag]

    def to_scipy(self, values):
        """The matrix as ``scipy.sparse.csc_matrix`` (host; for references and checks)."""
        return sp.csc_matrix(
            (np.asarray(values), (np.asarray(self.rows), np.asarray(self.cols))), shape=(self.n, self.n)
        )


def build_pattern(dofs, n: int, near_null=None, block: int = 1) -> SparsePattern:
    """Pattern of ``sum_e P_e^T k_e P_e`` for blocks with global DOF lists ``dofs``.

    **Arguments:**

    - `dofs`: ``(n_blocks, m)`` global DOF indices of each block, or a list of
      such arrays (one per group; block sizes may differ between groups).
    - `n`: total number of DOFs.
    - `near_null`, `block`: the rigid-body modes ``(n, 3)`` and the DOFs per node,
      for multigrid (module docstring); ``None`` where unknown.

    **Returns:** the :class:`SparsePattern` (diagonal always included).
    """
    groups = [np.asarray(d, dtype=np.int64) for d in (dofs if isinstance(dofs, (list, tuple)) else [dofs])]
    keys, sizes = [], []
    for d in groups:
        m = d.shape[1]
        keys.append(np.repeat(d, m, axis=1).ravel() * n + np.tile(d, (1, m)).ravel())
        sizes.append(keys[-1].size)
    eye = np.arange(n)
    unique, inverse = np.unique(np.concatenate(keys + [eye * n + eye]), return_inverse=True)
    if unique.size >= 2**31:
        raise ValueError("pattern too large for int32 indices")
    bounds = np.cumsum([0] + sizes)
    slots = tuple(jnp.asarray(inverse[a:b].reshape(d.shape[0], d.shape[1] ** 2), dtype=jnp.int32)
                  for a, b, d in zip(bounds, bounds[1:], groups))
    return SparsePattern(
        rows=jnp.asarray(unique // n, dtype=jnp.int32),
        cols=jnp.asarray(unique % n, dtype=jnp.int32),
        slots=slots,
        diag=jnp.asarray(inverse[bounds[-1]:], dtype=jnp.int32),
        n=int(n),
        near_null=None if near_null is None else jnp.asarray(near_null),
        block=int(block),
    )
