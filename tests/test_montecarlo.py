"""Monte Carlo strength studies: random fields, the driver (chunks, store, sharding) and the
exact strength statistics it must reproduce."""

import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import shipped_packing
from strength_cases import bundle, chain

import jaxdem as jd
from calibration.lab.strength import brazilian_specimen, tension_strip
from calibration.studies.strength_mc import strength_realisation
from jaxdem.errors import InvalidParameterError
from jaxdem.geometry.lattice import lattice_disc
from jaxdem.solve.sequential import sequentially_linear
from jaxdem.stochastic.driver import StudyStoreError, realisation_keys, run_study, study_mean
from jaxdem.stochastic.fields import CorrelatedNormal, LogNormal, Weibull, sample
from jaxdem.stochastic.statistics import daniels_bundle, size_effect_fit, summary, weakest_link, weibull_fit

ROOT = Path(__file__).resolve().parents[1]


def test_weibull_and_lognormal_fields_have_their_moments():
    """200 000 draws: mean and CoV within 4 standard errors of the exact values."""
    key = jax.random.key(3)
    for dist in (Weibull(5.0, 2.0), Weibull(1.5, 1.0), LogNormal(3.0, 0.4)):
        s = np.asarray(sample(key, dist, 200_000))
        st = summary(s)
        assert abs(st["mean"] - float(dist.mean())) < 4 * st["se_mean"]
        assert abs(st["cov"] - float(dist.cov())) < 4 * st["se_cov"]
    assert np.all(np.asarray(sample(key, Weibull(np.inf, 2.5), 100)) == 2.5)  # the deterministic limit


def test_weibull_tail_is_exact_far_out():
    """``-log Phi(-z)`` keeps the lower tail: P(s < q) for z = -8 (a 6e-16 quantile)."""
    z = jnp.array([-8.0, 0.0, 8.0])
    s = Weibull(4.0, 1.0).from_normal(z)
    p = -np.expm1(-np.asarray(s) ** 4.0)
    from scipy.stats import norm
    np.testing.assert_allclose(p, norm.cdf(np.asarray(z)), rtol=1e-10)


def test_correlated_field_has_the_exponential_correlation():
    """Empirical correlation of 4 000 field samples at pairs of points vs exp(-d / l)."""
    points = np.stack([np.linspace(0.0, 6.0, 25), np.zeros(25)], axis=1)
    field = CorrelatedNormal(points, length=2.0)
    z = np.asarray(jax.vmap(field.sample)(jax.random.split(jax.random.key(0), 4000)))
    rho = np.corrcoef(z.T)
    d = np.abs(points[:, None, 0] - points[None, :, 0])
    assert np.max(np.abs(rho - np.exp(-d / 2.0))) < 4.0 / np.sqrt(4000) * 1.5
    s = Weibull(6.0, 1.0).from_normal(z)  # the marginals stay Weibull (Gaussian copula)
    assert abs(s.mean() - float(Weibull(6.0, 1.0).mean())) < 0.01


def test_bad_strengths_and_stiffnesses_of_a_sequential_run_are_named():
    """A NaN or negative strength or stiffness handed to the SLA is a named error, not a
    NaN strength."""
    spec = tension_strip(4, 4, steps=2)
    for bad in (dict(tensile=np.nan), dict(cohesion=-1.0), dict(kn=0.0)):
        args = dict(kn=1.0, kt=0.25, tensile=1.0, cohesion=2.0, tan_phi=0.5) | bad
        with pytest.raises(InvalidParameterError, match=next(iter(bad))):
            spec.run(**args)


def test_bad_distributions_are_named():
    with pytest.raises(InvalidParameterError, match="modulus"):
        Weibull(-1.0, 1.0)
    with pytest.raises(InvalidParameterError, match="scale"):
        Weibull(5.0, float("nan"))
    with pytest.raises(InvalidParameterError, match="sigma"):
        LogNormal(1.0, -0.1)
    with pytest.raises(InvalidParameterError, match="correlation length"):
        CorrelatedNormal(np.zeros((3, 2)), 0.0)


