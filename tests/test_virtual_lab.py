"""Virtual lab tests for calibration: the Brazilian first-crack strength and the uniaxial
compression of a bonded lattice block, with their gradients."""

import jax
import pytest

from calibration.virtual_lab import brazilian_test, uniaxial_test
from jaxdem.models.homogenize import lattice_moduli


def test_brazilian_first_crack_strength_is_linear_in_the_bond_strength():
    bts = brazilian_test(across=7)
    one, two = float(bts(1.0, 0.2, 1e-3, 3e-3, 0.5)), float(bts(1.0, 0.2, 2e-3, 3e-3, 0.5))
    assert two == pytest.approx(2 * one, rel=1e-12)  # elastic up to the first crack
    assert float(jax.grad(lambda t: bts(1.0, 0.2, t, 3e-3, 0.5))(1e-3)) == pytest.approx(one / 1e-3, rel=1e-9)
    assert one / (1e-3 / 2.0) == pytest.approx(BTS_RATIO, rel=1e-3)


BTS_RATIO = 0.8462  # sigma_t / (N+ / 2r) at the first tensile crack, 7 disks across, k_t / k_n = 0.2 (measured)


def test_uniaxial_modulus_and_strength_gradient():
    run = uniaxial_test(nx=6, ny=6, steps=12, strain=0.01)
    modulus, strength, result = run(1.0, 0.2, 1e-3, 3e-3, 0.5)
    # measured: 0.666 of the periodic lattice's E2 (a 6 x 6 block between frictional platens)
    assert float(modulus) / lattice_moduli(1.0, 0.2)[0] == pytest.approx(0.666, abs=0.01)
    assert bool(result.converged.all())

    def ucs(c):
        return run(1.0, 0.2, 1e-3, c, 0.5)[1]

    h = 1e-6 * 3e-3
    fd = (float(ucs(3e-3 + h)) - float(ucs(3e-3 - h))) / (2 * h)
    assert float(jax.grad(ucs)(3e-3)) == pytest.approx(fd, rel=1e-5)  # measured 1e-7
