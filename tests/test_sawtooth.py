"""The softening saw-tooth (jaxdem.contact.softening.saw_tooth) and the FHEM saw-tooth path
(jaxdem.solve.sawtooth), against exact answers.

- A spring pulled apart (or slid) along its teeth dissipates the fracture energy, to
  round-off, for any tooth count: the teeth are energy-regularised.
- The saw-tooth path of a bar with one weak interface: the first event is at the weak
  interface's strength exactly; every event is on the weak interface, tooth by tooth,
  until it is through.
- The state at the peak, re-solved directly (the cells' and springs' matrix assembled anew,
  one sparse solve) reads the peak load: the low-rank (Woodbury) engine is exact.
- Strengths doubled and the fracture energy quadrupled double a disc's peak exactly.
- SPFC bonds soften along the same teeth: a chain of disks with one weak bond carries the
  weak bond's tooth strengths, event by event, its middle disk moving by the teeth's
  secant compliance.
- Bad input is named: a fracture energy too small to soften, one tooth, a non-symmetric cell.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from contact_cases import chain
from test_dissipation_control import T, _bar

from calibration.lab.fhem import InterfaceLaw, fhem_brazilian, saw_tooth_strength
from jaxdem.contact.bond import bond_params
from jaxdem.contact.softening import saw_tooth, saw_tooth_work
from jaxdem.errors import InvalidParameterError
from jaxdem.geometry.honeycomb import honeycomb_mesh
from jaxdem.models.fhem import edge_nodes, fhem_params, fhem_system
from jaxdem.solve import brittle_peak as bp
from jaxdem.solve.incremental import fhem_contact_model
from jaxdem.solve.sawtooth import fhem_saw_tooth, saw_tooth_peak, spfc_saw_tooth, spfc_saw_tooth_peak

KN, KT, TS, C = 5.5e15, 4.0e15, 10e6, 20e6  # a penalty interface of the scaled model (Pa/m, Pa)


@pytest.mark.parametrize("teeth", [2, 4, 10, 40])
def test_a_spring_pulled_apart_dissipates_its_fracture_energy(teeth):
    secant, tensile, cohesion = saw_tooth(KN, KT, np.array([TS]), np.array([C]), 100.0, 300.0, teeth)
    assert secant[0, 0] == 1.0 and tensile[0, 0] == TS and cohesion[0, 0] == pytest.approx(C)
    assert np.all(np.diff(secant) < 0) and np.all(np.diff(tensile) < 0) and np.all(np.diff(cohesion) < 0)
    # measured: 1 - 2e-16 .. 1 + 1e-15 (the bisection's resolution)
    assert saw_tooth_work(secant, tensile, KN, np.zeros((1, 1)))[0] == pytest.approx(100.0, rel=1e-12)
    assert saw_tooth_work(secant, cohesion, KT, np.zeros((1, 1)))[0] == pytest.approx(300.0, rel=1e-12)
    # without a mode II energy the cohesion falls with the tensile strength
    _, tensile, cohesion = saw_tooth(KN, KT, np.array([TS]), np.array([C]), 100.0, None, teeth)
    assert np.allclose(cohesion / C, tensile / TS)


@pytest.mark.parametrize("options, message", [
    (dict(fracture_energy=TS**2 / (2 * KN)), "snap back by itself"),
    (dict(fracture_energy=100.0, teeth=1), "at least two teeth"),
])
def test_bad_saw_teeth_are_named(options, message):
    teeth = options.pop("teeth", 10)
    with pytest.raises(InvalidParameterError, match=message):
        saw_tooth(KN, KT, np.array([TS]), np.array([C]), options["fracture_energy"], None, teeth)


def _bar_run(a, teeth=10):
    system, params, law, pull, right, _ = _bar(a)
    weights = np.zeros((system.n_nodes, 2))
    weights[right, 0] = 1.0
    probe = np.zeros((1, system.n_nodes, 2))
    probe[0, right[0], 0] = 1.0
    record = fhem_saw_tooth(system, params, law, pull, weights, probes=probe, teeth=teeth, past_peak=0.99)
    return system, params, law, pull, weights, record


@pytest.mark.parametrize("a", [0.05, 0.2])
def test_the_bar_cracks_through_its_weak_interface(a):
    system, _, law, _, _, r = _bar_run(a)
    weak = np.flatnonzero(np.asarray(law.tensile) == T)
    assert r.load[0] == pytest.approx(T * a, rel=1e-9)  # measured 1.5e-12
    assert r.peak_load == pytest.approx(T * a, rel=1e-9)
    assert set(r.interface.tolist()) == set(weak.tolist())
    assert r.bracketed and not r.unsettled.any()
    through = r.cracked_after(r.load.size - 1)
    assert np.all(through[weak]) and through.sum() == weak.size
    assert r.load.size == 10 * weak.size  # every tooth of the weak springs, nothing else
    # the last event: the second spring's last tooth, T / 10 on half the section (measured 0.0500014 T a)
    assert r.load[-1] == pytest.approx(0.05 * T * a, rel=1e-3)


def _direct_reading(system, params, law, pull, weights, crack, teeth, n_teeth):
    """The unit loading's reading of the assembly with contacts in ``crack`` states at
    ``teeth``: cells and springs assembled anew (SciPy), one direct solve."""
    model, scaled = fhem_contact_model(system, params, law)
    pattern, free = system.pattern, np.asarray(model.free)
    weight = np.asarray(model.weight)
    nc = weight.size
    kn = np.broadcast_to(np.asarray(scaled.kn), (nc,)) * weight
    kt = np.broadcast_to(np.asarray(scaled.kt), (nc,)) * weight
    secant, _, _ = saw_tooth(kn, kt, np.broadcast_to(np.asarray(scaled.tensile), (nc,)) * weight,
                             np.broadcast_to(np.asarray(scaled.cohesion), (nc,)) * weight,
                             np.broadcast_to(np.asarray(scaled.fracture_energy), (nc,)) * weight, None, n_teeth,
                             np.full(nc, float(scaled.residual)))
    blocks = bp.contact_blocks(crack, kn, kt, np.broadcast_to(np.asarray(scaled.tan_phi_r), (nc,)),
                               np.full(nc, float(scaled.residual)), np, secant[np.arange(nc),
                                                                               np.minimum(teeth, n_teeth - 1)])
    b, dofs = np.asarray(model.b), np.asarray(model.dofs)
    K = sp.csr_matrix((np.asarray(model.linear), (np.asarray(pattern.rows), np.asarray(pattern.cols))),
                      shape=(pattern.n, pattern.n)).tolil()
    local = np.einsum("cra,crs,csb->cab", b, blocks, b)
    for c in range(nc):
        K[np.ix_(dofs[c], dofs[c])] += local[c]
    K = K.tocsr()
    u = np.where(free, 0.0, pull.reshape(-1) / system.a)
    u[free] = spla.spsolve(K[free][:, free].tocsc(), -(K[free] @ u))
    return float(weights.reshape(-1) @ (K @ u)) * float(params.E) * system.a


def _strip(tensile=3e6, cohesion=6e6, tan_phi=0.5, energy=30.0, sheared=False):
    """A strip of honeycomb cells pulled apart (``sheared``: its right face moved along it
    and pressed against it), its interfaces softening with random tensile strengths:
    ``(system, params, law, pull, weights)``, the weights reading the force along the motion."""
    a = 0.1
    mesh = honeycomb_mesh(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.6], [0.0, 0.6]]), a,
                          face_names=("bottom", "right", "top", "left"))
    left, right = (edge_nodes(mesh.external[mesh.face == f], 2) for f in ("left", "right"))
    fixed = np.zeros((mesh.edge_cell.size * 2, 2), bool)
    fixed[left] = fixed[right] = True
    system = fhem_system(mesh, "trefftz", plane="stress", fixed=fixed, n=2)
    ni = system.spring_dofs.shape[0]
    law = bond_params(ni, kn=1e3 * 10e9 / a, kt=1e3 * 10e9 / a,
                      tensile=tensile * np.random.default_rng(0).uniform(0.8, 1.2, ni), cohesion=cohesion,
                      tan_phi=tan_phi, tan_phi_r=tan_phi, fracture_energy=energy, shear_breaks=False)
    pull = np.zeros((system.n_nodes, 2))
    pull[right] = [-2e-6, 1e-5] if sheared else [1e-5, 0.0]
    weights = np.zeros((system.n_nodes, 2))
    weights[right] = [0.0, 1.0] if sheared else [1.0, 0.0]
    return system, fhem_params(system, 10e9, 0.2, alpha=1e3), law, pull, weights


def test_the_peak_state_solved_directly_reads_the_peak_load():
    """The engine's low-rank solves against one direct solve of the state at the peak."""
    system, params, law, pull, weights = _strip()
    r = fhem_saw_tooth(system, params, law, pull, weights, teeth=6)
    assert r.bracketed and r.cracked.any()
    reading = _direct_reading(system, params, law, pull, weights, r.crack, r.teeth, r.n_teeth)
    # measured: 2.2e-12
    assert reading * r.multiplier[r.peak] == pytest.approx(r.peak_load, rel=1e-8)