@pytest.mark.slow
def test_weakest_link_chain_through_the_driver():
    """SPFC chains of 4, 16, 64 bonds, Weibull(5, 1) strengths, 400 realisations each: the
    mean follows s0 N^(-1/m) Gamma(1 + 1/m) and the CoV is the same at every N (within 3
    standard errors; measured within 0.6)."""
    m = 5.0
    for n in (4, 16, 64):
        realise = chain(n)
        result = run_study(lambda k: {"s": realise(k, Weibull(m, 1.0))}, 400, chunk=100, progress=False)
        st, exact = summary(result.values["s"]), weakest_link(n, m, 1.0)
        assert abs(st["mean"] - exact["mean"]) < 3 * st["se_mean"]
        assert abs(st["cov"] - exact["cov"]) < 3 * st["se_cov"]


def test_gradients_of_the_mean_chain_strength_in_the_distribution_parameters():
    """Pathwise d mean / d (m, s0) of a 16-bond chain at 2 000 common keys: equal to central
    differences at the same keys (1e-7) and to the closed form within Monte Carlo error."""
    realise = chain(16)
    keys = realisation_keys(0, 2000)
    mean = jax.jit(lambda th: study_mean(lambda t, k: realise(k, Weibull(t[0], t[1])), th, keys, chunk=500))
    theta = jnp.array([5.0, 2.0])
    grad = np.asarray(jax.grad(mean)(theta))
    h = 1e-4
    fd = [(mean(theta.at[i].add(h)) - mean(theta.at[i].add(-h))) / (2 * h) for i in range(2)]
    np.testing.assert_allclose(grad, np.asarray(fd), rtol=1e-7)
    exact = weakest_link(16, 5.0, 2.0)
    assert abs(grad[1] - exact["dmean_dscale"]) < 0.03 * exact["dmean_dscale"]
    assert abs(grad[0] - exact["dmean_dmodulus"]) < 0.1 * abs(exact["dmean_dmodulus"])


def test_fibre_bundle_sla_equals_the_order_statistics():
    """A 64-fibre SPFC bundle between rigid platens, SLA over 30 breaks: its peak equals
    max_k s_(k) (n - k + 1) / n per realisation to 1e-6 (the open bonds' residual
    stiffness, 1e-6, is the only difference)."""
    realise, exact = bundle(64, 30)
    out = run_study(lambda k: {"sla": realise(k, Weibull(5.0, 1.0)), "exact": exact(k, Weibull(5.0, 1.0))},
                    64, chunk=32, progress=False).values
    np.testing.assert_allclose(out["sla"], out["exact"], rtol=2e-6)


def test_daniels_bundle_statistics_through_the_driver():
    """Equal load sharing, Weibull(5, 1), 400 realisations at n = 100, 1 000, 10 000 fibres:
    the mean tends to s0 (m e)^(-1/m) with the n^(-2/3) correction of Smith (1982), whose
    coefficient 0.996 b it matches within 3 standard errors, and the std falls as
    n^(-1/2) to Daniels' value (measured: 2-5 % below it at these n)."""
    m, rows = 5.0, []
    for n in (100, 1000, 10_000):
        _, exact = bundle(n, 1)
        rows.append(summary(run_study(lambda k: {"s": exact(k, Weibull(m, 1.0))}, 400, chunk=100,
                                      progress=False).values["s"]))
    limit = daniels_bundle(1, m, 1.0)["mean"]
    theta = m ** (-1 / m)
    f = m * theta ** (m - 1) * np.exp(-1 / m)
    df = f * ((m - 1) / theta - m * theta ** (m - 1))
    b = (f**2 * theta**4 / (2 * f + theta * df)) ** (1 / 3)
    for n, st in zip((100, 1000, 10_000), rows):
        assert abs(st["mean"] - (limit + 0.996 * b * n ** (-2 / 3))) < 3 * st["se_mean"]
        assert abs(st["std"] / daniels_bundle(n, m, 1.0)["std"] - 1) < 0.1
    slope = np.log(rows[0]["std"] / rows[2]["std"]) / np.log(100)
    assert abs(slope - 0.5) < 0.05


