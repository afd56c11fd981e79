"""Sparse matrices with a fixed pattern, assembled from per-contact blocks.

A stiffness matrix ``K`` of size ``n x n`` is stored as COO values on a pattern
``(rows, cols)`` of ``nnz`` unique entries, built once on the host from the DOF
lists of the element blocks (contacts, hexagons). Assembly inside ``jit`` is a
single ``segment_sum`` of the ``(n_blocks, m, m)`` block values into the ``nnz``
slots, so ``K``'s shape never changes and one compiled function serves every
parameter value, batch member and load step. The pattern always holds the full
diagonal, which is where prescribed DOFs get their unit pivot.

Shapes: ``rows, cols: (nnz,) int32``; ``slots: (n_blocks, m*m) int32`` maps block
entry ``(a, b)`` of block ``e`` to ``slots[e, a*m + b]``; ``diag: (n,) int32``.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int


class SparsePattern(eqx.Module):
    """A fixed COO sparsity pattern with the scatter map of its blocks."""

    rows: Int[Array, " nnz"]
    cols: Int[Array, " nnz"]
    slots: Int[Array, "blocks mm"]
    diag: Int[Array, " n"]
    n: int = eqx.field(static=True)

    @property
    def nnz(self) -> int:
        return int(self.rows.shape[0])

    def assemble(self, blocks: Float[Array, "blocks m m"]) -> Float[Array, " nnz"]:
        """Sum block values into the pattern's ``nnz`` slots."""
        return jax.ops.segment_sum(blocks.reshape(-1), self.slots.reshape(-1), num_segments=self.nnz)

    def matvec(self, values: Float[Array, " nnz"], x: Float[Array, " n"]) -> Float[Array, " n"]:
        """``K @ x`` for ``K`` given by ``values`` on this pattern."""
        return jax.ops.segment_sum(values * x[self.cols], self.rows, num_segments=self.n)

    def diagonal(self, values: Float[Array, " nnz"]) -> Float[Array, " n"]:
        return values[self.diag]

    def to_scipy(self, values):
        """The matrix as ``scipy.sparse.csc_matrix`` (host; for references and checks)."""
        import scipy.sparse as sp

        return sp.csc_matrix(
            (np.asarray(values), (np.asarray(self.rows), np.asarray(self.cols))), shape=(self.n, self.n)
        )


def build_pattern(dofs: np.ndarray, n: int) -> SparsePattern:
    """Pattern of ``sum_e P_e^T k_e P_e`` for blocks with global DOF lists ``dofs``.

    **Arguments:**

    - `dofs`: ``(n_blocks, m)`` global DOF indices of each block.
    - `n`: total number of DOFs.

    **Returns:** the :class:`SparsePattern` (diagonal always included).
    """
    dofs = np.asarray(dofs, dtype=np.int64)
    m = dofs.shape[1]
    r = np.repeat(dofs, m, axis=1).ravel()
    c = np.tile(dofs, (1, m)).ravel()
    eye = np.arange(n)
    keys = np.concatenate([r * n + c, eye * n + eye])
    unique, inverse = np.unique(keys, return_inverse=True)
    if unique.size >= 2**31:
        raise ValueError("pattern too large for int32 indices")
    slots = inverse[: r.size].reshape(dofs.shape[0], m * m)
    diag = inverse[r.size:]
    return SparsePattern(
        rows=jnp.asarray(unique // n, dtype=jnp.int32),
        cols=jnp.asarray(unique % n, dtype=jnp.int32),
        slots=jnp.asarray(slots, dtype=jnp.int32),
        diag=jnp.asarray(diag, dtype=jnp.int32),
        n=int(n),
    )
