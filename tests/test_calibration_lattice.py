"""Closed-form lattice calibration against the forward closed form and the periodic solve."""

import pytest

import jaxdem as jd
from calibration import lattice_springs
from jaxdem.errors import InvalidParameterError
from jaxdem.geometry import detect_contacts, triangular_periodic_cell


@pytest.mark.parametrize("nu", [-0.5, 0.0, 0.1, 0.25, 1.0 / 3.0])
def test_round_trip_plane_stress(nu):
    kn, kt = lattice_springs(69e9, nu, thickness=0.05)
    E2, nu2 = jd.lattice_moduli(kn, kt)
    assert E2 == pytest.approx(69e9 * 0.05, rel=1e-14) and nu2 == pytest.approx(nu, abs=1e-14)


def test_plane_strain_granite_through_the_periodic_solve():
    E, nu = 69e9, 0.2  # plane strain: nu2 = 0.25
    kn, kt = lattice_springs(E, nu, plane="strain")
    packing, cell = triangular_periodic_cell(4, 4, radius=1e-3)
    E2, nu2, _ = jd.periodic_moduli(detect_contacts(packing, cell=cell), kn, kt)
    assert float(E2) == pytest.approx(E / (1 - nu**2), rel=1e-10)
    assert float(nu2) == pytest.approx(nu / (1 - nu), rel=1e-10)


@pytest.mark.parametrize("nu, plane", [(0.34, "stress"), (0.26, "strain")])
def test_out_of_reach_poisson_ratio_is_named(nu, plane):
    with pytest.raises(InvalidParameterError, match="out of reach of the triangular lattice"):
        lattice_springs(10e9, nu, plane=plane)


@pytest.mark.parametrize("E, nu", [(-1.0, 0.2), (1.0, 0.5), (1.0, -1.0), (float("nan"), 0.1)])
def test_bad_elastic_constants(E, nu):
    with pytest.raises(InvalidParameterError):
        lattice_springs(E, nu)
