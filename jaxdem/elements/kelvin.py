"""The 2D Kelvin fundamental solution of elastostatics (FHEM, paper section 2.1).

For a unit point force in direction ``i`` at the source ``x``, the displacement
and traction in direction ``k`` at the field point ``y`` (outward normal ``n``)
are, with ``r = y - x``, ``r_i' = r_i / |r|`` and ``dr/dn = r' . n``
(Brebbia, Telles & Wrobel, plane strain)::

    u*_ik = A [ M delta_ik ln(|r| / rho) - r_i' r_k' ],
        A = -1 / (8 pi mu (1 - nu)),  M = 3 - 4 nu,
    p*_ik = B / |r| [ dr/dn ((1 - 2 nu) delta_ik + 2 r_i' r_k')
                      - (1 - 2 nu) (r_i' n_k - r_k' n_i) ],
        B = -1 / (4 pi (1 - nu)).

The paper prints ``u*`` with ``M`` multiplying the whole bracket: that is a typo
(``docs/theory.md``, "Corrections to the paper"); only ``delta_ik ln r`` carries ``M``. ``rho`` is the
reference length of the logarithm. It changes ``u*`` by a constant, which a
self-equilibrated traction field does not feel, but it decides where the
discrete system is singular (the degenerate scale). The hexagon element sets it
to a fixed multiple of the element size (:data:`jaxdem.elements.bem_hexagon.LOG_REFERENCE`).

Plane stress uses the same formulas with ``nu' = nu / (1 + nu)``; ``mu`` is
unchanged.
"""

from __future__ import annotations

import numpy as np

from jaxdem.errors import InvalidParameterError, is_traced


def check_elastic_constants(E, nu) -> None:
    """Named errors for ``E <= 0`` or ``nu`` outside ``(-1, 0.5)``; traced values are
    skipped (the caller checks them on concrete input)."""
    if is_traced(E, nu):
        return
    E_, nu_ = np.asarray(E), np.asarray(nu)
    if not (np.all(np.isfinite(E_)) and np.all(E_ > 0)):
        raise InvalidParameterError(f"Young's modulus must be positive and finite, got {E}")
    if not (np.all(nu_ > -1.0) and np.all(nu_ < 0.5)):
        raise InvalidParameterError(f"Poisson ratio {nu} lies outside (-1, 0.5)")


def effective_poisson(nu, plane: str):
    """The Poisson ratio that enters the plane-strain kernels."""
    if plane == "strain":
        return nu
    if plane == "stress":
        return nu / (1.0 + nu)
    raise ValueError(f"plane must be 'strain' or 'stress', got {plane!r}")


def kelvin_kernels(x, y, n, nu, mu=1.0, rho=1.0):
    """``u*`` and ``p*`` of the module docstring (NumPy; quadrature reference).

    **Arguments:** `x` source ``(2,)``, `y` field points ``(q, 2)``, `n` outward
    normals ``(q, 2)``, `nu` (plane strain), `mu`, `rho`.

    **Returns:** ``u*, p*`` of shape ``(q, 2, 2)``, indexed ``[q, i, k]``.
    """
    r = np.asarray(y) - np.asarray(x)
    R = np.linalg.norm(r, axis=-1)
    rd = r / R[:, None]
    eye = np.eye(2)
    A = -1.0 / (8.0 * np.pi * mu * (1.0 - nu))
    B = -1.0 / (4.0 * np.pi * (1.0 - nu))
    rr = rd[:, :, None] * rd[:, None, :]
    u = A * ((3.0 - 4.0 * nu) * np.log(R / rho)[:, None, None] * eye - rr)
    drdn = np.sum(rd * n, axis=-1)
    rn = rd[:, :, None] * n[:, None, :]
    p = (B / R)[:, None, None] * (
        drdn[:, None, None] * ((1.0 - 2.0 * nu) * eye + 2.0 * rr) - (1.0 - 2.0 * nu) * (rn - np.swapaxes(rn, 1, 2))
    )
    return u, p