@pytest.mark.slow
def test_tension_strip_strength_is_exact_without_scatter_and_falls_with_size_with_it():
    """Periodic lattice strips 6, 10, 16 disks wide. Equal strengths (m = inf): the
    strength is the closed form N+ (n_y + (k_t/k_n) t_y^2 / n_y) 4 r n_y / A of the
    inclined bonds at every size (1e-12). Weibull m = 8 (48 realisations): the first crack
    is the weakest link of the inclined bonds exactly, and the strength falls with the
    size (fitted exponent > 0 by 2 standard errors; measured 0.096 +- 0.031)."""
    ny, ty = np.sqrt(3) / 2, 0.5
    exact = (ny + 0.25 * ty**2 / ny) * 4 * ny / (2 * np.sqrt(3))
    rows = []
    for nx in (6, 10, 16):
        spec = tension_strip(nx, 2 * int(0.6 * nx), steps=24)
        for m in (np.inf, 8.0):
            realise, shared = strength_realisation(spec, 1.0, 0.25, Weibull(m, 1.0), 1e3, 0.5)
            v = run_study(realise, 4 if m == np.inf else 48, chunk=16, shared=shared, progress=False).values
            assert np.all(v["bracketed"])
            if m == np.inf:
                np.testing.assert_allclose(v["strength"], exact, rtol=1e-12)
                continue
            inclined = int(np.sum(np.asarray(spec.breakable))) * 2 // 3
            st = summary(v["first_crack"])
            expected = weakest_link(inclined, m, exact)["mean"]
            assert abs(st["mean"] - expected) < 3 * st["se_mean"]
            rows.append(summary(v["strength"]))
    fit = size_effect_fit([6, 10, 16], [r["mean"] for r in rows], [r["se_mean"] for r in rows])
    assert fit.exponent > 2 * fit.exponent_se


@pytest.mark.slow
def test_same_seed_same_numbers_and_chunks_do_not_matter():
    """The same seed gives bit-identical numbers; another chunk size changes the
    vectorised code XLA runs, hence the last bit (measured: 2.4e-16 relative)."""
    spec = brazilian_specimen(lattice_disc(6), steps=8)
    realise, shared = strength_realisation(spec, 1.0, 0.25, Weibull(5.0, 1.0), Weibull(5.0, 2.0), 0.5)
    a, again, b, c = (run_study(realise, 10, seed=seed, chunk=chunk, shared=shared, progress=False).values
                      for seed, chunk in ((7, 4), (7, 4), (7, 10), (8, 10)))
    for k in a:
        np.testing.assert_array_equal(a[k], again[k])
        np.testing.assert_allclose(a[k], b[k], rtol=1e-14)
    assert not np.allclose(a["strength"], c["strength"])


def test_low_rank_breaks_equal_the_refactored_ones():
    """Brazilian lattice disc, 40 breaks with Weibull strengths: the Woodbury path (with
    and without the dense flexibility) and refactoring at every break give the same
    break sequence and loads to 1e-12, with equilibrium residuals below 1e-12."""
    spec = brazilian_specimen(lattice_disc(12), steps=40)
    t = sample(jax.random.key(1), Weibull(5.0, 1.0), spec.n_bonds)
    flex = spec.flexibility(1.0, 0.25)
    runs = [jax.jit(lambda t, f=f, u=u: sequentially_linear(
        spec.system, 1.0, 0.25, t, 2 * t, 0.5, lambda sol: -jnp.sum(spec.top * sol.reaction[:, 1]), 40,
        prescribed=spec.unit, breakable=spec.breakable, update=u, flexibility=f))(t)
        for u, f in (("refactor", None), ("low_rank", None), ("low_rank", flex))]
    for r in runs[1:]:
        np.testing.assert_array_equal(r.broken, runs[0].broken)
        np.testing.assert_allclose(r.load, runs[0].load, rtol=1e-12, atol=1e-12 * float(runs[0].peak))
        assert float(r.residual.max()) < 1e-12 and bool(r.settled.all())