def test_a_run_stopped_inside_a_cascade_is_the_start_of_a_longer_one():
    """Stopping where the platen's load at its travel has fallen 30 % below the peak, even
    inside a cascade, drops no event before the stop and keeps the peak."""
    system, params, law, pull, weights = _strip()
    short = fhem_saw_tooth(system, params, law, pull, weights, teeth=6)
    long = fhem_saw_tooth(system, params, law, pull, weights, teeth=6, past_peak=0.9)
    n = short.load.size
    assert short.bracketed and n < long.load.size
    assert np.array_equal(short.interface, long.interface[:n]) and np.array_equal(short.tooth, long.tooth[:n])
    assert np.allclose(short.load, long.load[:n], rtol=1e-12)
    assert short.peak == long.peak and short.peak_load == pytest.approx(long.peak_load, rel=1e-12)


@pytest.mark.parametrize("sheared", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_gradients_of_the_peak_against_central_differences(sheared):
    """:func:`saw_tooth_peak` equals the run's peak, and its gradient in the tensile
    strength, cohesion, friction and fracture energy matches central differences of whole
    saw-tooth runs (the event sequence is locally constant). Pulled, the peak is an intact
    interface's tensile limit (cohesion and friction do not enter); sheared under pressure
    it is a shear limit after 242 events, with damaged, open, sticking and slipping
    interfaces in the state."""
    base = dict(tensile=3e6, cohesion=6e6, tan_phi=0.5, energy=30.0)
    system, params, law, pull, weights = _strip(**base, sheared=sheared)
    r = fhem_saw_tooth(system, params, law, pull, weights, teeth=6)
    assert r.bracketed and r.mode[r.peak] == int(sheared)

    def peak(values):
        _, _, law, _, _ = _strip(**dict(zip(base, values)), sheared=sheared)
        return saw_tooth_peak(system, params, law, pull, weights, r)

    x = jnp.array(list(base.values()))
    assert float(peak(x)) == pytest.approx(r.peak_load, rel=1e-9)  # measured 1.7e-12 / 1.7e-11
    grad = np.asarray(jax.grad(peak)(x))
    for k, name in enumerate(base):
        h = 1e-5 * float(x[k])

        def run(v):
            again = fhem_saw_tooth(*_strip(**dict(base, **{name: v}), sheared=sheared), teeth=6,
                                   max_events=r.peak + 1)
            assert again.peak == r.peak  # the same event sequence up to the peak
            return again.peak_load

        fd = (run(float(x[k]) + h) - run(float(x[k]) - h)) / (2 * h)
        # measured: pulled 1.3e-10 (T), 1.9e-7 (G), c and tan phi exactly 0; sheared 2.5e-9 (T),
        # 1.4e-11 (c), 1.6e-10 (tan phi), 2.2e-8 (G)
        assert grad[k] == pytest.approx(fd, rel=1e-5, abs=1e-9 * abs(r.peak_load) / float(x[k])), name


def test_an_spfc_chain_softens_tooth_by_tooth_in_its_weak_bond():
    system, _ = chain()
    kn, tensile, energy, teeth = 1e3, np.array([0.9, 1.0]), 0.01, 8
    law = bond_params(system.n_contacts, kn=kn, kt=kn, tensile=tensile, cohesion=5.0, tan_phi=0.5,
                      fracture_energy=energy)
    pull, weights, probe = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((1, 3, 3))
    pull[2, 0] = weights[2, 0] = probe[0, 1, 0] = 1.0
    r = spfc_saw_tooth(system, law, weights, pull, probes=probe, teeth=teeth, past_peak=0.99)
    weak = int(np.argmin(np.asarray(law.tensile)))
    assert r.load.size == teeth and (r.interface == weak).all() and (r.tooth == np.arange(teeth)).all()
    strength = 0.9 * (1.0 - np.arange(teeth) / teeth)  # the series chain carries each tooth's strength
    np.testing.assert_allclose(r.load, strength, rtol=1e-12)  # measured 2e-16
    secant = saw_tooth(np.full(1, kn), np.full(1, kn), np.full(1, 0.9), np.full(1, 5.0), np.full(1, energy), None,
                       teeth, np.full(1, float(law.residual)))[0][0]
    # the middle disk moves by the weak bond's opening: the load over its current secant
    np.testing.assert_allclose(r.gauges[:, 0], strength / (secant * kn), rtol=1e-10)
    through = r.cracked_after(teeth - 1)
    assert r.peak == 0 and through[weak] and not through[1 - weak]


def test_an_spfc_rectangles_peak_and_its_gradients_against_central_differences():
    """A 60-disk rectangle with softening bonds in compression: the peak comes after
    damage, the JAX peak reads the run's, and its gradients in kn, kt, N+, c, tan phi
    and G match central differences of whole runs."""
    from test_brittle_peak import LAW, _specimen

    _, b = _specimen("rectangle")
    weights, unit, breakable = np.asarray(b.weights), np.asarray(b.unit), np.asarray(b.breakable)
    names = ("kn", "kt", "tensile", "cohesion", "tan_phi", "fracture_energy")
    x = np.append(LAW[:5], 20.0)  # G: 16 times the bonds' elastic energy at N+

    def law(v):
        return bond_params(b.system.n_contacts, **dict(zip(names, v)), shear_breaks=False)

    r = spfc_saw_tooth(b.system, law(x), weights, unit, teeth=6, breakable=breakable)
    assert r.bracketed and r.peak > 0 and (r.teeth > 0).sum() > 1

    def peak(v):
        return spfc_saw_tooth_peak(b.system, law(v), weights, unit, r)

    value = float(peak(jnp.asarray(x)))
    assert value == pytest.approx(r.peak_load, rel=1e-9)  # measured: 6e-15 (a shear limit after 18 events)
    grad = np.asarray(jax.grad(peak)(jnp.asarray(x)))
    for k in range(x.size):
        h = 1e-5 * x[k]

        def run(v):
            again = spfc_saw_tooth(b.system, law(v), weights, unit, teeth=6, breakable=breakable,
                                   max_events=r.peak + 1)
            assert again.peak == r.peak
            return again.peak_load

        up, down = x.copy(), x.copy()
        up[k], down[k] = x[k] + h, x[k] - h
        fd = (run(up) - run(down)) / (2 * h)
        assert grad[k] == pytest.approx(fd, rel=1e-5, abs=1e-9 * value / x[k]), names[k]  # measured <= 3.3e-9


def test_a_non_symmetric_cell_is_named():
    mesh = honeycomb_mesh(np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 0.5], [0.0, 0.5]]), 0.1)
    fixed = np.zeros((mesh.edge_cell.size, 2), bool)
    fixed[mesh.external] = True
    bem = fhem_system(mesh, "bem", plane="stress", fixed=fixed)
    law = bond_params(bem.spring_dofs.shape[0], kn=1e14, kt=1e14, tensile=1e6, cohesion=1e6, fracture_energy=10.0,
                      shear_breaks=False)
    with pytest.raises(InvalidParameterError, match="not symmetric"):
        fhem_saw_tooth(bem, fhem_params(bem, 1e10, 0.2, alpha=1e3), law, np.zeros((bem.n_nodes, 2)),
                       np.zeros((bem.n_nodes, 2)))


@pytest.mark.slow
def test_a_brazilian_disc_on_random_cells_scales_with_its_strengths():
    """Doubling both strengths and quadrupling the fracture energy keeps every tooth's
    secant (the ductility 2 G k_n / T^2) and doubles every limit: the same event
    sequence, the peak and the first crack doubled exactly."""
    test = fhem_brazilian(4, a=0.05 / (np.sqrt(3) * 4), mesh="voronoi", seed=0)
    peak, first, r = saw_tooth_strength(test, 69e9, 0.26, InterfaceLaw(10e6, 20e6, 1.0, 100.0))
    peak2, first2, r2 = saw_tooth_strength(test, 69e9, 0.26, InterfaceLaw(20e6, 40e6, 1.0, 400.0))
    assert np.array_equal(r.interface, r2.interface) and r.bracketed
    assert peak2 == pytest.approx(2 * peak, rel=1e-9) and first2 == pytest.approx(2 * first, rel=1e-9)
    assert peak > 2 * first  # measured 37.5 against 11.5 MPa: the disc is smaller than its process zone
