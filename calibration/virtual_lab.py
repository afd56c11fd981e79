"""Virtual lab tests: pure, differentiable jaxdem runs that return what a lab measures.

- :func:`lattice_elastic_test`: the homogenised 2D moduli ``(E2, nu2)`` of a periodic
  SPFC cell (``jaxdem.periodic_moduli``) as a function of ``(k_n, k_t)``: the
  elastic test of a bonded-particle material.
"""

from __future__ import annotations

import jax.numpy as jnp

import jaxdem as jd


def lattice_elastic_test(topology):
    """``(k_n, k_t) -> (E2, nu2)`` of the periodic ``topology`` (plane stress, unit thickness)."""

    def run(kn, kt):
        E, nu, _ = jd.periodic_moduli(topology, kn, kt)
        return jnp.stack([E, nu])

    return run
