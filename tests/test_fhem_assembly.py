"""FHEM assemblies: honeycomb meshes, penalty-joined cells, exact answers for the block."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import central_difference, relative_error

from jaxdem.geometry.honeycomb import honeycomb_rectangle
from jaxdem.models.fhem import fhem_params, fhem_system
from jaxdem.solve.fhem_static import cell_stress, solve_fhem_jit


def test_honeycomb_rectangle_has_straight_faces_and_no_area_error():
    mesh = honeycomb_rectangle(4, 3, a=0.2)
    assert mesh.area == pytest.approx(mesh.width * mesh.height, rel=1e-14)
    assert mesh.width == pytest.approx(4 * np.sqrt(3) * 0.2) and mesh.height == pytest.approx(4.5 * 0.2)
    assert sorted({len(c) for c in mesh.cells}) == [4, 5, 6]  # quarter, half and whole hexagons
    normals = mesh.edge_normal[mesh.interfaces]
    assert np.abs(normals[:, 0] + normals[:, 1]).max() < 1e-14
    assert np.abs(mesh.edge_mid[mesh.interfaces[:, 0]] - mesh.edge_mid[mesh.interfaces[:, 1]]).max() < 1e-12
    faces, counts = np.unique(mesh.face, return_counts=True)
    assert faces.tolist() == ["bottom", "left", "right", "top"]
    for name, length in (("left", mesh.height), ("right", mesh.height), ("bottom", mesh.width), ("top", mesh.width)):
        assert mesh.edge_length[mesh.external[mesh.face == name]].sum() == pytest.approx(length, rel=1e-13)


def _tension_block(element, nx=4, E=1.0, nu=0.25, alpha=1e4, a=1.0, stress=1e-3):
    """Uniaxial tension in x (plane strain): relative errors of E' and nu' and the solution."""
    mesh = honeycomb_rectangle(nx, nx, a)
    nodes = mesh.edge_cell.size
    side = {f: mesh.external[mesh.face == f] for f in ("left", "right", "top", "bottom")}
    fixed = np.zeros((nodes, 2), dtype=bool)
    fixed[side["left"], 0] = True
    fixed[side["left"][np.argmin(mesh.edge_mid[side["left"], 1])], 1] = True
    system = fhem_system(mesh, element, fixed=fixed)
    load = np.zeros((nodes, 2))
    load[side["right"], 0] = stress * mesh.edge_length[side["right"]]
    return mesh, system, side, fhem_params(system, E, nu, alpha=alpha, load=load)


def _moduli(mesh, side, sol, E, nu, stress):
    U = np.asarray(sol.displacement)
    eps_x = U[side["right"], 0].mean() / mesh.width
    eps_y = (U[side["top"], 1].mean() - U[side["bottom"], 1].mean()) / mesh.height
    return stress / eps_x / (E / (1 - nu**2)) - 1.0, -eps_y / eps_x / (nu / (1 - nu)) - 1.0


def test_vem_block_is_exact_up_to_the_penalty_compliance():
    errors = {}
    for alpha in (1e3, 1e4):
        mesh, system, side, params = _tension_block("vem", alpha=alpha)
        sol = solve_fhem_jit(system, params)
        assert float(sol.residual) < 1e-9
        errors[alpha] = _moduli(mesh, side, sol, 1.0, 0.25, 1e-3)
    # measured: E' error -5.6e-5 at alpha = 1e4 (about -0.56 / alpha), ten times more at 1e3
    assert abs(errors[1e4][0]) < 1e-4 and abs(errors[1e4][1]) < 1e-4
    assert errors[1e3][0] / errors[1e4][0] == pytest.approx(10.0, rel=0.02)


def test_bem_block_errors_are_those_of_the_paper_element():
    mesh, system, side, params = _tension_block("bem")
    sol = solve_fhem_jit(system, params)
    dE, dnu = _moduli(mesh, side, sol, 1.0, 0.25, 1e-3)
    # measured for a 4 x 4 block: E' -1.85 %, nu' +25.2 % (the n = 1 cell's patch-test error)
    assert dE == pytest.approx(-0.0185, abs=5e-4)
    assert dnu == pytest.approx(0.252, abs=5e-3)


def test_rigid_motion_of_the_boundary_strains_nothing_in_vem_cells():
    mesh = honeycomb_rectangle(3, 3)
    nodes = mesh.edge_cell.size
    fixed = np.zeros((nodes, 2), dtype=bool)
    fixed[mesh.external] = True
    x = mesh.edge_mid
    rigid = np.stack([1e-3 - 2e-3 * x[:, 1], -5e-4 + 2e-3 * x[:, 0]], axis=1)
    for element, tol in (("vem", 1e-9), ("bem", None)):
        system = fhem_system(mesh, element, fixed=fixed)
        sol = solve_fhem_jit(system, fhem_params(system, 1.0, 0.3, prescribed=rigid))
        error = np.abs(np.asarray(sol.displacement) - rigid).max() / np.abs(rigid).max()
        if tol is None:
            assert error > 1e-2  # the BEM cell does not annihilate the rotation (measured 3.6 %)
        else:  # measured at the default alpha = 1e6: 3.8e-10, the penalty's round-off (3e-12 at 1e4)
            assert error < tol and float(jnp.abs(sol.interface_traction).max()) < 1e-10


def test_same_answer_in_m_pa_and_mm_mpa():
    mesh, system, side, params = _tension_block("bem", E=30e9, nu=0.2, a=0.05, stress=2e6)
    mesh_mm, system_mm, side_mm, params_mm = _tension_block("bem", E=30e3, nu=0.2, a=50.0, stress=2.0)
    u = np.asarray(solve_fhem_jit(system, params).displacement)
    u_mm = np.asarray(solve_fhem_jit(system_mm, params_mm).displacement)
    assert relative_error(u_mm * 1e-3, u) < 1e-10


@pytest.mark.parametrize("element", ["bem", "vem"])
def test_gradients_wrt_E_nu_and_penalty(element):
    mesh, system, side, params = _tension_block(element, nx=2)

    def gauge(x):
        E, nu, alpha = x
        p = fhem_params(system, E, nu, alpha=alpha, load=params.load)
        return solve_fhem_jit(system, p).displacement[side["right"], 0].mean()

    x = np.array([1.3, 0.22, 50.0])
    g = jax.grad(gauge)(jnp.asarray(x))
    assert relative_error(g, central_difference(jax.jit(gauge), x, 1e-6)) < 1e-6  # measured ~1e-9


@pytest.mark.parametrize("E, nu, alpha", [(0.0, 0.2, 1e4), (1.0, 0.5, 1e4), (1.0, 0.2, -1.0)])
def test_bad_fhem_parameters(E, nu, alpha):
    from jaxdem.errors import InvalidParameterError

    system = fhem_system(honeycomb_rectangle(1, 1))
    with pytest.raises(InvalidParameterError):
        fhem_params(system, E, nu, alpha=alpha)


@pytest.mark.slow
def test_cantilever_against_a_fine_fem_continuum():
    from cantilever import HEIGHT, LENGTH, NU, TRACTION, E, cantilever_tip, fhem_cantilever

    reference = cantilever_tip(LENGTH, HEIGHT, E, NU, TRACTION)  # P2, 37 570 DOF; converged to 1e-4

    def error(rows, element, tau=1.0):
        system, params, tip = fhem_cantilever(rows, element)
        params = eqx.tree_at(lambda p: p.tau, params, jnp.asarray(tau))
        return tip(solve_fhem_jit(system, params).displacement) / reference - 1.0

    vem = [error(rows, "vem") for rows in (4, 8)]
    # measured: +2.1 %, +0.7 % at the default tau = 1 (the higher modes as stiff as the mean strain mode)
    assert vem[0] == pytest.approx(0.021, abs=2e-3) and vem[1] == pytest.approx(0.0070, abs=1e-3)
    soft = [error(rows, "vem", 0.25) for rows in (4, 8)]
    # measured at tau = 1/4 (about the former default): +17.2 %, +5.1 %: like h^1.8
    assert soft[0] == pytest.approx(0.172, abs=5e-3) and soft[1] == pytest.approx(0.051, abs=3e-3)
    bem = [error(rows, "bem") for rows in (4, 8)]
    # the paper's cell resists rigid rotation (a net moment 1.46 mu a^2 theta per cell), so the
    # beam is ~20 times too stiff and refinement does not help: measured -96.0 %, -95.6 %
    assert bem[0] < -0.9 and bem[1] < -0.9


def test_mechanisms_between_cells_fail_the_checked_solve():
    from jaxdem.errors import SingularAssemblyError
    from jaxdem.solve.fhem_static import solve_fhem

    mesh, system, side, params = _tension_block("vem")
    assert float(solve_fhem(system, params).residual) < 1e-14  # backward error, measured 1e-16
    fixed = ~np.asarray(system.free).reshape(-1, 2)
    # no tangential springs: VEM cells slide along their interfaces (Cholesky fails). BEM
    # cells do not: their spurious resistance to rotation holds the assembly together.
    with pytest.raises(SingularAssemblyError, match="mechanism"):
        solve_fhem(system, fhem_params(system, 1.0, 0.25, kt_ratio=0.0, load=params.load))
    bem = fhem_system(mesh, "bem", fixed=fixed)
    assert float(solve_fhem(bem, fhem_params(bem, 1.0, 0.25, kt_ratio=0.0, load=params.load)).residual) < 1e-14


def test_cell_stress_of_the_tension_block_and_the_deformed_mesh_plot(tmp_path):
    from jaxdem.io.plotting import fhem_deformed

    mesh, system, side, params = _tension_block("vem", stress=2e-3)
    sol = solve_fhem_jit(system, params)
    stress = np.asarray(cell_stress(system, params, sol.displacement))
    assert stress.shape == (mesh.n_cells, 3)
    # uniform uniaxial stress: s_xx = 2e-3, s_yy = s_xy = 0 in every cell (measured to ~1e-7)
    assert np.abs(stress - [2e-3, 0.0, 0.0]).max() < 1e-6
    path = fhem_deformed(mesh, sol.displacement, stress, tmp_path / "deformed.png")
    png = path.read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


@pytest.mark.slow
def test_refining_the_paper_cell_edges_helps_bending_only_slowly():
    from cantilever import HEIGHT, LENGTH, NU, TRACTION, E, cantilever_tip, fhem_cantilever

    reference = cantilever_tip(LENGTH, HEIGHT, E, NU, TRACTION, refine=3)
    errors = []
    for n in (1, 2, 4):
        system, params, tip = fhem_cantilever(4, "bem", n=n)
        errors.append(tip(solve_fhem_jit(system, params).displacement) / reference - 1.0)
    # measured: -96.0 %, -90.5 %, -79.7 % (-62.5 % with n = 8): the rotation error falls with n
    assert errors == pytest.approx([-0.960, -0.905, -0.797], abs=5e-3)
