"""The plane-strain cantilever case: FHEM set-up and the P2 finite element continuum
reference (scikit-fem), shared by the tests and the error-vs-time benchmark.

Beam ``LENGTH x HEIGHT``, clamped at ``x = 0``, uniform shear traction
``TRACTION`` on ``x = LENGTH``; the measured quantity is the mean vertical
displacement of the free end.
"""

from __future__ import annotations

import numpy as np
from p2_elasticity import p2_elasticity
from skfem import LinearForm, MeshTri, asm, condense, solve

from jaxdem.geometry.honeycomb import honeycomb_rectangle
from jaxdem.models.fhem import edge_nodes, fhem_params, fhem_system

LENGTH, HEIGHT, E, NU, TRACTION = 16 * np.sqrt(3.0), 6.0, 1.0, 0.25, -1e-3


def fhem_cantilever(rows, element, n=1, dtype="float64"):
    """``(system, params, tip)`` of the FHEM cantilever with ``rows`` cells through the
    depth (side ``a = 4 / rows``), ``n`` boundary elements per cell edge; ``tip(U)``
    averages the end deflection."""
    mesh = honeycomb_rectangle(4 * rows, rows, 4.0 / rows)
    nodes = mesh.edge_cell.size * n
    left = edge_nodes(mesh.external[mesh.face == "left"], n)
    right = edge_nodes(mesh.external[mesh.face == "right"], n)
    fixed = np.zeros((nodes, 2), dtype=bool)
    fixed[left] = True
    system = fhem_system(mesh, element, fixed=fixed, n=n, dtype=dtype)
    length = np.asarray(system.node_length)[right] * mesh.a
    load = np.zeros((nodes, 2))
    load[right, 1] = TRACTION * length
    weights = length / length.sum()

    def tip(U):
        return float(np.sum(np.asarray(U)[right, 1] * weights))

    return system, fhem_params(system, E, NU, load=load), tip


def cantilever_tip(length, height, E, nu, traction, refine=4):
    """Mean vertical displacement of the free end of a plane-strain cantilever,
    clamped at ``x = 0``, with a uniform shear traction on ``x = length``."""
    return cantilever_fem(length, height, E, nu, traction, refine)[0]


def cantilever_fem(length, height, E, nu, traction, refine=4):
    """``(tip deflection, number of DOF)`` of :func:`cantilever_tip`."""
    mesh = MeshTri.init_tensor(np.linspace(0, length, int(8 * length / height) + 1),
                               np.linspace(0, height, 9)).refined(refine - 2)
    basis, K, end, _ = p2_elasticity(mesh, E, nu, lambda x: np.isclose(x[0], length))

    @LinearForm
    def vertical(v, w):
        return v[1]

    weights = asm(vertical, end)
    u = solve(*condense(K, traction * weights, D=basis.get_dofs(lambda x: np.isclose(x[0], 0.0)).all()))
    return float(weights @ u) / height, int(basis.N)
