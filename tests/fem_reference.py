"""Continuum reference solutions by the finite element method (scikit-fem, P2 triangles)."""

from __future__ import annotations

import numpy as np
from skfem import Basis, ElementTriP2, ElementVector, FacetBasis, LinearForm, MeshTri, asm, condense, solve
from skfem.models.elasticity import lame_parameters, linear_elasticity


def cantilever_tip(length, height, E, nu, traction, refine=4):
    """Mean vertical displacement of the free end of a plane-strain cantilever,
    clamped at ``x = 0``, with a uniform shear traction on ``x = length``."""
    mesh = MeshTri.init_tensor(np.linspace(0, length, int(8 * length / height) + 1),
                               np.linspace(0, height, 9)).refined(refine - 2)
    element = ElementVector(ElementTriP2())
    basis = Basis(mesh, element)
    lam, mu = lame_parameters(E, nu)
    K = asm(linear_elasticity(lam, mu), basis)
    end = FacetBasis(mesh, element, facets=mesh.facets_satisfying(lambda x: np.isclose(x[0], length)))

    @LinearForm
    def vertical(v, w):
        return v[1]

    weights = asm(vertical, end)
    u = solve(*condense(K, traction * weights, D=basis.get_dofs(lambda x: np.isclose(x[0], 0.0)).all()))
    return float(weights @ u) / height
