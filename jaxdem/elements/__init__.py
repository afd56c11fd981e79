"""Elements of the free hexagon element method (FHEM, paper section 2)."""

from .bem_hexagon import LOG_REFERENCE, bem_matrices, hexagon_boundary, hexagon_stiffness
from .kelvin import effective_poisson, kelvin_kernels
from .segment_integrals import MOMENTS, segment_moments
from .vem_hexagon import vem_hexagon_stiffness

__all__ = [
    "LOG_REFERENCE", "MOMENTS", "bem_matrices", "effective_poisson", "hexagon_boundary", "hexagon_stiffness",
    "kelvin_kernels", "segment_moments", "vem_hexagon_stiffness",
]
