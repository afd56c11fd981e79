"""The paper's constant-element BEM hexagon (eq. 2-4): integrals, rigid modes, patch test, scale."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import central_difference, relative_error
from scipy.integrate import quad

from jaxdem.elements import LOG_REFERENCE, bem_matrices, hexagon_boundary, hexagon_stiffness, kelvin_kernels
from jaxdem.elements.segment_integrals import segment_moments
from jaxdem.errors import InvalidParameterError


def _closed_form_integrals(x, p1, p2, nu, rho):
    """int u*, int p* over segment p1-p2 from the moments (same algebra as bem_matrices)."""
    L = np.linalg.norm(p2 - p1)
    t = (p2 - p1) / L
    n = np.array([t[1], -t[0]])
    m = {k: float(v[0, 0]) for k, v in segment_moments(x[None], 0.5 * (p1 + p2)[None], np.array([L / 2]),
                                                        t[None], n[None]).items()}
    A, B = -1 / (8 * np.pi * (1 - nu)), -1 / (4 * np.pi * (1 - nu))
    tt, tn, nt, nn = np.outer(t, t), np.outer(t, n), np.outer(n, t), np.outer(n, n)
    G = A * ((3 - 4 * nu) * np.eye(2) * (m["I_ln"] - L * np.log(rho)) - (tt * m["I_tt"] + (tn + nt) * m["I_tn"] + nn * m["I_nn"]))
    H = B * ((1 - 2 * nu) * np.eye(2) * m["theta"] + 2 * (tt * m["J_tt"] + (tn + nt) * m["J_tn"] + nn * m["J_nn"])
             - (1 - 2 * nu) * (tn - nt) * m["L"])
    return G, H


def _quadrature(x, p1, p2, nu, rho, split=None, with_p=True):
    L = np.linalg.norm(p2 - p1)
    t = (p2 - p1) / L
    n = np.array([t[1], -t[0]])
    foot = np.clip(np.dot(x - p1, t), 0, L)
    points = sorted({0.0, foot, L} | ({split} if split is not None else set()))
    G, H = np.zeros((2, 2)), np.zeros((2, 2))
    for a in range(2):
        for b in range(2):
            for s0, s1 in zip(points, points[1:]):
                if s1 - s0 < 1e-15:
                    continue
                def ker(s, which):
                    u, p = kelvin_kernels(x, (p1 + s * t)[None], n[None], nu, rho=rho)
                    return (u if which == 0 else p)[0, a, b]
                G[a, b] += quad(ker, s0, s1, args=(0,), epsabs=1e-15, epsrel=1e-14, limit=200)[0]
                if with_p:
                    H[a, b] += quad(ker, s0, s1, args=(1,), epsabs=1e-15, epsrel=1e-14, limit=200)[0]
    return G, H


def _geometry_sweep():
    rng = np.random.default_rng(0)
    cases = []
    for _ in range(24):
        p1 = rng.normal(size=2)
        p2 = p1 + rng.uniform(0.3, 3.0) * np.array([np.cos(th := rng.uniform(0, 2 * np.pi)), np.sin(th)])
        x = rng.normal(size=2) * 2.0
        cases.append((x, p1, p2))
    # collinear source beyond the end, and sources close to the segment
    p1, p2 = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    cases += [(np.array([1.7, 0.0]), p1, p2), (np.array([-0.4, 0.0]), p1, p2),
              (np.array([0.3, 0.05]), p1, p2), (np.array([1.02, -0.03]), p1, p2)]
    return cases


# QUADPACK warns about round-off on entries that are zero to round-off; the comparison is the check
@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("nu", [-0.6, 0.0, 0.3, 0.49])
def test_closed_form_integrals_equal_quadrature(nu):
    worst = 0.0
    for x, p1, p2 in _geometry_sweep():
        G, H = _closed_form_integrals(x, p1, p2, nu, rho=1.7)
        Gq, Hq = _quadrature(x, p1, p2, nu, rho=1.7)
        worst = max(worst, np.abs(G - Gq).max() / np.abs(Gq).max(), np.abs(H - Hq).max() / np.abs(Hq).max())
    assert worst <= 1e-12  # measured ~1e-15


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
def test_self_element_integrals():
    # log-singular u* and the principal value of p* over the element that holds the source
    p1, p2, nu = np.array([0.2, -0.1]), np.array([1.1, 0.6]), 0.27
    x = 0.5 * (p1 + p2)
    L = np.linalg.norm(p2 - p1)
    t = (p2 - p1) / L
    n = np.array([t[1], -t[0]])
    m = {k: float(v[0, 0]) for k, v in segment_moments(x[None], x[None], np.array([L / 2]), t[None], n[None]).items()}
    assert m["theta"] == 0.0 and m["L"] == 0.0
    G, _ = _closed_form_integrals(x, p1, p2, nu, rho=1.0)
    Gq, _ = _quadrature(x, p1, p2, nu, rho=1.0, split=L / 2, with_p=False)
    assert np.abs(G - Gq).max() / np.abs(Gq).max() < 1e-12
    # p* is odd about the source along its own element: the principal value vanishes
    s = np.linspace(1e-3, L / 2, 50)
    up = kelvin_kernels(x, x + s[:, None] * t, np.tile(n, (50, 1)), nu)[1]
    down = kelvin_kernels(x, x - s[:, None] * t, np.tile(n, (50, 1)), nu)[1]
    assert np.abs(up + down).max() < 1e-12 * np.abs(up).max()


def _strain_state(boundary, nu):
    eps = np.array([[1.0, 0.2], [0.2, -0.3]])
    lam = 2 * nu / (1 - 2 * nu)  # mu = 1, plane strain
    sigma = lam * np.trace(eps) * np.eye(2) + 2 * eps
    return (boundary.nodes @ eps.T).ravel(), (boundary.normals @ sigma.T).ravel()


def _measures(n, nu=0.25, orientation="flat"):
    boundary = hexagon_boundary(n, orientation)
    K = np.asarray(hexagon_stiffness(2 * (1 + nu), nu, 1.0, n=n, orientation=orientation))  # mu = 1, a = 1
    rot = np.stack([-boundary.nodes[:, 1], boundary.nodes[:, 0]], 1).ravel()
    u, p = _strain_state(boundary, nu)
    return {
        "translation": max(np.abs(K @ np.tile([1.0, 0.0], 6 * n)).max(), np.abs(K @ np.tile([0.0, 1.0], 6 * n)).max()) / np.abs(K).max(),
        "rotation": np.linalg.norm(K @ rot) / (np.linalg.norm(K, 2) * np.linalg.norm(rot)),
        "asymmetry": np.linalg.norm(K - K.T) / np.linalg.norm(K),
        "patch": np.linalg.norm(K @ u - p) / np.linalg.norm(p),
    }


def test_translations_are_exact_rotation_and_asymmetry_are_not():
    m = _measures(1)
    assert m["translation"] < 1e-14  # measured 4e-16
    # docs/theory.md ("Corrections to the paper") reports ~8 % asymmetry and ~6 % rotation error; measured with
    # rho = 1.25 a (the asymmetry depends on rho: 8.0 % with rho = a):
    assert m["asymmetry"] == pytest.approx(0.0515, abs=2e-4)
    assert m["rotation"] == pytest.approx(0.0592, abs=2e-4)


def test_patch_test_error_and_refinement():
    errors = [_measures(n)["patch"] for n in (1, 2, 4, 8)]
    # measured 8.81 %, 6.57 %, 4.64 %, 3.24 %: the n^-1/2 convergence of docs/theory.md
    assert errors[0] == pytest.approx(0.0881, abs=2e-4)
    for a, b in zip(errors, errors[1:]):
        assert 0.65 < b / a < 0.75
    for n in (2, 4):
        assert _measures(n)["translation"] < 1e-13


def test_pointy_is_the_flat_element_turned_by_30_degrees():
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    Q = np.kron(np.eye(6), np.array([[c, -s], [s, c]]))
    flat = np.asarray(hexagon_stiffness(3.0, 0.2, 1.0))
    pointy = np.asarray(hexagon_stiffness(3.0, 0.2, 1.0, orientation="pointy"))
    assert np.abs(pointy - Q @ flat @ Q.T).max() < 1e-13 * np.abs(flat).max()


def test_plane_stress_is_plane_strain_with_effective_constants():
    E, nu = 30e9, 0.3
    stress = hexagon_stiffness(E, nu, 0.1, plane="stress")
    strain = hexagon_stiffness(E * (1 + 2 * nu) / (1 + nu) ** 2, nu / (1 + nu), 0.1, plane="strain")
    assert relative_error(stress, strain) < 1e-14


def test_scale_free_for_any_unit_and_far_from_the_degenerate_scale():
    E, nu = 69e9, 0.25
    reference = np.asarray(hexagon_stiffness(E, nu, 1.0))
    for a in (1e-3, 1.2, 1.43, 1.7, 1e3):
        assert relative_error(np.asarray(hexagon_stiffness(E, nu, a)) * a, reference) < 1e-13
    # m/Pa versus mm/MPa: same tractions for the same physical displacement field
    u = np.random.default_rng(1).normal(size=12) * 1e-6
    p_si = np.asarray(hexagon_stiffness(E, nu, 0.05)) @ u  # Pa
    p_mm = np.asarray(hexagon_stiffness(E * 1e-6, nu, 50.0)) @ (u * 1e3)  # MPa (N/mm^2)
    assert relative_error(p_mm * 1e6, p_si) < 1e-12


def _conditioning(nu, effective_side):
    """s_min / s_max of G for the unit hexagon with ln(r / rho), rho = 1 / effective_side."""
    from jaxdem.elements import bem_hexagon

    boundary = hexagon_boundary(1)
    G, _ = bem_matrices(boundary, nu)
    # shift the log reference from LOG_REFERENCE to 1 / effective_side
    A = -1 / (8 * np.pi * (1 - nu))
    shift = A * (3 - 4 * nu) * np.log(LOG_REFERENCE * effective_side)
    lengths = np.repeat(boundary.lengths, 2)
    G = np.asarray(G) + shift * np.tile(np.eye(2), (6, 6)) * lengths[None, :]
    s = np.linalg.svd(G, compute_uv=False)
    assert bem_hexagon.LOG_REFERENCE == LOG_REFERENCE
    return s[-1] / s[0]


@pytest.mark.parametrize("nu, degenerate", [(-0.9, 1.2), (0.25, 1.43)])
def test_log_reference_keeps_the_element_off_the_degenerate_scale(nu, degenerate):
    # with ln r in user units, G is singular at a side near `degenerate`
    assert _conditioning(nu, degenerate) < 5e-3
    # jaxdem's element sits at effective side 1 / LOG_REFERENCE = 0.8, on the plateau
    assert _conditioning(nu, 1.0 / LOG_REFERENCE) > 0.25  # measured 0.333, 0.256


def test_gradients_wrt_E_nu_and_size():
    u = np.random.default_rng(2).normal(size=12)

    def gauge(x):
        E, nu, a = x
        return jnp.dot(u, hexagon_stiffness(E, nu, a) @ u)

    x = np.array([2.0, 0.27, 0.8])
    g = jax.grad(gauge)(jnp.asarray(x))
    assert relative_error(g, central_difference(gauge, x, 1e-6)) < 1e-8  # measured ~1e-10


@pytest.mark.parametrize("E, nu, n, orientation", [(-1.0, 0.2, 1, "flat"), (1.0, 0.5, 1, "flat"),
                                                   (1.0, -1.0, 1, "flat"), (1.0, 0.2, 0, "flat"),
                                                   (1.0, 0.2, 1, "round")])
def test_bad_element_input(E, nu, n, orientation):
    with pytest.raises(InvalidParameterError):
        hexagon_stiffness(E, nu, 1.0, n=n, orientation=orientation)


def test_rigid_rotation_leaves_a_net_moment_on_the_paper_cell():
    # why BEM-cell assemblies are far too stiff in bending (tests/test_fhem_assembly.py)
    boundary = hexagon_boundary(1)
    K = np.asarray(hexagon_stiffness(2.5, 0.25, 1.0))  # mu = 1, a = 1
    rot = np.stack([-boundary.nodes[:, 1], boundary.nodes[:, 0]], 1).ravel()
    f = (K @ rot).reshape(-1, 2) * boundary.lengths[:, None]
    assert np.abs(f.sum(axis=0)).max() < 1e-14
    moment = np.sum(boundary.nodes[:, 0] * f[:, 1] - boundary.nodes[:, 1] * f[:, 0])
    assert moment == pytest.approx(1.4618, abs=1e-3)  # measured 1.46177 mu a^2 per unit rotation
