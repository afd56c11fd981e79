"""Cases with exact answers, for the error-against-run-time studies and the stability matrix.

- :func:`affine_block` (SPFC): a triangular lattice whose boundary disks are moved by
  a uniform strain ``u = eps x``. A perfect triangular lattice is centrosymmetric, so
  the affine field with no rotation is an exact equilibrium (the six contacts of a
  disk cancel in pairs, and their moments sum to ``3 (eps_21 - eps_12) = 0`` for a
  symmetric strain): the error of a solve is ``max |u - eps x| / max |eps x|``.
- :func:`tension_block` (FHEM): a honeycomb block in uniaxial tension (plane strain);
  the errors of the apparent ``E' = E / (1 - nu^2)`` and ``nu' = nu / (1 - nu)``. VEM
  cells pass the patch test, so what remains is the penalty's compliance ``~ 0.56 /
  alpha`` and round-off; BEM cells keep their patch error.
- :func:`gravity_column` (FHEM): a laterally confined column under its own weight,
  exact settlement ``rho g H^2 / (2 M)`` with the oedometric modulus ``M``.
- :func:`bonded_chain` (SPFC, incremental): a row of bonded disks pulled apart; the
  hard-law strength is exactly the weakest bond's ``N+``.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from jaxdem.contact.bond import bond_params
from jaxdem.geometry import detect_contacts, triangular_packing
from jaxdem.geometry.honeycomb import honeycomb_rectangle
from jaxdem.models.fhem import edge_nodes, fhem_params, fhem_system, traction_loads
from jaxdem.models.spfc import spfc_params, spfc_system
from jaxdem.solve.incremental import LoadPath

STRAIN = np.array([[1e-3, 2e-4], [2e-4, -4e-4]])  # eps of the affine block (symmetric)


def affine_block(n: int, radius: float = 1.0, kn: float = 1.0, kt: float = 0.5, dtype="float64",
                 strain=STRAIN):
    """``(system, params, error)`` of an ``n x n`` affine lattice block (module docstring);
    ``error(U)`` is the error of the interior disks: displacements relative to the
    largest ``|eps x|``, rotations relative to the largest strain component."""
    packing = triangular_packing(n, n, radius)
    topo = detect_contacts(packing, [], contact_tol=1e-6)
    x = packing.x - packing.x.mean(axis=0)
    edge = topo.coordination()[: packing.n] < 6  # every disk without its six neighbours is moved
    fixed = np.zeros((packing.n, 3), bool)
    fixed[edge] = True
    system = spfc_system(topo, fixed=fixed, dtype=jnp.dtype(dtype))
    exact = np.column_stack([x @ np.asarray(strain).T, np.zeros(packing.n)])
    params = spfc_params(system, kn, kt, prescribed=np.where(fixed, exact, 0.0))
    scale = np.array([np.abs(exact[:, :2]).max()] * 2 + [np.abs(strain).max()])

    def error(U):
        U = np.asarray(U, dtype=np.float64)
        return float((np.abs(U[~edge] - exact[~edge]) / scale).max())

    return system, params, error


def _faces(mesh):
    return {f: mesh.external[mesh.face == f] for f in ("left", "right", "top", "bottom")}


def tension_block(element: str = "vem", n: int = 8, E: float = 1.0, nu: float = 0.25, alpha=None,
                  a: float = 1.0, stress: float = 1e-3, dtype: str = "float64", per_edge: int = 1):
    """``(system, params, errors)`` of the ``n x n`` FHEM block in tension (module
    docstring), ``per_edge`` boundary elements per cell edge; ``errors(U)`` returns the
    relative errors of ``E'`` and ``nu'`` (of ``-eps_y / eps_x`` itself for ``nu = 0``)."""
    mesh = honeycomb_rectangle(n, n, a)
    edges = _faces(mesh)
    side = {f: edge_nodes(e, per_edge) for f, e in edges.items()}
    fixed = np.zeros((mesh.edge_cell.size * per_edge, 2), bool)
    fixed[side["left"], 0] = True
    fixed[edge_nodes(edges["left"][[np.argmin(mesh.edge_mid[edges["left"], 1])]], per_edge)[0], 1] = True
    system = fhem_system(mesh, element, fixed=fixed, n=per_edge, dtype=dtype)
    load = traction_loads(system, edges["right"], [stress * E, 0.0])
    params = fhem_params(system, E, nu, alpha=alpha, load=load)

    def errors(U):
        U = np.asarray(U, dtype=np.float64)
        eps_x = U[side["right"], 0].mean() / mesh.width
        eps_y = (U[side["top"], 1].mean() - U[side["bottom"], 1].mean()) / mesh.height
        e_error = stress * E / eps_x / (E / (1 - nu**2)) - 1.0
        nu_error = -eps_y / eps_x / (nu / (1 - nu)) - 1.0 if nu != 0 else -eps_y / eps_x
        return float(e_error), float(nu_error)

    return system, params, errors


def gravity_column(element: str, rows: int, E: float = 2.0, nu: float = 0.25, rho_g: float = 1e-3):
    """``(system, params, error)``: the confined column of ``rows`` cell rows (module
    docstring); ``error(U)`` is the relative error of the mean top settlement."""
    mesh = honeycomb_rectangle(max(rows // 2, 1), rows, 8.0 / rows)
    side = _faces(mesh)
    fixed = np.zeros((mesh.edge_cell.size, 2), bool)
    fixed[side["bottom"], 1] = fixed[side["left"], 0] = fixed[side["right"], 0] = True
    system = fhem_system(mesh, element, fixed=fixed)
    params = fhem_params(system, E, nu, body_force=[0.0, -rho_g])
    M = E * (1 - nu) / ((1 + nu) * (1 - 2 * nu))
    exact = -rho_g * mesh.height**2 / (2 * M)

    def error(U):
        return float(np.asarray(U)[side["top"], 1].mean() / exact - 1.0)

    return system, params, error


def bonded_chain(strengths, steps: int, width: float = 0.0, kn: float = 1.0):
    """``(system, law, path, exact)``: a row of ``len(strengths) + 1`` touching disks of
    radius 1 (2 DOF each), the first held, the last pulled along the row to 1.5 times
    the weakest bond's breaking elongation (times the bonds in series) over ``steps``
    increments; bond ``k``
    has tensile strength ``strengths[k]`` and no cohesive limit in play. ``exact`` is
    the hard-law strength ``min(strengths)``."""

    strengths = np.asarray(strengths, dtype=np.float64)
    packing = triangular_packing(len(strengths) + 1, 1, 1.0)
    topo = detect_contacts(packing, [], contact_tol=1e-6)
    fixed = np.zeros((packing.n, 2), bool)
    fixed[0] = fixed[-1] = True
    system = spfc_system(topo, rotations=False, fixed=fixed)
    order = np.argsort(packing.x[:, 0])
    if not np.array_equal(order, np.arange(packing.n)):
        raise AssertionError("the chain's disks are not ordered along x")
    law = bond_params(topo.n_contacts, kn=kn, kt=kn, tensile=strengths[np.minimum(topo.i, topo.j)],
                      cohesion=10 * strengths.max(), width=width)
    pull = 1.5 * strengths.min() / kn * len(strengths)
    presc = np.zeros((steps, packing.n, 2))
    presc[:, -1, 0] = pull * np.arange(1, steps + 1) / steps
    return system, law, LoadPath(jnp.zeros_like(jnp.asarray(presc)), jnp.asarray(presc)), float(strengths.min())
