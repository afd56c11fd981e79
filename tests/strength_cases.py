"""Exact strength statistics built as SPFC assemblies: a weakest-link chain and an
equal-load-sharing fibre bundle, solved by the sequentially linear analysis."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

import jaxdem as jd
from jaxdem.solve.sequential import sequentially_linear
from jaxdem.stochastic.fields import sample


def chain(n_links: int):
    """``realise(key, distribution) -> strength``: ``n_links + 1`` disks in a row, the first
    held, the last pulled along the row; every bond carries the same force, so the
    first-crack load is the weakest bond's strength."""
    packing = jd.triangular_packing(n_links + 1, 1)
    system = jd.spfc_system(jd.detect_contacts(packing), fixed=np.isin(np.arange(n_links + 1), [0, n_links])[:, None]
                            .repeat(3, axis=1))
    pull = np.zeros((n_links + 1, 3))
    pull[-1, 0] = 1.0

    def realise(key, distribution):
        strength = sample(key, distribution, system.n_contacts)
        result = sequentially_linear(system, 1.0, 0.5, strength, 1e3 * strength, 0.0,
                                     reading=lambda sol: sol.reaction[-1, 0], steps=1, prescribed=pull)
        return result.first_break_load

    return realise


def bundle(n_fibres: int, steps: int):
    """``(realise, exact)``: ``n_fibres`` disks between a fixed floor and a rigid platen
    pulled up; each disk bonds to the floor (random strength, breakable) and to the
    platen (unbreakable). ``realise(key, distribution)`` gives the peak load per fibre
    over ``steps`` breaks; ``exact(key, distribution)`` the same from the order
    statistics, ``max_k s_(k) (n - k + 1) / n``."""
    packing = jd.Packing(np.stack([3.0 * np.arange(n_fibres), np.zeros(n_fibres)], axis=1), np.ones(n_fibres))
    topology = jd.detect_contacts(packing, [jd.platen(packing, "bottom"), jd.platen(packing, "top")])
    system = jd.spfc_system(topology)
    platen = n_fibres + 1
    pull = np.zeros((system.n_bodies, 3))
    pull[platen, 1] = 1.0
    floor = np.asarray(topology.j == n_fibres)

    def realise(key, distribution):
        strength = sample(key, distribution, system.n_contacts)
        result = sequentially_linear(system, 1.0, 0.5, strength, 1e3, 0.0,
                                     reading=lambda sol: sol.reaction[platen, 1], steps=steps, prescribed=pull,
                                     breakable=floor)
        return result.peak / n_fibres

    def exact(key, distribution):
        strength = jnp.sort(sample(key, distribution, system.n_contacts)[np.flatnonzero(floor)])
        return jnp.max(strength * (n_fibres - jnp.arange(n_fibres)) / n_fibres)

    return realise, exact
