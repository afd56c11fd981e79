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
    return clamped_and_pulled(mesh, element, n, "left", "right", [0.0, TRACTION], 1, dtype=dtype)


def clamped_and_pulled(mesh, element, n, clamped, loaded, traction, component, tau=1.0, dtype="float64"):
    """``(system, params, gauge)``: the FHEM model of ``mesh`` (``E``, ``NU``) with the face
    ``clamped`` held and a uniform ``traction`` on the face ``loaded``; ``gauge(U)`` is the
    length-weighted mean displacement ``component`` of the loaded face."""
    nodes = mesh.edge_cell.size * n
    held = edge_nodes(mesh.external[mesh.face == clamped], n)
    pulled = edge_nodes(mesh.external[mesh.face == loaded], n)
    fixed = np.zeros((nodes, 2), dtype=bool)
    fixed[held] = True
    system = fhem_system(mesh, element, fixed=fixed, n=n, dtype=dtype)
    length = np.asarray(system.node_length)[pulled] * mesh.a
    load = np.zeros((nodes, 2))
    load[pulled] = np.asarray(traction) * length[:, None]
    weights = length / length.sum()

    def gauge(U):
        return float(np.sum(np.asarray(U)[pulled, component] * weights))

    return system, fhem_params(system, E, NU, load=load, tau=tau), gauge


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
