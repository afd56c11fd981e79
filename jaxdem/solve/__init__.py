"""Linear algebra and static solves: fixed-pattern sparse assembly, direct and Krylov
backends with adjoint gradients, and the checked static front end."""

from .linear import default_method, linear_solve
from .sparse import SparsePattern, build_pattern
from .static import StaticSolution, solve, solve_static

__all__ = [
    "SparsePattern", "StaticSolution", "build_pattern", "default_method", "linear_solve",
    "solve", "solve_static",
]
