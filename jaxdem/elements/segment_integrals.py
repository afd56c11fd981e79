"""Closed-form integrals of the Kelvin kernels over a straight boundary element.

Constant boundary elements (eq. 2) need ``int_e u*_ik dGamma`` and
``int_e p*_ik dGamma`` over a straight segment ``e`` for a source ``x`` at the
midpoint of some segment. The paper's Appendix A.1-A.5 versions contain typos
(DESIGN.md section 2). The forms below are derived afresh and tested against
adaptive quadrature to round-off (``tests/test_bem_hexagon.py``).

Local frame of the segment: midpoint ``m``, half length ``l``, unit tangent ``t``,
outward normal ``n``. Put ``r = y - x = xi t + h n`` with ``h = n . (m - x)`` and
``xi`` running over ``[xi1, xi2] = t . (m - x) -/+ l``. Write ``[f]`` for
``f(xi2) - f(xi1)``, ``R^2 = xi^2 + h^2``, and

    theta = [atan(xi / h)] = atan2(h (xi2 - xi1), h^2 + xi1 xi2),

the angle the segment subtends at ``x``. That form is continuous through
``h = 0``, where it is 0 for collinear segments. The geometric moments are

    I_ln = int ln R       = [xi ln R - xi] + h theta
    I_tt = int xi^2 / R^2 = (xi2 - xi1) - h theta
    I_tn = int xi h / R^2 = h [ln R]
    I_nn = int h^2 / R^2  = h theta
    J_tt = int h xi^2 / R^4 = [-h xi / (2 R^2)] + theta / 2
    J_tn = int h^2 xi / R^4 = [-h^2 / (2 R^2)]
    J_nn = int h^3 / R^4    = [ h xi / (2 R^2)] + theta / 2
    L    = int xi / R^2     = [ln R]

and with ``S_ab = a_i b_k + ...`` they give

    int u*_ik = A [M delta_ik (I_ln - 2 l ln rho) - (t t I_tt + (t n + n t) I_tn + n n I_nn)_ik]
    int p*_ik = B [(1 - 2 nu) delta_ik theta + 2 (t t J_tt + (t n + n t) J_tn + n n J_nn)_ik
                   - (1 - 2 nu) (t_i n_k - t_k n_i) L].

For the self element (``x = m``) the Cauchy principal value has ``theta = 0``,
``L = 0`` and ``h = 0``, so ``int p* = 0`` and ``int u*`` keeps only ``I_ln``
and ``I_tt``. This module computes the moments, which depend on geometry only,
with NumPy; :mod:`jaxdem.elements.bem_hexagon` combines them with ``nu`` in JAX.
"""

from __future__ import annotations

import numpy as np

MOMENTS = ("theta", "I_ln", "I_tt", "I_tn", "I_nn", "J_tt", "J_tn", "J_nn", "L")


def segment_moments(x, mid, half, t, n, self_mask=None) -> dict[str, np.ndarray]:
    """Geometric moments (module docstring) for every pair (source, segment).

    **Arguments:**

    - `x`: sources ``(p, 2)``.
    - `mid`, `half`, `t`, `n`: segment midpoints ``(s, 2)``, half lengths ``(s,)``,
      unit tangents and outward normals ``(s, 2)``.
    - `self_mask`: ``(p, s)`` boolean, ``True`` where the source is the midpoint
      of the segment (principal value). Default: detected from coincidence.

    **Returns:** a dict of ``(p, s)`` arrays keyed by :data:`MOMENTS`.
    """
    d = mid[None, :, :] - x[:, None, :]  # m - x
    h = np.sum(d * n[None], axis=-1)
    c = np.sum(d * t[None], axis=-1)
    xi1, xi2 = c - half[None], c + half[None]
    if self_mask is None:
        self_mask = (np.abs(h) <= 1e-14 * half[None]) & (np.abs(c) <= 1e-14 * half[None])
    theta = np.where(self_mask, 0.0, np.arctan2(h * (xi2 - xi1), h**2 + xi1 * xi2))
    R1, R2 = np.hypot(xi1, h), np.hypot(xi2, h)
    lnR1, lnR2 = np.log(R1), np.log(R2)
    L = np.where(self_mask, 0.0, lnR2 - lnR1)
    return {
        "theta": theta,
        "I_ln": (xi2 * lnR2 - xi2) - (xi1 * lnR1 - xi1) + h * theta,
        "I_tt": (xi2 - xi1) - h * theta,
        "I_tn": h * L,
        "I_nn": h * theta,
        "J_tt": -h * (xi2 / (2 * R2**2) - xi1 / (2 * R1**2)) + theta / 2,
        "J_tn": -(h**2) * (1 / (2 * R2**2) - 1 / (2 * R1**2)),
        "J_nn": h * (xi2 / (2 * R2**2) - xi1 / (2 * R1**2)) + theta / 2,
        "L": L,
    }