def test_brazilian_first_crack_is_central_and_tensile():
    """Equal strengths: the first crack of a 15-across lattice disc opens in tension on the
    loaded diameter (crack spread of the bonds broken up to the peak < 0.1 of the radius)."""
    spec = brazilian_specimen(lattice_disc(15), steps=8)
    realise, shared = strength_realisation(spec, 1.0, 0.25, 1.0, 2.0, 0.5)
    v = run_study(realise, 1, shared=shared, progress=False).values
    x = np.asarray(spec.points)[:, 0]
    assert v["tensile_fraction"][0] == 1.0 and v["crack_spread"][0] < 0.1 and np.min(np.abs(x)) < 1.0
    np.testing.assert_allclose(v["peak_load"] * float(spec.stress_per_load), v["strength"], rtol=1e-15)


def test_gradient_of_the_mean_bts_matches_central_differences():
    """d mean(BTS) / d (m, s0) through 30 SLA breaks of a 12-across disc at 16 common keys
    (the break sequences do not change within the difference step): 1e-6."""
    spec = brazilian_specimen(lattice_disc(12), steps=30)
    flex = spec.flexibility(1.0, 0.25)
    keys = realisation_keys(0, 16)

    def one(theta, key):
        realise, shared = strength_realisation(spec, 1.0, 0.25, Weibull(theta[0], theta[1]), 2.0 * theta[1], 0.5,
                                               solver="low_rank")
        return realise(key, *shared, flex)["strength"]

    mean = jax.jit(lambda th: study_mean(one, th, keys, chunk=8))
    theta = jnp.array([6.0, 1.0])
    grad = np.asarray(jax.grad(mean)(theta))
    h = 1e-5
    fd = np.array([(mean(theta.at[i].add(h)) - mean(theta.at[i].add(-h))) / (2 * h) for i in range(2)])
    np.testing.assert_allclose(grad, fd, rtol=1e-6)
    np.testing.assert_allclose(grad[1], float(mean(theta)) / 1.0, rtol=1e-10)  # strength is homogeneous in s0


def test_weibull_fit_recovers_modulus_and_scale_with_honest_intervals():
    """200 samples of Weibull(6, 2), 300 repetitions: the 90 % intervals of m and s0 cover
    the truth 84-96 % of the time; the plot points of a sample lie on a line of slope m."""
    rng = np.random.default_rng(0)
    hits = np.zeros(2)
    for _ in range(300):
        fit = weibull_fit(2.0 * rng.weibull(6.0, 200))
        hits += [fit.modulus_interval[0] < 6 < fit.modulus_interval[1], fit.scale_interval[0] < 2 < fit.scale_interval[1]]
    assert np.all((0.84 < hits / 300) & (hits / 300 < 0.96))
    with pytest.raises(InvalidParameterError, match="positive"):
        weibull_fit([1.0, np.nan, 2.0])
    with pytest.raises(InvalidParameterError, match="infinite"):
        weibull_fit([1.0, 1.0, 1.0])


@pytest.mark.slow
def test_store_resumes_and_refuses_another_study(tmp_path):
    realise = chain(8)
    run = lambda **kw: run_study(lambda k: {"s": realise(k, Weibull(5.0, 1.0))}, 40, chunk=10,  # noqa: E731
                                 store=tmp_path, fingerprint="chain8 weibull(5,1)", progress=False, **kw)
    first = run()
    (tmp_path / "chunk_000002.npz").unlink()
    again = run()
    assert again.computed == 10
    np.testing.assert_array_equal(first.values["s"], again.values["s"])
    with pytest.raises(StudyStoreError, match="fingerprint"):
        run_study(lambda k: {"s": realise(k, Weibull(5.0, 1.0))}, 40, chunk=10, store=tmp_path,
                  fingerprint="something else", progress=False)


@pytest.mark.slow
def test_parts_sharing_a_store_compute_disjoint_chunks(tmp_path):
    """Two parts (as two processes or hosts would run them) split the chunks of one study
    through its store; the first returns its own chunks and names the missing ones, the
    second finds everything, and a last call loads the complete study without compiling,
    equal to an unsplit run."""
    realise = chain(8)
    run = lambda **kw: run_study(lambda k: {"s": realise(k, Weibull(5.0, 1.0))}, 40, chunk=10,  # noqa: E731
                                 progress=False, **kw)
    first = run(store=tmp_path, part=(0, 2))
    assert first.computed == 20 and first.missing == [1, 3] and list(first.realisations[:10]) == list(range(10))
    second = run(store=tmp_path, part=(1, 2))
    assert second.computed == 20 and second.missing == []
    whole, plain = run(store=tmp_path), run()
    assert whole.computed == 0 and whole.compile_s == 0.0
    np.testing.assert_array_equal(whole.values["s"], plain.values["s"])
    with pytest.raises(ValueError, match="store"):
        run(part=(0, 2))


