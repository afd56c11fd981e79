"""Elements of the free hexagon element method (FHEM, paper section 2).

Both elements share the DOFs of the paper's constant-element hexagon (one node at
the midpoint of each boundary element, ``(u_x, u_y)``) and return the traction
stiffness ``p = K u``; polygons (clipped cells along straight faces) use the same
code as hexagons.
"""

from .bem_hexagon import (
    LOG_REFERENCE, PolygonBoundary, bem_body_tractions, bem_matrices, bem_parts, bem_stiffness, bem_stiffness_from_parts,
    hexagon_boundary, hexagon_stiffness, hexagon_vertices, polygon_boundary,
)
from .kelvin import effective_poisson, kelvin_kernels
from .segment_integrals import MOMENTS, segment_moments
from .vem_hexagon import vem_body_tractions, vem_hexagon_stiffness, vem_parts, vem_stiffness, vem_stiffness_from_parts

#: element kinds: (material-free parts of a polygon boundary, traction stiffness from the parts,
#: body-force tractions from the parts)
ELEMENTS = {"bem": (bem_parts, bem_stiffness_from_parts, bem_body_tractions),
            "vem": (vem_parts, vem_stiffness_from_parts, vem_body_tractions)}

__all__ = [
    "ELEMENTS", "LOG_REFERENCE", "MOMENTS", "PolygonBoundary", "bem_body_tractions", "bem_matrices", "bem_parts", "bem_stiffness",
    "bem_stiffness_from_parts", "effective_poisson", "hexagon_boundary", "hexagon_stiffness", "hexagon_vertices",
    "kelvin_kernels", "polygon_boundary", "segment_moments", "vem_body_tractions", "vem_hexagon_stiffness", "vem_parts", "vem_stiffness",
    "vem_stiffness_from_parts",
]
