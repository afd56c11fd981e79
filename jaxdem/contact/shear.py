"""Shear strength limits of a contact (tension positive; ``N`` normal force or traction).

- Mohr-Coulomb, standard form (``docs/theory.md``): ``tau_max = c - N tan(phi)``;
- the paper's variant (SPFC a), FHEM cone ``K`` for rock):
  ``tau_max = c chi(N) - N tan(phi)``, with ``chi = 1`` for ``N <= 0`` and 0 in
  tension: no cohesion in tension;
- residual friction of a broken contact: ``tau_max = max(-N, 0) tan(phi_r)``;
- the elliptic elasto-plastic limit (eq. 20) ``N^2 + 4 Q^2 <= k_0^2``, i.e.
  ``tau_max = sqrt(max(k_0^2 - N^2, 0)) / 2``.

A limit below zero (deep tension) counts as zero.
"""

from __future__ import annotations

import jax.numpy as jnp

from jaxdem.contact.smooth import ramp, step


def mohr_coulomb(normal, cohesion, tan_phi, cohesion_in_tension=True, width=0.0):
    """Shear strength ``tau_max(N)`` (standard or the paper's ``chi`` variant)."""
    c = cohesion if cohesion_in_tension else cohesion * (1.0 - step(normal, width))
    return ramp(c - normal * tan_phi, width)


def residual_friction(normal, tan_phi_r, width=0.0):
    """Friction of a broken contact: ``max(-N, 0) tan(phi_r)``."""
    return ramp(-normal, width) * tan_phi_r


def elliptic(normal, k0):
    """Eq. (20): the largest ``|Q|`` with ``N^2 + 4 Q^2 <= k_0^2``."""
    room = k0 * k0 - normal * normal
    return jnp.where(room > 0, 0.5 * jnp.sqrt(jnp.where(room > 0, room, 1.0)), 0.0)  # no NaN gradient at 0