KILLED = textwrap.dedent("""
    import sys, jax, jax.numpy as jnp
    import jaxdem
    from jaxdem.stochastic.driver import run_study
    def realise(key):  # about 0.3 s per chunk of 4
        x = jax.random.normal(key, (300, 300))
        return {"s": jax.lax.fori_loop(0, 60, lambda i, y: jnp.tanh(y @ x / 300.0), x).sum()}
    result = run_study(realise, 24, chunk=4, store=sys.argv[1], progress=False)
    print(result.computed, float(result.values["s"].sum()))
""")


@pytest.mark.slow
def test_a_killed_study_loses_at_most_one_chunk(tmp_path):
    """Kill -9 a study once two chunks are stored; the rerun computes only the rest and
    gives the numbers of an uninterrupted run."""
    script = tmp_path / "study.py"
    script.write_text(KILLED)
    store = tmp_path / "store"
    proc = subprocess.Popen([sys.executable, str(script), str(store)], cwd=ROOT, stdout=subprocess.PIPE)
    deadline = time.time() + 120
    while len(list(store.glob("chunk_*.npz"))) < 2 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.02)
    proc.kill()
    proc.wait()
    done = len(list(store.glob("chunk_*.npz")))
    assert 2 <= done < 6
    resumed = subprocess.run([sys.executable, str(script), str(store)], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.split()
    fresh = subprocess.run([sys.executable, str(script), str(tmp_path / "fresh")], cwd=ROOT, capture_output=True,
                           text=True, check=True).stdout.split()
    assert int(resumed[0]) == 24 - 4 * done and resumed[1] == fresh[1]
    assert json.loads((store / "study.json").read_text())["chunk"] == 4


SHARDED = textwrap.dedent("""
    import json, sys
    import jax, numpy as np
    sys.path.insert(0, "tests")
    from calibration.lab.strength import tension_strip
    from calibration.studies.strength_mc import strength_realisation
    from jaxdem.stochastic.driver import run_study
    from jaxdem.stochastic.fields import Weibull
    assert len(jax.devices()) == 4
    spec = tension_strip(6, 6, steps=12)
    out = {}
    for solver in ("dense", "low_rank"):
        realise, shared = strength_realisation(spec, 1.0, 0.25, Weibull(6.0, 1.0), Weibull(6.0, 2.0), 0.5, solver=solver)
        one = run_study(realise, 10, chunk=8, shared=shared, progress=False)
        many = run_study(realise, 10, chunk=8, shared=shared, devices="all", progress=False)
        out[solver] = [many.devices, many.chunk] + [float(np.max(np.abs(one.values[k].astype(float) - many.values[k])))
                                                        for k in one.values]
    print(json.dumps(out))
""")


@pytest.mark.slow
def test_sharded_study_equals_the_single_device_one(tmp_path):
    """Four forced host devices (XLA_FLAGS): the sharded study (10 realisations, chunks of 8
    split 2 per device, the last one padded) returns exactly the single-device numbers,
    with the dense flexibility copied to every device and with sparse back-substitutions."""
    script = tmp_path / "sharded.py"
    script.write_text(SHARDED)
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4")
    out = json.loads(subprocess.run([sys.executable, str(script)], cwd=ROOT, env=env, capture_output=True, text=True,
                                    check=True).stdout)
    for devices, chunk, *diffs in out.values():
        assert devices == 4 and chunk == 8 and max(diffs) == 0.0


@pytest.mark.slow
def test_random_packing_ensemble_runs_in_one_compiled_study():
    """Six random discs (80 disks, different disk and contact counts) padded with ghosts to
    one shape: every padded specimen has the same sparse pattern size, and realisation 3
    of the ensemble study equals the unpadded specimen of packing 3 under the same key
    (1e-12). A correlated field is factorised per realisation at its packing's points."""
    from calibration.lab.strength import specimen_ensemble
    from calibration.studies.strength_mc import ensemble_realisation

    packings = [shipped_packing(f"disc-n80-gap0.15-seed{s}") for s in range(6)]
    assert len({p.n for p in packings}) > 1
    ensemble = specimen_ensemble(packings, "brazilian", bond_gap=0.15, steps=24)
    assert ensemble.system.pattern.rows.shape[0] == 6
    dists = (Weibull(8.0, 1.0), Weibull(8.0, 2.0))
    realise, shared = ensemble_realisation(1.0, 0.25, *dists, 0.5)
    v = run_study(realise, 6, chunk=3, batched=(ensemble,), shared=shared, progress=False).values
    assert np.all(np.isfinite(v["strength"])) and np.all(v["bracketed"])
    alone, alone_shared = strength_realisation(brazilian_specimen(packings[3], bond_gap=0.15, steps=24), 1.0, 0.25,
                                               *dists, 0.5, solver="low_rank")
    one = jax.jit(alone)(realisation_keys(0, 6)[3], *alone_shared)
    np.testing.assert_allclose(v["strength"][3], float(one["strength"]), rtol=1e-12)
    realise, shared = ensemble_realisation(1.0, 0.25, *dists, 0.5, correlation_length=3.0)
    correlated = run_study(realise, 6, chunk=3, batched=(ensemble,), shared=shared, progress=False).values["strength"]
    assert np.all(np.isfinite(correlated)) and not np.allclose(correlated, v["strength"])


def test_a_packing_with_a_mechanism_is_named():
    """A disc with one disk hanging off its rim by a single bond (a mechanism: the disk
    turns about its neighbour): the ensemble names the packing instead of returning NaN.
    Built from the lattice, not a random packing: a seed gives other disks on another CPU."""
    from calibration.lab.strength import specimen_ensemble

    disc = jd.geometry.lattice_disc(8)
    rim = int(np.argmax(disc.x[:, 0]))
    hanging = jd.geometry.Packing(np.vstack([disc.x, disc.x[rim] + [2.0, 0.0]]), np.append(disc.r, 1.0))
    with pytest.raises(jd.errors.JaxdemError, match="packing 1"):
        specimen_ensemble([disc, hanging], "brazilian", bond_gap=1e-6, steps=4)


def test_ghost_padding_keeps_the_solution():
    """A disc between glued platens padded with ghost disks and slots: the real disks move
    as without padding (1e-12), and the pattern has dpb^2 (n_disks + 2 n_contacts)
    entries."""
    from calibration.lab.virtual_lab import platen_system

    packing = jd.geometry.lattice_disc(9)
    n_contacts = jd.detect_contacts(packing, contact_tol=0.15).n_contacts
    results = []
    for capacity in (None, (packing.n + 6, n_contacts + 9)):
        system, (_, top, _, _), _, _ = platen_system(packing, 0.15, capacity, length=1.0)
        unit = np.zeros((system.n_bodies, 3))
        unit[top, 1] = -1.0
        results.append(jd.solve.solve(system, jd.spfc_params(system, 1.0, 0.3, prescribed=unit)).displacement[: packing.n])
    assert system.pattern.rows.shape[0] == 9 * (packing.n + 6 + 2 * (n_contacts + 9))
    np.testing.assert_allclose(results[1], results[0], rtol=0, atol=1e-12 * float(np.abs(results[0]).max()))


@pytest.mark.slow
def test_study_command_writes_its_report(tmp_path):
    from calibration.__main__ import main

    assert main(["study", "--out", str(tmp_path), "--sizes", "4,6", "--n", "16", "--steps", "8", "--chunk", "16"]) == 0
    report = json.loads((tmp_path / "size_effect.json").read_text())
    assert [r["size"] for r in report["sizes"]] == [4, 6] and "exponent" in report["size_effect"]
    for name in ("size_effect.md", "histogram.png", "weibull.png", "size_effect.png"):
        assert (tmp_path / name).stat().st_size > 0
