"""Spring stiffnesses of the triangular lattice from the lab's E and nu (closed form).

Inverse of :func:`jaxdem.solve.lattice_moduli` (``docs/theory.md``, "Exact answers"), for the
regular lattice of equal disks with rotations free:

    k_n = E2 / (sqrt(3) (1 - nu2)),   k_t = E2 (1 - 3 nu2) / (sqrt(3) (1 - nu2^2)),

with the 2D constants ``E2`` (force per length) and ``nu2``: in plane stress
``E2 = E t``, ``nu2 = nu``; in plane strain ``E2 = E t / (1 - nu^2)``,
``nu2 = nu / (1 - nu)``. The lattice reaches ``-1 < nu2 <= 1/3`` only (``k_t >= 0``),
so plane stress allows ``nu <= 1/3`` and plane strain ``nu <= 1/4``; beyond that
there are no non-negative springs and this function says so.
"""

from __future__ import annotations

import numpy as np

from jaxdem.elements.kelvin import check_elastic_constants
from jaxdem.errors import InvalidParameterError


def lattice_springs(E: float, nu: float, thickness: float = 1.0, plane: str = "stress") -> tuple[float, float]:
    """``(k_n, k_t)`` of the triangular lattice with Young's modulus ``E`` and Poisson ratio ``nu``.

    **Arguments:**

    - `E`: Young's modulus (force per area), positive.
    - `nu`: Poisson ratio.
    - `thickness`: out-of-plane thickness ``t`` of the 2D model.
    - `plane`: ``"stress"`` or ``"strain"``.

    **Returns:** ``(k_n, k_t)`` in force per length.

    Raises :class:`InvalidParameterError` for ``E <= 0``, ``nu`` outside ``(-1, 0.5)`` or
    out of the lattice's reach.
    """
    check_elastic_constants(E, nu)
    if not (np.isfinite(thickness) and thickness > 0):
        raise InvalidParameterError(f"thickness must be positive and finite, got {thickness}")
    if plane == "stress":
        E2, nu2, limit = E * thickness, nu, 1.0 / 3.0
    elif plane == "strain":
        E2, nu2, limit = E * thickness / (1.0 - nu**2), nu / (1.0 - nu), 0.25
    else:
        raise InvalidParameterError(f"plane must be 'stress' or 'strain', got {plane!r}")
    if nu2 > 1.0 / 3.0 + 1e-15:
        raise InvalidParameterError(
            f"nu={nu} is out of reach of the triangular lattice in plane {plane} (at most {limit:g}): "
            f"it would need a negative tangential stiffness k_t"
        )
    kn = E2 / (np.sqrt(3.0) * (1.0 - nu2))
    kt = max(E2 * (1.0 - 3.0 * nu2) / (np.sqrt(3.0) * (1.0 - nu2**2)), 0.0)
    return float(kn), float(kt)
