"""The jagged block case: ``ROWS`` rows of ``PER_ROW`` whole hexagons of side 1 (every
other row sticks out at each end), clamped on the vertical edges of its left end and
pulled by a uniform traction on the vertical edges of its right end (a few edges
only, so the load is concentrated). Plane strain. The measured quantity is the mean
horizontal displacement of the loaded edges (the load's work-conjugate).

FHEM set-up and the P2 finite element reference of the same polygon (scikit-fem),
shared by the tests and the error-vs-time benchmark.
"""

from __future__ import annotations

import numpy as np
from cantilever import NU, E, clamped_and_pulled
from p2_elasticity import p2_elasticity
from skfem import LinearForm, MeshTri, asm, condense, solve

from jaxdem.geometry.honeycomb import honeycomb_block

PER_ROW, ROWS, TRACTION = 6, 10, 1e-3


def fhem_block(element, n=1, tau=1.0):
    """``(system, params, pull)`` of the block with ``n`` boundary elements per edge;
    ``pull(U)`` is the mean horizontal displacement of the loaded edges."""
    return clamped_and_pulled(honeycomb_block(PER_ROW, ROWS), element, n, "left_end", "right_end", [TRACTION, 0.0],
                              0, tau=tau)


def block_fem(refine=3):
    """``(mean pull of the loaded edges, number of DOF)``: P2 on the block's polygon, each
    hexagon split into 6 triangles and refined ``refine`` times."""
    mesh = honeycomb_block(PER_ROW, ROWS)
    points, triangles = [], []
    for cell, centre in zip(mesh.cells, mesh.centres):
        base = len(points)
        points += [centre] + list(cell * mesh.a + centre)
        triangles += [[base, base + 1 + k, base + 1 + (k + 1) % 6] for k in range(6)]
    points = np.array(points)
    unique, index = np.unique(np.round(points, 9), axis=0, return_inverse=True)
    tri = MeshTri(unique.T, index.ravel()[np.array(triangles)].T).refined(refine)
    ends = mesh.edge_mid[mesh.external]
    x_min, x_max = ends[:, 0].min(), ends[:, 0].max()
    basis, K, end, _ = p2_elasticity(tri, E, NU, lambda x: np.isclose(x[0], x_max))

    @LinearForm
    def horizontal(v, w):
        return v[0]

    weights = asm(horizontal, end)
    u = solve(*condense(K, TRACTION * weights, D=basis.get_dofs(lambda x: np.isclose(x[0], x_min)).all()))
    return float(weights @ u) / float(weights.sum()), int(basis.N)
