"""The P2 plane-strain finite element set-up (scikit-fem) shared by the continuum references."""

from __future__ import annotations

from skfem import Basis, ElementTriP2, ElementVector, FacetBasis, asm
from skfem.models.elasticity import lame_parameters, linear_elasticity


def p2_elasticity(mesh, E, nu, loaded):
    """``(basis, K, facet basis of the facets where loaded(x), (lam, mu))`` on ``mesh``."""
    element = ElementVector(ElementTriP2())
    basis = Basis(mesh, element)
    lam, mu = lame_parameters(E, nu)
    K = asm(linear_elasticity(lam, mu), basis)
    return basis, K, FacetBasis(mesh, element, facets=mesh.facets_satisfying(loaded)), (lam, mu)
