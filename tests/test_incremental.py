"""Incremental quasi-static runs with contact laws: hand-checkable systems (Fig. 3 chain,
sheared pair, two FHEM cells), irreversibility, loss of equilibrium, gradients through
the whole path, and the stability of extreme cases."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from contact_cases import chain, pull_and_shear, shear_pair, two_cells
from helpers import central_difference, relative_error

from jaxdem.contact import bond_params
from jaxdem.models.fhem import fhem_params
from jaxdem.solve.incremental import LoadPath, run_fhem, run_spfc

STRENGTH = jnp.array([1.0, 1.2]) * 1e-3  # weak contact (0-1), strong contact (1-2)


def _chain_law(width=0.0, **kw):
    options = dict(kn=1.0, kt=0.5, tensile=STRENGTH, cohesion=2e-3, tan_phi=0.5, width=width)
    options.update(kw)
    return bond_params(2, **options)


@pytest.mark.parametrize("solver, width", [("newton", 0.0), ("secant", 0.0), ("newton", 1e-3)])
def test_chain_debonds_at_the_weaker_contact(solver, width):
    system, path = chain(steps=21, stretch=4e-3)  # increments of 2e-4: step 10 reaches N = 1e-3 exactly
    r = run_spfc(system, _chain_law(width), path, solver=solver)
    pull = np.asarray(r.reaction[:, 2, 0])
    assert np.asarray(r.converged).all()
    elastic = 11 if width == 0.0 else 10  # a smoothed bond at exactly its strength is half broken
    assert pull[:elastic] == pytest.approx(0.5 * np.linspace(0, 2e-3, 11)[:elastic], abs=2e-9)  # springs in series
    if width == 0.0:
        assert pull.max() == pytest.approx(1e-3, rel=1e-12)  # the weak bond's strength, exactly
    intact = np.asarray(r.intact[-1])
    assert intact[0] < 1e-6 and intact[1] > 0.99  # the weak contact broke, the strong one held
    assert np.abs(pull[12:]).max() < 1e-8  # cut: only the residual stiffness (1e-6 k_n) remains


def test_a_run_stops_once_the_load_has_dropped_past_its_peak():
    system, path = chain(steps=21, stretch=4e-3)
    full = run_spfc(system, _chain_law(), path)
    cut = run_spfc(system, _chain_law(), path, stop_after_drop=0.2)
    stopped = np.asarray(~cut.converged)
    first = int(np.argmax(stopped))
    # the bond breaks at increment 10; the load falls to ~0 at 11: increments from 12 on are not run
    assert first == 12 and stopped[first:].all() and not stopped[:first].any()
    assert np.asarray(cut.iterations)[first:].sum() == 0
    np.testing.assert_array_equal(np.asarray(cut.reaction[:first]), np.asarray(full.reaction[:first]))
    np.testing.assert_array_equal(np.asarray(cut.U[first:]), np.broadcast_to(np.asarray(cut.U[first - 1]),
                                                                               cut.U[first:].shape))


def test_smoothed_peak_converges_to_the_hard_peak():
    system, path = chain(steps=41, stretch=4.1e-3)  # the strength falls between two increments
    hard = run_spfc(system, _chain_law(0.0), path).peak_reaction(2, 0)
    errors = [run_spfc(system, _chain_law(w), path).peak_reaction(2, 0) / hard - 1 for w in (1e-1, 1e-2, 1e-3)]
    # measured: -27.8 %, -5.3 %, 0 and 0 at w = 1e-4 (the smoothed bond softens over a band of
    # relative width w; below the increment resolution the peaks coincide)
    assert errors[0] < errors[1] < errors[2] <= 1e-12 and abs(errors[2]) < 1e-3


def test_shear_slips_at_cohesion_plus_friction():
    system, path = shear_pair(steps=30, slide=1e-2, normal_load=1e-3)
    plastic = run_spfc(system, bond_params(1, 1.0, 0.5, 1e-3, 2e-3, 0.5, 0.3, shear_breaks=False), path)
    q = np.asarray(plastic.reaction[:, 1, 1])
    assert q.max() == pytest.approx(2e-3 + 1e-3 * 0.5, rel=1e-5)  # c + |N| tan(phi); residual slope 1e-6
    assert np.asarray(plastic.force[:, 0, 0]) == pytest.approx(-1e-3, rel=1e-9)  # the normal load
    breaking = run_spfc(system, bond_params(1, 1.0, 0.5, 1e-3, 2e-3, 0.5, 0.3, shear_breaks=True), path)
    q = np.asarray(breaking.reaction[:, 1, 1])
    assert q.max() < 2.5e-3 and q[-1] == pytest.approx(1e-3 * 0.3, rel=1e-4)  # residual friction |N| tan(phi_r)


def test_a_broken_bond_stays_broken_but_carries_compression():
    system, _ = chain()
    stretch = np.concatenate([np.linspace(0, 3e-3, 16), np.linspace(3e-3, -1e-3, 21)[1:], np.linspace(-1e-3, 3e-3, 21)[1:]])
    presc = np.zeros((stretch.size, 3, 3))
    presc[:, 2, 0] = stretch
    r = run_spfc(system, _chain_law(), LoadPath(jnp.zeros_like(jnp.asarray(presc)), jnp.asarray(presc)))
    pull = np.asarray(r.reaction[:, 2, 0])
    assert np.asarray(r.converged).all()
    first, pushed, again = pull[:16], pull[35], pull[36:]
    assert first.max() == pytest.approx(1e-3, rel=0.1)
    assert pushed == pytest.approx(-0.5e-3, rel=1e-6)  # both contacts in compression: the cut one too
    assert again.max() < 1e-8  # reloading in tension finds the bond broken


def test_load_control_past_the_peak_reports_the_failure_increment():
    system, path = chain(steps=12, stretch=1.5e-3, load_control=True)
    r = run_spfc(system, _chain_law(1e-2), path)
    assert r.failed_at() == 7  # the load of increment 7 (1.09e-3) exceeds what the weak bond carries
    assert np.all(np.isfinite(np.asarray(r.U))) and np.all(np.isfinite(np.asarray(r.reaction)))
    assert np.asarray(r.U[7:]) == pytest.approx(np.asarray(r.U[6])[None].repeat(5, axis=0))  # last good state kept


def _log_gradient_check(f, x):
    g = jax.grad(f)(jnp.log(jnp.asarray(x)))
    fd = central_difference(jax.jit(f), np.log(np.asarray(x)), 1e-6 / np.log(10))
    return relative_error(g, fd)


def test_gradients_through_the_path_match_central_differences():
    system, path = shear_pair(steps=20)

    def sheared(logx):
        kn, kt, c, tan_phi, tensile = jnp.exp(logx)
        law = bond_params(1, kn, kt, tensile, c, tan_phi, 0.3, width=0.05, shear_breaks=True)
        r = run_spfc(system, law, path)
        return jnp.sum(r.reaction[:, 1, 1]) / 1e-3 + r.U[-1, 1, 0] / 1e-3

    assert _log_gradient_check(sheared, [1.0, 0.5, 2e-3, 0.5, 1e-3]) < 1e-5  # measured 4e-9 (h = 1e-6)
    system, path = chain(steps=20)

    def peak(logx):
        kn, kt, tensile = jnp.exp(logx)
        r = run_spfc(system, _chain_law(0.05, kn=kn, kt=kt, tensile=STRENGTH / 1e-3 * tensile), path)
        return jnp.max(r.reaction[:, 2, 0]) / 1e-3 + r.U[5, 1, 0] / 1e-3

    assert _log_gradient_check(peak, [1.0, 0.5, 1e-3]) < 1e-5  # measured 4e-9


@pytest.mark.parametrize("element, a", [("vem", 1.0), ("bem", 1.0), pytest.param("vem", 0.05, marks=pytest.mark.slow)])
def test_two_fhem_cells_debond_and_slip(element, a):
    mesh, system, right = two_cells(a=a, element=element)
    params = fhem_params(system, 1.0, 0.25)
    law = bond_params(1, kn=1e4, kt=1e4, tensile=1e-3, cohesion=2e-3, tan_phi=0.5, shear_breaks=False)
    r = run_fhem(system, params, law, pull_and_shear(mesh, right, 20, pull=4e-3 * a))
    pull = np.asarray(r.reaction[:, right, 0].sum(axis=1))
    k = int(np.argmax(pull))
    assert pull[k] <= 1e-3 * mesh.a < pull[k] * (k + 1) / k  # breaks at p+ a, within one increment
    assert np.abs(pull[k + 1:]).max() < 1e-8
    # compress by 1e-4, then slide: the interface slips at (c + |p_n| tan(phi)) a
    presc = np.array(pull_and_shear(mesh, right, 30, shear=1e-2 * a).prescribed)
    presc[:, right, 0] = -1e-4 * a
    r = run_fhem(system, params, law, LoadPath(jnp.zeros_like(jnp.asarray(presc)), jnp.asarray(presc)))
    normal, q = np.asarray(r.force[-1, 0, 0]), np.abs(np.asarray(r.force[:, 0, 1]))
    assert normal < 0 and q.max() == pytest.approx(2e-3 - normal * 0.5, rel=1e-5)  # c + |p_n| tan(phi)


def test_fhem_gradient_through_the_path():
    mesh, system, right = two_cells()
    path = pull_and_shear(mesh, right, 12, pull=1e-3, shear=8e-3)  # below debond, into slip

    def loss(logx):
        E, kn, tensile, c = jnp.exp(logx)
        params = fhem_params(system, E, 0.25)
        law = bond_params(1, kn=kn, kt=kn, tensile=tensile, cohesion=c, tan_phi=0.5, width=0.05, shear_breaks=False)
        r = run_fhem(system, params, law, path)
        return jnp.sum(r.reaction[:, right, :]) / 1e-3

    assert _log_gradient_check(loss, [1.0, 1e3, 1e-3, 2e-3]) < 1e-5


def _torn_apart(steps=10):
    """The chain with both end disks pulled outwards: equal bonds, both cut, the middle
    disk left floating on the residual stiffness."""
    system, _ = chain()
    presc = np.zeros((steps, 3, 3))
    presc[:, 0, 0], presc[:, 2, 0] = np.linspace(0, -5e-3, steps), np.linspace(0, 5e-3, steps)
    return system, LoadPath(jnp.zeros_like(jnp.asarray(presc)), jnp.asarray(presc))


@pytest.mark.parametrize("kt", [1e-8, 1.0, 1e8])
@pytest.mark.parametrize("width", [0.0, 1e-3, 1e-1])
def test_extreme_stiffness_ratios_widths_and_every_bond_broken(kt, width):  # the stability matrix
    system, path = _torn_apart()
    solver = "secant" if width == 0.0 else "newton"
    r = run_spfc(system, _chain_law(width, kt=kt, tensile=1e-3), path, solver=solver)
    assert np.asarray(r.converged).all() and np.all(np.asarray(r.intact[-1]) < 1e-6)
    assert np.all(np.isfinite(np.asarray(r.U))) and np.abs(np.asarray(r.reaction[-1])).max() < 1e-8
    if width == 1e-3 and kt == 1e8:
        def last(kn):
            return jnp.sum(run_spfc(system, _chain_law(width, kn=kn, kt=kt, tensile=1e-3), path).reaction[-1])

        assert np.isfinite(float(jax.grad(last)(1.0)))  # no NaN in the gradient of a torn assembly


def test_eigenforces_act_on_the_strength():
    system, path = chain(steps=21, stretch=4e-3)
    prestress = jnp.array([[-0.5e-3, 0.0], [-0.5e-3, 0.0]])  # both springs pre-compressed by 0.5e-3
    r = run_spfc(system, _chain_law(), path, eigen=prestress)
    pull = np.asarray(r.reaction[:, 2, 0])
    # N = k Delta + lambda: the pull force is shifted by lambda and the weak bond now breaks at
    # a stretch of 2 (N+ - lambda) = 3e-3 instead of 2e-3
    assert pull[5] == pytest.approx(0.5 * 1e-3 - 0.5e-3, abs=1e-12)
    assert pull.max() == pytest.approx(1e-3, rel=1e-12) and int(np.argmax(pull)) == 15


def test_float32_incremental_runs_are_refused_by_name():
    import jaxdem as jd

    system, path = chain()
    single = jd.spfc_system(jd.detect_contacts(jd.Packing(np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]]), np.ones(3))),
                            fixed=np.asarray(~system.free).reshape(3, 3), dtype=jnp.float32)
    with pytest.raises(ValueError, match="float64"):
        run_spfc(single, _chain_law(), path)


def test_dynamic_relaxation_reaches_the_equilibrium_newton_finds():
    # one Newton and ten secant iterations do not converge as the smoothed weak bond softens:
    # dynamic relaxation (relax=) then carries each increment to equilibrium
    system, path = chain(steps=21, stretch=4e-3)
    law = _chain_law(1e-1)
    newton = run_spfc(system, law, path)
    relaxed = run_spfc(system, law, path, max_iter=1, relax=20_000)
    assert np.asarray(newton.converged).all()
    assert np.asarray(relaxed.converged).all() and np.asarray(relaxed.residual).max() <= 1e-10
    assert np.asarray(relaxed.iterations).max() > 1 + 10 + 1  # past Newton, secant, Newton: relaxation steps
    scale = np.abs(np.asarray(newton.U)).max()
    error = np.abs(np.asarray(relaxed.U) - np.asarray(newton.U)).max(axis=(1, 2)) / scale
    elastic = np.asarray(newton.intact[:, 0]) > 0.99
    # measured: 2.4e-13 before the softening; 5.8e-4 after it, the damage of the relaxation's
    # dynamic overshoot (cut springs stay cut): the weak bond at 0.9413 intact, not 0.9453
    assert error[elastic].max() < 1e-12 and error.max() < 1e-3
    # the same end, the weak bond cut; the overshoot of its cut damages the strong bond too:
    # measured 0.970 intact against Newton's 0.987
    np.testing.assert_allclose(np.asarray(relaxed.intact[-1]), np.asarray(newton.intact[-1]), atol=0.02)
    # where Newton converges the relaxation is never entered: the same run to the bit
    np.testing.assert_array_equal(np.asarray(run_spfc(system, law, path, relax=20_000).U), np.asarray(newton.U))
    # the hard law's secant iteration, under-relaxed and given ten iterations, fails where the
    # bond breaks (measured); relaxed, the run is the converged secant run's (measured: 1.6e-11)
    hard = _chain_law(0.0)
    secant = run_spfc(system, hard, path, solver="secant")
    relaxed = run_spfc(system, hard, path, solver="secant", max_iter=1, omega=0.5, relax=20_000)
    assert np.asarray(relaxed.converged).all() and np.asarray(relaxed.iterations).max() > 10
    assert np.abs(np.asarray(relaxed.U) - np.asarray(secant.U)).max() < 1e-9 * np.abs(np.asarray(secant.U)).max()
