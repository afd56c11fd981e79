"""Linear algebra on a fixed sparse pattern, knowing no model.

- :mod:`jaxdem.linalg.sparse`: the fixed-pattern COO assembly and matvec;
- :mod:`jaxdem.linalg.cholesky`: sparse Cholesky (cholespy) with cached factorisations;
- :mod:`jaxdem.linalg.amg`: smoothed-aggregation AMG (pyamg) preconditioned CG and GMRES,
  and a JAX V-cycle for accelerators;
- :mod:`jaxdem.linalg.linear`: :func:`linear_solve`, one front end for every backend, with
  implicit (adjoint) gradients through ``custom_linear_solve``.
"""

from jaxdem.linalg.linear import default_method, linear_solve
from jaxdem.linalg.sparse import SparsePattern, build_pattern

__all__ = ["SparsePattern", "build_pattern", "default_method", "linear_solve"]
