"""Solves of the models' systems: the checked static front end, FHEM statics, periodic
homogenisation, incremental paths with contact laws, sequentially linear and exact
brittle strengths, and the AMG hierarchy of a system. The linear algebra they call is
:mod:`jaxdem.linalg` (re-exported here: ``linear_solve``, ``SparsePattern``)."""

from jaxdem.linalg.linear import default_method, linear_solve
from jaxdem.linalg.sparse import SparsePattern, build_pattern
from jaxdem.solve.amg_system import attach_amg, system_matrix
from jaxdem.solve.homogenize import lattice_moduli, periodic_moduli
from jaxdem.solve.static import StaticSolution, solve, solve_static

__all__ = [
    "SparsePattern", "StaticSolution", "attach_amg", "build_pattern", "default_method", "lattice_moduli",
    "linear_solve", "periodic_moduli", "solve", "solve_static", "system_matrix",
]
