"""Virtual lab tests for calibration: the Brazilian first-crack strength of a lattice disc,
uniaxial and Brazilian peak strengths of random bonded packings with their gradients, and
the elastic fit of a random periodic packing."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import shipped_cell, shipped_packing

import jaxdem as jd
from calibration import Parameter, ParameterSet, fit
from calibration.lab.virtual_lab import (
    PAST_PEAK,
    biaxial_test,
    brazilian_test,
    failure_strain,
    first_crack_bts,
    periodic_elastic_test,
    squeeze,
    tension_test,
    uniaxial_test,
)
from jaxdem.errors import InvalidParameterError
from jaxdem.geometry import random_periodic_cell, remove_floating
from jaxdem.solve.homogenize import lattice_moduli


@pytest.mark.slow
def test_brazilian_first_crack_strength_is_linear_in_the_bond_strength():
    bts = first_crack_bts(jd.geometry.lattice_disc(7))
    one, two = float(bts(1.0, 0.2, 1e-3, 3e-3, 0.5)), float(bts(1.0, 0.2, 2e-3, 3e-3, 0.5))
    assert two == pytest.approx(2 * one, rel=1e-12)  # elastic up to the first crack
    assert float(jax.grad(lambda t: bts(1.0, 0.2, t, 3e-3, 0.5))(1e-3)) == pytest.approx(one / 1e-3, rel=1e-9)
    assert one / (1e-3 / 2.0) == pytest.approx(BTS_RATIO, rel=1e-3)


BTS_RATIO = 0.8933  # sigma_t / (N+ / 2r) at the first tensile crack, 7 disks across, k_t / k_n = 0.2 (measured)


@pytest.mark.parametrize("make, name, cohesion, mode", [
    (tension_test, "specimen", 10.0, "tension"), (brazilian_test, "disc", 10.0, "tension"),
    (uniaxial_test, "specimen", 0.5, "shear")])
def test_first_crack_is_where_the_hard_law_breaks_its_first_element(make, name, cohesion, mode):
    # the hard law (width 0) run straight to (1 -+ 1e-6) of the first-crack load: intact below, broken above
    # (1e-9 is below the solver: at 1 + 1e-9 the converged N / N+ read 1 - 1.3e-9)
    test = make(shipped_packing(f"{name}-n60-gap0.05-seed2"), width=0.0)
    law = (1.0, 0.35, 1e-3, cohesion * 1e-3, 0.5)
    reading = float(test.first_crack(*law))
    setup = test.setup.first(2)
    probe = 1e-6 * float(test.failure_strain(1.0, 1e-3, cohesion * 1e-3))
    small = squeeze(setup, *law, probe, width=0.0, relax=0)
    at = probe * reading / float(test.stress_per_load * test.load(small)[1])
    for factor, broken in ((1.0 - 1e-6, 0), (1.0 + 1e-6, 1)):
        result = squeeze(setup, *law, factor * at, width=0.0, relax=0)
        assert int(np.sum(np.asarray(result.intact[1]) < 0.5)) >= broken and bool(result.converged[1])
        if not broken:
            assert int(np.sum(np.asarray(result.intact[1]) < 0.5)) == 0
            N, Q = np.asarray(result.force[1]).T
            first = np.argmax(np.maximum(N / 1e-3, np.abs(Q) / (cohesion * 1e-3 - 0.5 * N)))
            assert (N[first] > 0) == (mode == "tension")  # the criterion that governs
    doubled = float(test.first_crack(1.0, 0.35, 2e-3, cohesion * 2e-3, 0.5))
    assert doubled == pytest.approx(2.0 * reading, rel=1e-12)  # elastic up to it: linear in the strengths


def test_direct_tension_peaks_at_its_first_crack():
    # a brittle split: the hard law's peak is its first crack, to the fine path's 1 % steps
    law = (1.0, 0.35, 1e-3, 1e-2, 0.5)
    readings = {}
    for width in (0.0, 0.05):
        test = tension_test(shipped_packing("specimen-n60-gap0.05-seed2"), width=width).locate(*law)
        result = test(*law)
        assert test.bracketed(result) and float(test.load(result)[1]) > 0.0  # pulled: a positive load
        readings[width] = float(test.strength(result)) / float(test.first_crack(*law))
    assert 0.99 <= readings[0.0] <= 1.0 + 1e-9  # measured 0.9943
    # measured 0.827: the law smoothed over 5 % of its strength softens the bonds that a uniform
    # tension brings near their strength together, and reads the tensile strength 17 % low
    assert 0.80 < readings[0.05] < 0.86


def test_uniaxial_lattice_modulus():
    test = uniaxial_test(jd.triangular_packing(6, 6), width=0.01, bond_gap=1e-6)
    test.travel = 1.0  # the lattice shows no peak within 20 failure strains: any short path gives the modulus
    result = test(1.0, 0.2, 1e-3, 3e-3, 0.5)
    # measured 1.060: a 6 x 6 block between glued platens (lateral restraint) against the periodic E2
    assert float(test.modulus(result)) / lattice_moduli(1.0, 0.2)[0] == pytest.approx(1.060, abs=0.005)
    assert bool(result.converged.all())


def test_sliding_platens_free_the_lateral_expansion_and_converge_to_the_lattice_modulus():
    E2, nu2 = lattice_moduli(1.0, 0.2)
    excess = []
    for n in (6, 12):
        packing = jd.triangular_packing(n, n)
        glued, sliding = (uniaxial_test(packing, width=0.01, bond_gap=1e-6, platens=p) for p in ("glued", "sliding"))
        held = np.asarray(sliding.setup.system.free).reshape(-1, 3)[: packing.n] == 0
        assert held[sliding.top, 1].all() and not held[:, 2].any() and held[:, 0].sum() == 1  # axis only, one disk
        glued.travel = sliding.travel = 1.0
        result = sliding(1.0, 0.2, 1e-3, 3e-3, 0.5)
        excess.append(float(sliding.modulus(result)) / E2 - 1.0)
        assert float(glued.modulus(glued(1.0, 0.2, 1e-3, 3e-3, 0.5))) / E2 - 1.0 > 1.5 * excess[-1]
        # the top face widens by about nu2 times the axial strain (uniaxial stress); glued, it cannot
        U, x = np.asarray(result.U[1]), packing.x[sliding.top, 0]
        lateral = np.polyfit(x, U[sliding.top, 0], 1)[0] / (-U[sliding.top[0], 1] / sliding.height)
        assert lateral == pytest.approx(nu2, rel=0.08)  # measured 0.948 / 0.932 nu2 (free-edge disks)
    # measured 0.033 and 0.014 (0.006 at 24 x 24): the excess falls as 1 / n, the edge layer's share;
    # glued: 0.060, 0.035, 0.027
    assert excess[0] == pytest.approx(0.033, abs=0.002) and excess[1] < 0.5 * excess[0]
    with pytest.raises(InvalidParameterError, match="platens"):
        uniaxial_test(jd.triangular_packing(6, 6), platens="rough")


@pytest.fixture(scope="module")
def random_tests():
    ucs = uniaxial_test(shipped_packing("specimen-n60-gap0.05-seed2")).locate(1.0, 0.35, 1e-3, 2e-3, 0.5)
    bts = brazilian_test(shipped_packing("disc-n60-gap0.05-seed2")).locate(1.0, 0.35, 1e-3, 2e-3, 0.5)
    return ucs, bts


@pytest.mark.parametrize("which", [0, pytest.param(1, marks=pytest.mark.slow)])
def test_random_packing_peak_strength_and_its_gradient(random_tests, which):
    test = random_tests[which]

    def strength(c):
        return test.strength(test(1.0, 0.35, 1e-3, c, 0.5))

    result = test(1.0, 0.35, 1e-3, 2e-3, 0.5)
    assert test.bracketed(result)
    assert np.isfinite(float(test.strength(result)))
    h = 1e-5 * 2e-3
    fd = (float(strength(2e-3 + h)) - float(strength(2e-3 - h))) / (2 * h)
    assert float(jax.grad(strength)(2e-3)) == pytest.approx(fd, rel=1e-6)  # measured 2e-8 (UCS), 2e-8 (BTS)


def test_confinement_raises_the_strength_of_a_random_specimen(random_tests):
    ucs = random_tests[0]
    bonds = (1.0, 0.35, 1e-3, 2e-3, 0.5)
    uniaxial = float(ucs.strength(ucs(*bonds)))
    strengths = []
    for fraction in (0.0, 0.1, 0.2):
        test = biaxial_test(ucs.packing, fraction * uniaxial).locate(*bonds)
        result = test(*bonds)
        assert test.bracketed(result)
        strengths.append(float(test.strength(result)))
    assert strengths[0] == pytest.approx(uniaxial, rel=1e-12)
    # measured: sigma_1 / UCS = 1, 1.113, 1.206 (1.617 at 0.4) at sigma_3 / UCS = 0, 0.1, 0.2: slope 1.0-1.5
    assert strengths[0] < strengths[1] < strengths[2]


def test_random_periodic_cell_is_overlap_free_reproducible_and_checked():
    packing, cell = random_periodic_cell(120, seed=4)
    again, _ = random_periodic_cell(120, seed=4)
    np.testing.assert_array_equal(packing.x, again.x)
    topology = jd.detect_contacts(packing, cell=cell, contact_tol=0.05)  # raises on overlaps (minimum image)
    assert topology.shift.any()  # contacts across the periodic faces
    with pytest.raises((jd.errors.RigidBodyModeError, jd.errors.FloatingBodyError)):
        periodic_elastic_test(topology)  # rattlers and single-contact disks are not held
    held = remove_floating(packing, 0.05, 3, cell=cell)
    assert held.n < packing.n
    periodic_elastic_test(jd.detect_contacts(held, cell=cell, contact_tol=0.05))


@pytest.mark.slow
def test_fit_of_a_random_packing_to_lab_E_and_nu():
    packing, cell = shipped_cell("cell-n200-seed1")
    packing = remove_floating(packing, 0.05, 3, cell=cell)
    elastic = periodic_elastic_test(jd.detect_contacts(packing, cell=cell, contact_tol=0.05))
    target = jnp.array([69e9, 0.26])  # Lac du Bonnet granite, plane stress, unit thickness
    start = ParameterSet((Parameter("kn", 1e12, "log"), Parameter("kt", 1e10, "log")))  # 10x off
    result = fit(lambda p: (elastic(p["kn"], p["kt"]) - target) / (1e-3 * target), start, progress=False)
    achieved = np.asarray(elastic(result.values["kn"], result.values["kt"]))
    assert np.abs(achieved / np.asarray(target) - 1.0).max() < 1e-8  # measured
    assert result.evaluations < 40


@pytest.mark.slow
def test_a_platen_run_goes_on_through_a_cascade_to_the_load_drop():
    # bonds across gaps with c = 10 N+: a 120-disk rectangle whose runs without dynamic
    # relaxation ended where an increment's cascade failed to converge, the load still rising
    from calibration.lab.material import Material
    from calibration.lab.virtual_lab import _platen_run, squeeze

    material = Material()
    specimen = material.strength_specimens("rectangle", 120, material.seeds[2:3])[0][0]
    kn, kt, tensile, tan_phi = 9.2424e10, 3.2019e10, 1.9862e5, 0.5  # the main job's springs
    run, top, _, setup = _platen_run(specimen, 1.0, 0.05, np.linspace(0.0, 1.0, 101), span_gaps=True)
    strain = 10.0 * failure_strain(kn, tensile, 10.0 * tensile, float(specimen.packing.r.mean()))
    bonds = (kn, kt, tensile, 10.0 * tensile, tan_phi, strain)
    relaxed, plain = run(*bonds), squeeze(setup, *bonds, width=0.05, relax=0)
    load = {name: -np.asarray(r.reaction[:, top, 1]).sum(axis=1) for name, r in (("relaxed", relaxed), ("plain", plain))}
    ok = np.asarray(relaxed.converged)
    last = int(np.flatnonzero(ok)[-1])
    peak = load["relaxed"][ok].max()
    # measured: plain fails at increment 5, at 8.7 MN/m and rising; relaxed runs to increment 18,
    # 25 % below its peak of 31.6 MN/m
    assert load["relaxed"][last] < (1.0 - PAST_PEAK) * peak  # ended by the load's drop
    assert np.asarray(relaxed.residual)[ok].max() <= 1e-10 and np.asarray(relaxed.iterations).max() > 550
    failed = plain.failed_at()
    assert failed > 0 and peak > load["plain"][:failed].max()
    # up to the plain run's first failed increment, the same run
    np.testing.assert_array_equal(np.asarray(relaxed.U[:failed]), np.asarray(plain.U[:failed]))
