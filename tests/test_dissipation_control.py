"""Dissipation control (jaxdem.solve.dissipation_control) through a snap-back, against the
closed form of a bar with one softening interface.

A bar of ``CELLS`` FHEM cells in a row (plane stress, free lateral faces, two nodes per
edge so that the interfaces carry moments) is pulled at its right end. Its middle interface
is weaker than the others, so it alone cracks; the rest of the bar unloads elastically. With
the traction ``t`` of the bar (height ``a``), the end displacement is

    u = t C + delta(t),  C = L / E + (interfaces - 1) / k_n,

with ``delta = t / k_n`` before the peak and ``delta_c - t (delta_c - delta_0) / T`` on the
softening branch (``delta_0 = T / k_n``, ``delta_c = 2 G / T``). The bar snaps back when
``C > (delta_c - delta_0) / T``: the end moves back while the crack opens. The energy the
crack dissipates to its end is ``G a``, for every cell size.
"""

import functools

import jax.numpy as jnp
import numpy as np
import pytest

from jaxdem.contact.bond import bond_params
from jaxdem.errors import InvalidParameterError
from jaxdem.geometry.honeycomb import honeycomb_mesh
from jaxdem.models.fhem import edge_nodes, fhem_params, fhem_system
from jaxdem.solve.dissipation_control import run_fhem_dissipation

E, NU, T, G, ALPHA, CELLS, PULL = 10e9, 0.2, 3e6, 30.0, 1e3, 8, 1e-4


def _bar(a):
    w = np.sqrt(3.0) * a * CELLS
    mesh = honeycomb_mesh(np.array([[0.0, -a / 2], [w, -a / 2], [w, a / 2], [0.0, a / 2]]), a,
                          face_names=("bottom", "right", "top", "left"))
    left = edge_nodes(mesh.external[mesh.face == "left"], 2).ravel()
    right = edge_nodes(mesh.external[mesh.face == "right"], 2).ravel()
    fixed = np.zeros((mesh.edge_cell.size * 2, 2), bool)
    fixed[left, 0] = fixed[right, 0] = True
    fixed[left[0], 1] = True
    system = fhem_system(mesh, "trefftz", plane="stress", fixed=fixed, n=2)
    x = np.asarray(system.node_xy)[np.asarray(system.spring_dofs)[:, 0] // 2, 0]
    weak = np.isclose(x, x[np.argmin(np.abs(x - x.mean()))])
    kn = ALPHA * E / a
    law = bond_params(len(x), kn=kn, kt=kn, tensile=np.where(weak, T, 2 * T), cohesion=10 * T, tan_phi=0.5,
                      fracture_energy=G, shear_breaks=False)
    pull = np.zeros((system.n_nodes, 2))
    pull[right, 0] = PULL * a / 0.1
    return system, fhem_params(system, E, NU, alpha=ALPHA), law, pull, right, kn


@pytest.fixture(scope="module")
def runs():
    """The run of the bar of cell side ``a``, on first use (one program serves every
    side: the meshes differ only by their scale)."""

    @functools.cache
    def run(a):
        system, params, law, pull, right, kn = _bar(a)
        res = run_fhem_dissipation(system, params, law, np.zeros_like(pull), pull, steps=80, load_step=0.25,
                                   energy_step=G * a / 50)
        return res, right, kn

    return run


def _against_closed_form(res, a, right, kn):
    """Per converged step of the bar of side ``a``: traction ``t``, end displacement ``u``,
    whether the step was dissipation-controlled, and ``u`` of the closed form at ``t``."""
    ok = np.asarray(res.converged)
    t = np.asarray(res.reaction)[:, right, 0].sum(axis=1)[ok] / a
    u = np.asarray(res.lam)[ok] * PULL
    softening = np.asarray(res.controlled)[ok]
    C = np.sqrt(3.0) * a * CELLS / E + (CELLS - 2) / kn
    delta0, delta_c = T / kn, 2 * G / T
    assert C > (delta_c - delta0) / T  # the case snaps back
    return t, u, softening, np.where(softening, t * C + delta_c - t * (delta_c - delta0) / T, t * (C + 1 / kn))


def test_the_path_follows_the_snap_back_of_the_closed_form(runs):
    a = 0.1
    res, right, kn = runs(a)
    t, u, softening, closed = _against_closed_form(res, a, right, kn)
    # measured: 6.7e-5 of the largest displacement (the penalty's 1/alpha in the cells' fit),
    # while the crack carries load (once through, its opening is not the line's)
    carrying = t > 0.01 * T
    assert np.max(np.abs(u - closed)[carrying]) < 2e-4 * u.max()
    assert 0.95 * T < np.max(t) <= T  # steps of 0.06 T under load control, then on the softening line
    # through the snap-back: past the peak the end goes back while the load falls
    after = softening & (t < 0.9 * T)
    assert after.sum() > 20 and np.all(np.diff(u[after]) < 0) and np.all(np.diff(t[after]) < 0)
    assert t[-1] < 0.05 * T  # to the end of the crack


@pytest.mark.parametrize("a", [pytest.param(0.05, marks=pytest.mark.slow), 0.1,
                               pytest.param(0.2, marks=pytest.mark.slow)])
def test_the_crack_dissipates_its_fracture_energy_on_every_cell_size(runs, a):
    res, _, _ = runs(a)
    ok = np.asarray(res.converged)
    # measured: 1.0007, 1.0014, 1.0029 G a (the last step, halved until it converges, ends
    # just past the crack's end)
    assert float(np.asarray(res.dissipated)[ok][-1]) == pytest.approx(G * a, rel=5e-3)
    assert np.asarray(res.intact)[ok][-1].min() < 1e-3  # the weak interface is through


@pytest.mark.slow
def test_energy_steps_that_grow_follow_the_same_line_in_fewer_steps(runs):
    """From G a / 200, growing to G a / 10: half the steps of the fixed G a / 50, the same
    distance from the closed form while the crack carries load; the last step's jump
    through the crack's end overshoots the dissipation by 4 % (measured 1.043 G a)."""
    a = 0.1
    system, params, law, pull, right, kn = _bar(a)
    res = run_fhem_dissipation(system, params, law, np.zeros_like(pull), pull, steps=40, load_step=0.25,
                               energy_step=G * a / 200, max_energy_step=G * a / 10)
    ok = np.asarray(res.converged)
    t, u, _, closed = _against_closed_form(res, a, right, kn)
    carrying = t > 0.01 * T
    assert np.max(np.abs(u - closed)[carrying]) < 2e-4 * u.max()  # measured 7.2e-5, as the fixed step's
    fixed = np.asarray(runs(a)[0].converged).sum()
    assert ok.sum() <= 0.6 * fixed and t[-1] < 0.01 * T  # measured 32 steps against 67
    assert float(np.asarray(res.dissipated)[ok][-1]) == pytest.approx(G * a, rel=0.06)


def test_a_law_without_fracture_energy_is_named():
    system, params, law, pull, _, _ = _bar(0.1)
    brittle = bond_params(law.kn.shape[0], kn=law.kn, kt=law.kt, tensile=law.tensile, cohesion=law.cohesion,
                          shear_breaks=False)
    with pytest.raises(InvalidParameterError, match="fracture_energy"):
        run_fhem_dissipation(system, params, brittle, jnp.zeros_like(pull), pull, steps=2, load_step=1.0,
                             energy_step=1.0)
