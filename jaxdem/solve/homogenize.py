"""Effective elastic moduli of SPFC assemblies.

- :func:`lattice_moduli`: the closed form for a regular triangular lattice of
  equal disks with rotations free (``docs/theory.md``, "Exact answers"), 2D moduli (force per
  length): ``E = 2 sqrt(3) k_n (k_n + k_t) / (3 k_n + k_t)``,
  ``nu = (k_n - k_t) / (3 k_n + k_t)``.
- :func:`periodic_moduli`: the numerical homogenisation of any periodic cell.
  A macroscopic strain ``eps`` enters every contact as the eigenforce
  ``lambda = (k_n n, k_t t) . eps . branch`` (eq. 10-11: the jump of the affine
  field), the periodic fluctuation is solved statically with one disk held, and
  the cell stress is ``sigma = sym(sum_c branch_c (x) (N n + Q t)_c) / A``. Three
  unit strains give the 3x3 stiffness ``C`` (Voigt, engineering shear), and
  ``E = 1 / S_11``, ``nu = -S_12 / S_11`` with ``S = C^-1``. Pure and differentiable
  in ``kn, kt``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxdem.errors import is_traced
from jaxdem.geometry.contacts import ContactTopology
from jaxdem.models.checks import check_supports
from jaxdem.models.spfc import spfc_params, spfc_system
from jaxdem.solve.static import solve_static

_UNIT_STRAINS = np.array([[[1.0, 0.0], [0.0, 0.0]], [[0.0, 0.0], [0.0, 1.0]], [[0.0, 0.5], [0.5, 0.0]]])


def lattice_moduli(kn, kt):
    """Exact 2D ``(E, nu)`` of the regular triangular lattice (rotations free)."""
    return 2.0 * np.sqrt(3.0) * kn * (kn + kt) / (3.0 * kn + kt), (kn - kt) / (3.0 * kn + kt)


def periodic_moduli(topology: ContactTopology, kn, kt, rotations: bool = True, method: str = "auto"):
    """Homogenised ``(E, nu, C)`` of a periodic cell (module docstring).

    **Arguments:**

    - `topology`: a periodic contact topology (``detect_contacts(..., cell=...)``).
    - `kn`, `kt`: scalar or ``(nc,)`` spring stiffnesses.
    - `rotations`: disk rotations as DOFs (turn off for ``k_t = 0``).
    - `method`: linear solver.

    **Returns:** ``E`` (force per length), ``nu`` and ``C`` ``(3, 3)``.

    Raises :class:`~jaxdem.errors.RigidBodyModeError` for disks the cell does not
    hold (a single contact: remove rattlers with ``remove_floating(..., cell=cell)``);
    the check needs concrete stiffnesses (it is skipped under tracing: call once outside).
    """
    if topology.cell is None:
        raise ValueError("periodic_moduli needs a periodic topology (detect_contacts(..., cell=...))")
    fixed = np.zeros((topology.n_bodies, 3 if rotations else 2), dtype=bool)
    fixed[0, :2] = True  # remove the two translations of the periodic fluctuation
    system = spfc_system(topology, rotations=rotations, fixed=fixed)
    if not is_traced(kn, kt):
        check_supports(system, spfc_params(system, kn, kt))
    area = float(np.prod(topology.cell))
    normal = jnp.asarray(topology.normal)
    frame = jnp.stack([normal, jnp.stack([-normal[:, 1], normal[:, 0]], axis=1)], axis=1)  # (nc, 2, 2)
    branch = jnp.asarray(topology.branch)

    def stress(strain, kn, kt):
        params = spfc_params(system, kn, kt)
        affine = jnp.einsum("cre,ef,cf->cr", frame, strain, branch)
        params = spfc_params(system, params.kn, params.kt, eigen=jnp.stack([params.kn, params.kt], 1) * affine)
        force = solve_static(system, params, method).contact_force
        sigma = jnp.einsum("ce,cr,crf->ef", branch, force, frame) / area
        sigma = 0.5 * (sigma + sigma.T)
        return jnp.array([sigma[0, 0], sigma[1, 1], sigma[0, 1]])

    C = jax.vmap(stress, in_axes=(0, None, None))(jnp.asarray(_UNIT_STRAINS), kn, kt).T
    S = jnp.linalg.inv(C)
    return 1.0 / S[0, 0], -S[0, 1] / S[0, 0], C
