"""Effective moduli of the triangular lattice against the closed form (docs/theory.md, "Exact answers")."""

import numpy as np
import pytest

import jaxdem as jd
from jaxdem.geometry import detect_contacts, triangular_periodic_cell
from jaxdem.solve import solve

RATIOS = [0.0, 0.25, 0.5, 1.0, 2.0]


@pytest.mark.parametrize("ratio", RATIOS)
def test_periodic_cell_matches_closed_form(ratio):
    packing, cell = triangular_periodic_cell(4, 4, radius=0.7)
    topo = detect_contacts(packing, cell=cell)
    kn = 3.0e7
    # k_t = 0: rotations carry no moment and are dropped (exact in that case)
    E, nu, C = jd.periodic_moduli(topo, kn, ratio * kn, rotations=ratio > 0)
    E_exact, nu_exact = jd.lattice_moduli(kn, ratio * kn)
    assert float(E) == pytest.approx(E_exact, rel=1e-8)  # measured: <= 3e-16
    assert float(nu) == pytest.approx(nu_exact, rel=1e-8, abs=1e-12)
    # isotropy of the hexagonal lattice: C_33 = (C_11 - C_12) / 2
    C = np.asarray(C)
    assert C[2, 2] == pytest.approx((C[0, 0] - C[0, 1]) / 2, rel=1e-8)


def _block_modulus(n, kn=1.0, kt=0.5):
    """E, nu of an n x n block between frictionless platens, from centre strains."""
    packing = jd.triangular_packing(n, n)
    topo = detect_contacts(packing, [jd.platen(packing, "bottom"), jd.platen(packing, "top")])
    fixed = np.zeros((topo.n_bodies, 3), dtype=bool)
    fixed[-2:] = True
    fixed[n // 2, 0] = True  # frictionless platens leave the x translation to be held
    system = jd.spfc_system(topo, fixed=fixed)
    y = packing.x[:, 1]
    height = np.ptp(y)
    prescribed = np.zeros((topo.n_bodies, 3))
    prescribed[-1, 1] = -1e-3 * height
    sol = solve(system, jd.spfc_params(system, kn, np.where(topo.is_wall_contact, 0.0, kt), prescribed=prescribed))
    U = np.asarray(sol.displacement)[: packing.n]
    top, bottom = np.isclose(y, y.max()), np.isclose(y, y.min())
    eps_y = (U[top, 1].mean() - U[bottom, 1].mean()) / height
    stress = -float(sol.reaction[-1, 1]) / (2.0 * n)
    x = packing.x[:, 0]
    mid = np.abs(y - y.mean()) < 1.0
    left, right = mid & (x < x.min() + 1.5), mid & (x > x.max() - 1.5)
    eps_x = (U[right, 0].mean() - U[left, 0].mean()) / (x[right].mean() - x[left].mean())
    return stress / -eps_y, -eps_x / eps_y


def test_finite_blocks_converge_like_one_over_width():
    E_exact, nu_exact = jd.lattice_moduli(1.0, 0.5)
    sizes = [6, 12, 24]
    errors = [abs(_block_modulus(n)[0] - E_exact) / E_exact for n in sizes]
    # measured: 11.9 %, 5.0 %, 2.3 % (48: 1.1 %); ratios 0.42, 0.46 -> 1/width
    assert errors[0] > errors[1] > errors[2]
    for a, b in zip(errors, errors[1:]):
        assert 0.35 < b / a < 0.6
    nu = _block_modulus(24)[1]
    assert abs(nu - nu_exact) < 2e-3  # measured 4.7e-4


def test_lattice_moduli_known_values():
    E, nu = jd.lattice_moduli(1.0, 0.0)
    assert E == pytest.approx(2.0 / np.sqrt(3.0)) and nu == pytest.approx(1.0 / 3.0)
    E, nu = jd.lattice_moduli(1.0, 1.0)
    assert E == pytest.approx(np.sqrt(3.0)) and nu == pytest.approx(0.0)


@pytest.mark.parametrize("ratio", [0.25, 1.0])
def test_dropping_rotations_keeps_uniform_strain_moduli(ratio):
    # docs/theory.md, "Corrections to the paper": 2 DOF per disk keeps the lattice's uniform-strain moduli
    packing, cell = triangular_periodic_cell(4, 4)
    E, nu, _ = jd.periodic_moduli(detect_contacts(packing, cell=cell), 1.0, ratio, rotations=False)
    E_exact, nu_exact = jd.lattice_moduli(1.0, ratio)
    assert float(E) == pytest.approx(E_exact, rel=1e-10) and float(nu) == pytest.approx(nu_exact, abs=1e-12)
