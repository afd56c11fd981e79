"""Scale invariance of the solve (docs/theory.md, "Conventions")."""

import numpy as np
import pytest
from helpers import random_with_platens

import jaxdem as jd
from jaxdem.solve import solve


@pytest.fixture(scope="module")
def base():
    packing, topo, system = random_with_platens(100, seed=9)
    rng = np.random.default_rng(3)
    load = np.zeros((system.n_bodies, 3))
    load[: packing.n] = rng.normal(size=(packing.n, 3))
    prescribed = np.zeros((system.n_bodies, 3))
    prescribed[-1] = [1e-2, -2e-2, 3e-3]
    return packing, topo, system, load, prescribed


def _rel(a, b):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max())


def test_stiffness_and_loads_times_1e9(base):
    packing, topo, system, load, prescribed = base
    a = solve(system, jd.spfc_params(system, 1.0, 0.3, load=load, prescribed=prescribed))
    b = solve(system, jd.spfc_params(system, 1e9, 0.3e9, load=1e9 * load, prescribed=prescribed))
    assert _rel(b.displacement, a.displacement) < 1e-10  # measured ~1e-15
    assert _rel(b.contact_force, 1e9 * np.asarray(a.contact_force)) < 1e-10


def test_stiffness_times_1e9_scales_displacements_by_1e_minus_9(base):
    packing, topo, system, load, _ = base
    a = solve(system, jd.spfc_params(system, 1.0, 0.3, load=load))
    b = solve(system, jd.spfc_params(system, 1e9, 0.3e9, load=load))
    assert _rel(b.displacement, 1e-9 * np.asarray(a.displacement)) < 1e-10


def test_lengths_times_1e_minus_3(base):
    packing, topo, system, load, prescribed = base
    walls = [jd.platen(packing.scaled(1e-3), "bottom"), jd.platen(packing.scaled(1e-3), "top")]
    small_topo = jd.detect_contacts(packing.scaled(1e-3), walls, contact_tol=0.05)
    small = jd.spfc_system(small_topo)
    # same springs (force per length); every length and every load scaled by 1e-3
    load_small = load * [1e-3, 1e-3, 1e-6]  # moments are force x length
    presc_small = prescribed.copy()
    presc_small[:, :2] *= 1e-3  # the rotation is dimensionless
    a = solve(system, jd.spfc_params(system, 1.0, 0.3, load=load, prescribed=prescribed))
    b = solve(small, jd.spfc_params(small, 1.0, 0.3, load=load_small, prescribed=presc_small))
    Ua, Ub = np.asarray(a.displacement), np.asarray(b.displacement)
    assert _rel(Ub[:, :2], 1e-3 * Ua[:, :2]) < 1e-10
    assert _rel(Ub[:, 2], Ua[:, 2]) < 1e-10
    assert _rel(b.contact_force, 1e-3 * np.asarray(a.contact_force)) < 1e-10
