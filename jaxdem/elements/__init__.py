"""Elements of the free hexagon element method (FHEM, paper section 2).

All elements share the DOFs of the paper's constant-element hexagon (one node at
the midpoint of each boundary element, ``(u_x, u_y)``) and return the traction
stiffness ``p = K u``; polygons (clipped cells along straight faces) use the same
code as hexagons:

- ``"trefftz"``: the hybrid-Trefftz polygon, every mode elastic, no parameter (the default);
- ``"vem"``: the virtual element, exact patch test, stabilised higher modes;
- ``"bem"``: the paper's constant-element BEM cell (eq. 2-4);
- ``"bem_equilibrated"``, ``"bem_projected"``: the paper's cell without its rigid-mode defects.
"""

from jaxdem.elements.bem_consistent import bem_consistent_parts, bem_equilibrated_stiffness, bem_projected_stiffness
from jaxdem.elements.bem_hexagon import (
    LOG_REFERENCE,
    PolygonBoundary,
    bem_body_tractions,
    bem_matrices,
    bem_parts,
    bem_stiffness,
    bem_stiffness_from_parts,
    hexagon_boundary,
    hexagon_stiffness,
    hexagon_vertices,
    polygon_boundary,
    polygon_centroid,
)
from jaxdem.elements.kelvin import effective_poisson, kelvin_kernels
from jaxdem.elements.segment_integrals import MOMENTS, segment_moments
from jaxdem.elements.trefftz_polygon import (
    trefftz_body_tractions,
    trefftz_interior_stress,
    trefftz_parts,
    trefftz_stiffness_from_parts,
)
from jaxdem.elements.vem_hexagon import (
    vem_body_tractions,
    vem_hexagon_stiffness,
    vem_parts,
    vem_stiffness,
    vem_stiffness_from_parts,
)

#: element kinds: (material-free parts of a polygon boundary, traction stiffness from the parts,
#: body-force tractions from the parts)
ELEMENTS = {"bem": (bem_parts, bem_stiffness_from_parts, bem_body_tractions),
            "bem_equilibrated": (bem_consistent_parts, bem_equilibrated_stiffness, bem_body_tractions),
            "bem_projected": (bem_consistent_parts, bem_projected_stiffness, bem_body_tractions),
            "vem": (vem_parts, vem_stiffness_from_parts, vem_body_tractions),
            "trefftz": (trefftz_parts, trefftz_stiffness_from_parts, trefftz_body_tractions)}

#: elements whose stiffness is symmetric (Cholesky, float32-capable)
SYMMETRIC = frozenset({"vem", "trefftz"})

__all__ = [
    "ELEMENTS", "LOG_REFERENCE", "MOMENTS", "SYMMETRIC", "PolygonBoundary", "bem_body_tractions", "bem_consistent_parts",
    "bem_equilibrated_stiffness", "bem_matrices", "bem_parts", "bem_projected_stiffness", "bem_stiffness",
    "bem_stiffness_from_parts", "effective_poisson", "hexagon_boundary", "hexagon_stiffness", "hexagon_vertices",
    "kelvin_kernels", "polygon_boundary", "polygon_centroid", "segment_moments", "trefftz_body_tractions", "trefftz_interior_stress", "trefftz_parts",
    "trefftz_stiffness_from_parts", "vem_body_tractions", "vem_hexagon_stiffness", "vem_parts", "vem_stiffness",
    "vem_stiffness_from_parts",
]
