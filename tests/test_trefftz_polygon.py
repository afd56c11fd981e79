"""The hybrid-Trefftz polygon: exact rigid modes and patch test on every
convex cell the mesher makes, invariance under its numerical choices, accuracy on
coarse meshes, gradients; and the paper's cell made consistent."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import central_difference, relative_error

from jaxdem.elements import ELEMENTS, hexagon_boundary, polygon_boundary, polygon_centroid
from jaxdem.elements.trefftz_polygon import (
    trefftz_body_tractions,
    trefftz_force_stiffness,
    trefftz_interior_stress,
    trefftz_parts,
)
from jaxdem.errors import InvalidParameterError
from jaxdem.geometry.honeycomb import honeycomb_rectangle
from jaxdem.geometry.rigid import rigid_body_modes
from jaxdem.solve.fhem_static import solve_fhem_jit


def _cells():
    """A regular hexagon (1 and 2 elements per edge), the mesher's clipped and hole-cut
    cells, an octagon (a hexagon clipped by two sides of an outline: it needs modes of
    degree 4), an irregular pentagon and a small triangle."""
    holed = honeycomb_rectangle(4, 4, 1.0, holes=[(0.0, 0.0, 1.5)])
    cut = holed.cells[int(holed.edge_cell[holed.external[holed.face == "hole0"][0]])]
    clipped = honeycomb_rectangle(2, 2, 1.0).cells
    return {
        "hexagon": polygon_boundary(hexagon_boundary(1).vertices, 1),
        "hexagon n=2": hexagon_boundary(2),
        "quarter": polygon_boundary(min(clipped, key=len), 1),
        "hole-cut": polygon_boundary(cut, 1),
        "octagon": polygon_boundary(np.array([[1, 0], [1.2, 0.4], [1.1, 0.9], [0.5, 1.3], [-0.5, 1.3], [-1, 0.6],
                                              [-1, -0.5], [0, -0.9]]), 1),
        "pentagon": polygon_boundary(np.array([[0, 0], [1, 0], [1.3, 0.8], [0.4, 1.2], [-0.2, 0.6]]), 1),
        "small triangle": polygon_boundary(1e-3 * np.array([[0, 0], [1, 0], [0.2, 0.7]]), 1),
    }


def _uniform_strain(boundary, eps, nu):
    """Node displacements of the strain ``eps = (xx, yy, 2 xy)`` plus a rigid motion, and the
    exact nodal forces ``L sigma n`` (plane strain, ``mu = 1``)."""
    x = boundary.nodes
    h = np.abs(x).max()  # the rigid part scales with the cell
    u = np.stack([eps[0] * x[:, 0] + 0.5 * eps[2] * x[:, 1] + 0.3 * h - 0.2 * x[:, 1],
                  eps[1] * x[:, 1] + 0.5 * eps[2] * x[:, 0] - 0.1 * h + 0.2 * x[:, 0]], axis=1).ravel()
    lam = 2 * nu / (1 - 2 * nu)
    sxx, syy, sxy = lam * (eps[0] + eps[1]) + 2 * eps[0], lam * (eps[0] + eps[1]) + 2 * eps[1], eps[2]
    n = boundary.normals
    t = np.stack([sxx * n[:, 0] + sxy * n[:, 1], sxy * n[:, 0] + syy * n[:, 1]], axis=1)
    return u, (boundary.lengths[:, None] * t).ravel()


@pytest.mark.parametrize("name", list(_cells()))
def test_cell_is_symmetric_psd_with_three_rigid_modes_and_an_exact_patch_test(name):
    boundary = _cells()[name]
    for nu in (-0.5, 0.25, 0.49):
        K = np.asarray(trefftz_force_stiffness(trefftz_parts(boundary), nu))
        scale = np.abs(K).max()
        assert np.abs(K - K.T).max() < 1e-14 * scale  # measured <= 4e-16
        eig = np.linalg.eigvalsh(K)
        assert np.abs(eig[:3]).max() < 1e-13 * scale and eig[3] > 1e-3 * scale  # rank 2 s - 3, PSD
        R = rigid_body_modes(boundary.nodes)
        assert np.abs(K @ R).max() < 1e-13 * scale * np.abs(R).max()
        for eps in np.eye(3):
            u, f = _uniform_strain(boundary, eps, nu)
            assert np.abs(K @ u - f).max() < 1e-12 * np.abs(f).max()  # measured <= 4e-15


def test_the_cell_does_not_depend_on_its_numerical_choices():
    """Origin and scale of the local coordinates, the quadrature beyond exactness, and the
    orientation and position of the cell: K and the body load move by round-off only."""
    boundary = _cells()["pentagon"]
    base = trefftz_parts(boundary)
    K, T = np.asarray(trefftz_force_stiffness(base, 0.3)), np.asarray(trefftz_body_tractions(base, 0.3))
    for options in ({"scale": 0.2}, {"scale": 7.0}, {"origin": [0.9, -0.4]}, {"quadrature": 9}):
        parts = trefftz_parts(boundary, **options)
        assert relative_error(np.asarray(trefftz_force_stiffness(parts, 0.3)), K) < 1e-12  # measured 2e-15
        assert relative_error(np.asarray(trefftz_body_tractions(parts, 0.3)), T) < 1e-12
    c, s = np.cos(0.7), np.sin(0.7)
    rot = np.array([[c, -s], [s, c]])
    turned = polygon_boundary(boundary.vertices @ rot.T + [3.0, -2.0], 1)
    Q = np.kron(np.eye(len(boundary.lengths)), rot)
    K_turned = np.asarray(trefftz_force_stiffness(trefftz_parts(turned), 0.3))
    assert relative_error(Q.T @ K_turned @ Q, K) < 1e-12
    # a body force turned with the cell gives the turned nodal load
    T_turned = np.asarray(trefftz_body_tractions(trefftz_parts(turned), 0.3))
    assert relative_error(T_turned @ rot, Q @ T) < 1e-12
    with pytest.raises(InvalidParameterError, match="at least 3 for 1 elements per edge"):
        trefftz_parts(boundary, degree=2)
    with pytest.raises(InvalidParameterError, match="at least 4 for 1 elements per edge on 8 edges"):
        trefftz_parts(_cells()["octagon"], degree=3)  # its flexibility would be singular
    with pytest.raises(InvalidParameterError, match="Gauss points"):
        trefftz_parts(boundary, quadrature=1)


@pytest.mark.parametrize("name", ["hexagon", "hole-cut"])
def test_body_load_has_the_resultant_and_moment_of_the_body_force(name):
    boundary = _cells()[name]
    T = np.asarray(trefftz_body_tractions(trefftz_parts(boundary), 0.25))
    f = np.repeat(boundary.lengths, 2)[:, None] * T  # nodal forces per unit b
    assert np.abs(f.reshape(-1, 2, 2).sum(axis=0) - boundary.area * np.eye(2)).max() < 1e-13 * boundary.area
    moment = rigid_body_modes(boundary.nodes)[:, 2] @ f
    x_c = polygon_centroid(boundary.vertices)
    assert np.abs(moment - boundary.area * np.array([-x_c[1], x_c[0]])).max() < 1e-12 * boundary.area


def test_interior_stress_of_a_uniform_strain_is_exact():
    boundary = _cells()["hole-cut"]
    u, _ = _uniform_strain(boundary, np.array([1e-3, -2e-3, 5e-4]), 0.3)
    E, nu, a = 3.0, 0.3, 2.0
    mu = E / (2 * (1 + nu))
    points = boundary.nodes.mean(axis=0) + 0.2 * (boundary.vertices[:2] - boundary.nodes.mean(axis=0))
    sigma = np.asarray(trefftz_interior_stress(boundary, points, a * u, E, nu, a))
    lam = 2 * mu * nu / (1 - 2 * nu)
    exact = [lam * -1e-3 + 2 * mu * 1e-3, lam * -1e-3 - 2 * mu * 2e-3, mu * 5e-4]
    assert np.abs(sigma - exact).max() < 1e-13 * np.abs(exact).max()


def _cantilever_errors(rows, element, **kw):
    from cantilever import HEIGHT, LENGTH, NU, TRACTION, E, cantilever_tip, fhem_cantilever

    reference = cantilever_tip(LENGTH, HEIGHT, E, NU, TRACTION)
    out = []
    for r in rows:
        system, params, tip = fhem_cantilever(r, element, **kw)
        out.append(tip(solve_fhem_jit(system, params).displacement) / reference - 1.0)
    return out


@pytest.mark.slow
def test_cantilever_on_coarse_meshes_converges_faster_than_h():
    errors = _cantilever_errors((2, 4, 8), "trefftz")
    # measured: +2.16 %, +0.77 %, +0.23 % (+0.076 % at 16 rows): like h^1.6
    assert abs(errors[1]) < 0.03 and abs(errors[2]) < 0.01
    assert abs(errors[1]) < 0.5 * abs(errors[0]) and abs(errors[2]) < 0.5 * abs(errors[1])
    # two boundary elements per edge (degree-6 modes): measured +0.092 % at 4 rows
    assert abs(_cantilever_errors((4,), "trefftz", n=2)[0]) < 0.2 * abs(errors[1])


@pytest.mark.slow
def test_rigid_mode_defects_are_most_of_the_paper_cell_error():
    bem, equilibrated, projected = (_cantilever_errors((4, 8), e) for e in ("bem", "bem_equilibrated", "bem_projected"))
    # measured: -96.0 / -95.6 % (paper), -7.1 / -5.0 % (forces self-equilibrated), -7.7 / -5.2 %
    # (also blind to rigid motions): the rest is the cell's 8.8 % patch-test error
    assert bem[0] < -0.9 and -0.09 < equilibrated[0] < -0.05 and -0.09 < projected[0] < -0.06
    assert abs(equilibrated[1]) < abs(equilibrated[0]) and abs(projected[1]) < abs(projected[0])
    parts_of, stiffness, _ = ELEMENTS["bem_projected"]
    boundary = hexagon_boundary(1)
    K = np.asarray(stiffness(parts_of(boundary), 1.0, 0.25, 1.0)) * np.repeat(boundary.lengths, 2)[:, None]
    R = rigid_body_modes(boundary.nodes)
    assert np.abs(K @ R).max() < 1e-13 * np.abs(K).max() and np.abs(R.T @ K).max() < 1e-13 * np.abs(K).max()


@pytest.mark.slow
def test_jagged_block_error_falls_with_refinement_and_has_no_knob():
    from jagged_block import block_fem, fhem_block

    reference, _ = block_fem(refine=3)  # P2, 93 k DOF: 0.1 % short of its extrapolation

    def error(element, n=1, tau=1.0):
        system, params, pull = fhem_block(element, n, tau)
        return pull(solve_fhem_jit(system, params).displacement) / reference - 1.0

    trefftz = [error("trefftz", n) for n in (1, 2, 3)]
    # measured against this reference: +1.07 %, +0.88 %, +0.55 %
    assert 0 < trefftz[2] < trefftz[1] < trefftz[0] < 0.015
    vem = [error("vem", 1, tau) for tau in (0.25, 1.0, 4.0)]
    # measured: +70.9 %, +10.2 %, -6.8 %: the VEM's answer is its stabilisation's
    assert vem[0] > 0.5 and vem[1] > 0.05 and vem[2] < -0.03


def test_gradients_in_E_nu_and_the_penalty_match_central_differences():
    from cantilever import fhem_cantilever

    from jaxdem.models.fhem import fhem_params

    system, params, _ = fhem_cantilever(2, "trefftz")

    def tip(x):
        E, nu, alpha = x
        p = fhem_params(system, E, nu, alpha=alpha, load=params.load)
        return solve_fhem_jit(system, p).displacement[:, 1].sum()

    x = np.array([1.3, 0.22, 50.0])
    g = jax.grad(tip)(jnp.asarray(x))
    # measured 7.5e-8 with steps of 1e-4: the differences' truncation and the solve's round-off
    # (the displacements carry ~1e-11 relative noise; steps of 1e-6 give 6.5e-6)
    assert relative_error(g, central_difference(jax.jit(tip), x, 1e-4)) < 1e-6


def test_float32_is_accurate_on_the_block_but_not_in_bending():
    from cantilever import fhem_cantilever

    from jaxdem.studies.cases import tension_block

    for dtype, tol in (("float64", 1e-5), ("float32", 3e-3)):
        system, params, errors = tension_block("trefftz", dtype=dtype)
        sol = solve_fhem_jit(system, params)
        assert sol.displacement.dtype == dtype
        # measured E', nu' errors: -5.9e-7 (float64, alpha = 1e6); -1.2e-3, -1.3e-3 (float32, alpha = 1e3)
        assert max(abs(e) for e in errors(sol.displacement)) < tol
    tips = []
    for dtype in ("float64", "float32"):
        system, params, tip = fhem_cantilever(4, "trefftz", dtype=dtype)
        tips.append(tip(solve_fhem_jit(system, params).displacement))
    # the slender beam's stiffness is too ill-conditioned for float32, although the backward
    # error stays at 7e-8: use float64 in bending. Its error is round-off, so the CPU sets it:
    # measured -47 % on one CPU (VEM cells +31 %), +2.5 % on another; the block's is 1.3e-3
    assert abs(tips[1] / tips[0] - 1.0) > 5e-3
