"""Normal spring laws of a contact (SPFC sect. 3.3, FHEM sect. 2.2). Tension positive.

- Elastic normal force, linear or with the paper's nonlinear compression
  stiffness (eq. 21) made dimensionally sound with a reference length
  (``docs/theory.md``, "Corrections to the paper"): ``k_n = k_n0 (1 + |Delta_n| / delta_ref)^s`` for ``Delta_n < 0``, so
  that ``N_e = k_n(Delta_n) Delta_n``; tension stays linear. The force is
  continuously differentiable at ``Delta_n = 0``.
- Tension cut-off with debond (eq. 20 b, FHEM cone ``K``): an intact fraction
  ``d`` carries tension; a broken contact carries compression only (no
  penetration: "a compressed broken contact still carries compression") plus a
  documented residual tension stiffness ``residual * k_n`` that keeps the
  assembly solvable when many springs are cut:
  ``N = N_e - (1 - d) (1 - residual) ramp(N_e)``.
- A bond installed across a gap ``g`` (a bonded neighbour that does not touch: YADE's
  interaction range, the flat-joint model's bonded gaps) spans it while intact; once
  broken its surfaces are apart by ``g`` and carry compression only after closing it:
  ``N = N_e - (1 - d) (1 - residual) (ramp(N_e + k_n g) - k_n g)``, i.e. ``k_n (Delta_n + g)``
  (less ``residual k_n g``) beyond the closure and ``residual k_n Delta_n`` before it;
  ``g = 0`` is the line above, to the bit.
"""

from __future__ import annotations

import jax.numpy as jnp

from jaxdem.contact.smooth import ramp


def elastic_normal(delta_n, kn, exponent=None, delta_ref=None):
    """``N_e``: linear, or eq. (21) in compression when ``exponent`` is given."""
    if exponent is None:
        return kn * delta_n
    closing = jnp.maximum(-delta_n, 0.0)
    return kn * (1.0 + closing / delta_ref) ** exponent * delta_n


def cut_off(n_elastic, intact, residual, width, closure=None):
    """Normal force after the tension cut-off (module docstring); ``width`` in force units;
    ``closure``: ``k_n g`` of a bond installed across a gap ``g`` (``None``: none)."""
    if closure is None:
        return n_elastic - (1.0 - intact) * (1.0 - residual) * ramp(n_elastic, width)
    return n_elastic - (1.0 - intact) * (1.0 - residual) * (ramp(n_elastic + closure, width) - closure)
