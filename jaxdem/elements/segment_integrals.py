"""Closed-form integrals of the Kelvin kernels over a straight boundary element.

Constant boundary elements (eq. 2) need ``int_e u*_ik dGamma`` and
``int_e p*_ik dGamma`` over a straight segment ``e`` for a source ``x`` at the
midpoint of some segment. The paper's Appendix A.1-A.5 versions contain typos
(``docs/theory.md``, "Corrections to the paper"). The forms below are derived afresh and tested against
adaptive quadrature to round-off (``tests/test_bem_hexagon.py``).

Local frame of the segment: midpoint ``m``, half length ``l``, unit tangent ``t``,
outward normal ``n``. Put ``r = y - x = xi t + h n`` with ``h = n . (m - x)`` and
``xi`` running over ``[xi1, xi2] = t . (m - x) -/+ l``. Write ``[f]`` for
``f(xi2) - f(xi1)``, ``R^2 = xi^2 + h^2``, and

    theta = [atan(xi / h)] = atan2(h (xi2 - xi1), h^2 + xi1 xi2),

the angle the segment subtends at ``x``. That form is continuous through
``h = 0``, where it is 0 for collinear segments. The geometric moments are::

    I_ln = int ln R       = [xi ln R - xi] + h theta
    I_tt = int xi^2 / R^2 = (xi2 - xi1) - h theta
    I_tn = int xi h / R^2 = h [ln R]
    I_nn = int h^2 / R^2  = h theta
    J_tt = int h xi^2 / R^4 = [-h xi / (2 R^2)] + theta / 2
    J_tn = int h^2 xi / R^4 = [-h^2 / (2 R^2)]
    J_nn = int h^3 / R^4    = [ h xi / (2 R^2)] + theta / 2
    L    = int xi / R^2     = [ln R]

and with ``S_ab = a_i b_k + ...`` they give::

    int u*_ik = A [M delta_ik (I_ln - 2 l ln rho) - (t t I_tt + (t n + n t) I_tn + n n I_nn)_ik]
    int p*_ik = B [(1 - 2 nu) delta_ik theta + 2 (t t J_tt + (t n + n t) J_tn + n n J_nn)_ik
                   - (1 - 2 nu) (t_i n_k - t_k n_i) L].

For the self element (``x = m``) the Cauchy principal value has ``theta = 0``,
``L = 0`` and ``h = 0``, so ``int p* = 0`` and ``int u*`` keeps only ``I_ln``
and ``I_tt``. This module computes the moments, which depend on geometry only,
with NumPy; :mod:`jaxdem.elements.bem_hexagon` combines them with ``nu`` in JAX.

The body-force term of eq. (2) needs the domain integrals ``int_Omega ln r`` and
``int_Omega r_i r_k / r^2``. With ``div(r (2 ln r - 1) / 4) = ln r`` and
``div(r r_i r_k / r^2) = 2 r_i r_k / r^2`` they become boundary integrals,

    int_Omega ln r       = sum_e h_e int_e (2 ln R - 1) / 4,
    int_Omega r_i r_k/r^2 = sum_e h_e / 2 int_e r_i r_k / R^2,

(``h_e = n . (m - x)``, constant on a straight element, zero on the source's own
edge), whose integrands are smooth: :func:`domain_moments` evaluates them with
Gauss-Legendre quadrature.
"""

from __future__ import annotations

import numpy as np

MOMENTS = ("theta", "I_ln", "I_tt", "I_tn", "I_nn", "J_tt", "J_tn", "J_nn", "L")


def segment_moments(x, mid, half, t, n, self_mask=None, xp=np) -> dict[str, np.ndarray]:
    """Geometric moments (module docstring) for every pair (source, segment).

    **Arguments:**

    - `x`: sources ``(p, 2)``.
    - `mid`, `half`, `t`, `n`: segment midpoints ``(s, 2)``, half lengths ``(s,)``,
      unit tangents and outward normals ``(s, 2)``.
    - `self_mask`: ``(p, s)`` boolean, ``True`` where the source is the midpoint
      of the segment (principal value). Default: detected from coincidence.
    - `xp`: array namespace, ``numpy`` (element set-up) or ``jax.numpy``
      (interior points under autodiff, eq. 7).

    **Returns:** a dict of ``(p, s)`` arrays keyed by :data:`MOMENTS`.
    """
    d = mid[None, :, :] - x[:, None, :]  # m - x
    h = xp.sum(d * n[None], axis=-1)
    c = xp.sum(d * t[None], axis=-1)
    xi1, xi2 = c - half[None], c + half[None]
    if self_mask is None:
        self_mask = (xp.abs(h) <= 1e-14 * half[None]) & (xp.abs(c) <= 1e-14 * half[None])
    theta = xp.where(self_mask, 0.0, xp.arctan2(h * (xi2 - xi1), h**2 + xi1 * xi2))
    R1, R2 = xp.hypot(xi1, h), xp.hypot(xi2, h)
    lnR1, lnR2 = xp.log(R1), xp.log(R2)
    L = xp.where(self_mask, 0.0, lnR2 - lnR1)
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


def domain_moments(x, mid, half, t, n, order: int = 32, xp=np) -> tuple[np.ndarray, np.ndarray]:
    """``int_Omega ln r`` ``(p,)`` and ``int_Omega r_i r_k / r^2`` ``(p, 2, 2)`` over the
    polygon bounded by the segments, for sources ``x`` ``(p, 2)`` inside or on it."""
    g, w = np.polynomial.legendre.leggauss(order)
    y = mid[None, :, None, :] + (half[None, :, None, None] * g[None, None, :, None]) * t[None, :, None, :]
    r = y - x[:, None, None, :]  # (p, s, q, 2)
    h = xp.sum((mid[None] - x[:, None]) * n[None], axis=-1)  # (p, s)
    R2 = xp.sum(r * r, axis=-1)
    weight = (half[None, :, None] * w[None, None, :])
    safe = xp.where(R2 > 0, R2, 1.0)
    ln_term = xp.sum(weight * (xp.log(safe) - 1.0) / 4.0, axis=-1)  # (2 ln R - 1) / 4 with ln R = ln R2 / 2
    rr = xp.sum(weight[..., None, None] * r[..., :, None] * r[..., None, :] / safe[..., None, None], axis=2)
    return xp.sum(h * ln_term, axis=1), 0.5 * xp.einsum("ps,psik->pik", h, rr)
