"""The main job's material: shipped specimens, one packing procedure for every specimen,
rebuilds compared by statistics, ensembles of platen tests and their gradients."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import central_difference

import jaxdem as jd
from calibration.jobs.main_job import GRANITE, SMALL
from calibration.fitting.labdata import load_lab
from calibration.lab.material import LAB, PACKINGS, Material, specimen, specimen_file, specimen_statistics
from calibration.lab.scaled_model import Tunnel, tunnel_twin
from calibration.lab.strength import StrengthEnsemble
from calibration.lab.virtual_lab import PlatenEnsemble, brazilian_test, platen_system, uniaxial_test
from jaxdem.solve.brittle_peak import GO_ON, StateRule
from jaxdem.stochastic.statistics import mean_and_spread

FULL = Material()
TUNNEL = Tunnel(width=0.3, radius=0.05, squeeze=1e-4, steps=4)


@pytest.mark.parametrize("material", [GRANITE, SMALL], ids=["granite", "small"])
def test_every_specimen_of_the_main_job_is_shipped(material):
    """The main job never depends on a rebuild of a random packing: every cell, rectangle,
    disc and twin of both materials loads from calibration/examples/granite/packings."""
    for seed in material.seeds:
        for kind, n in (("cell", material.cell), ("rectangle", material.specimen), ("disc", material.disc)):
            assert specimen(kind, n, seed, material.bond_gap, material.fraction)[1] == "shipped", (kind, n, seed)
    for seed in material.twin_seeds:
        for radius in material.twins:
            assert tunnel_twin(TUNNEL, radius, seed, material.bond_gap, material.fraction)[1] == "shipped"


def _zero_modes(packing, bond_gap):
    return jd.geometry.zero_energy_modes(packing, bond_gap).shape[1]


@pytest.mark.parametrize("name", ["rectangle-n1000-gap0.15-phi0.82-seed0.npz", "disc-n1000-gap0.15-phi0.82-seed2.npz",
                                  "rectangle-n60-gap0.15-phi0.82-seed5.npz", "tunnel-n912-gap0.15-phi0.82-seed2.npz"])
def test_shipped_specimens_have_no_mechanism(name):
    """Only the 3 rigid-body modes of the free assembly have zero energy (chains of two-bond
    disks, which make the stiffness singular whatever the supports, were pruned:
    ``remove_mechanisms``; the last three of these had one before), and pruning again
    changes nothing."""
    cut = jd.geometry.load_specimen(PACKINGS / name)
    assert _zero_modes(cut.packing, FULL.bond_gap) == 3
    assert jd.geometry.remove_mechanisms(cut.packing, FULL.bond_gap).n == cut.packing.n


def test_a_chain_of_two_bond_disks_is_pruned():
    """A lattice block with a three-disk bridge over its top row (each bridge disk on two
    bonds: 9 DOF, 8 constraints) loses the bridge and keeps the block."""
    block = jd.triangular_packing(8, 4)
    x, r = block.x, block.r
    row = np.flatnonzero(np.isclose(x[:, 1], x[:, 1].max()))
    top = x[row[np.argmin(x[row, 0])]]  # the top row's first disk; the row goes on at +2, +4
    c, s = np.cos(np.radians(20.0)), np.sin(np.radians(20.0))
    bridge = top + np.array([[0.0, 2.0], [2 * c, 2.0 + 2 * s], [4 * c, 2.0]])  # on disk 0, then on disk 2 (gap 0.014)
    packing = jd.geometry.Packing(np.vstack([x, bridge]), np.concatenate([r, np.ones(3)]))
    counts = jd.detect_contacts(packing, contact_tol=0.05).coordination()
    assert (counts[-3:] == 2).all()  # every bridge disk on two bonds: remove_floating keeps them
    assert _zero_modes(packing, 0.05) == 4
    kept = jd.geometry.remove_mechanisms(packing, 0.05)
    assert kept.n == block.n and _zero_modes(kept, 0.05) == 3


def test_a_specimen_saves_and_loads_bit_for_bit(tmp_path):
    cut = jd.geometry.load_specimen(PACKINGS / specimen_file("disc", 60, 0, 0.15, 0.82))
    cut.scaled(5e-3).save(tmp_path / "d.npz")
    again = jd.geometry.load_specimen(tmp_path / "d.npz")
    np.testing.assert_array_equal(again.packing.x, cut.packing.x * 5e-3)
    assert again.box == tuple(5e-3 * b for b in cut.box) and again.radius == 5e-3 * cut.radius
    assert again.recipe == cut.recipe and again.kind == "disc"
    with pytest.raises(jd.errors.InvalidGeometryError, match="not a saved specimen"):
        (tmp_path / "bad.npz").write_bytes(b"no")
        jd.geometry.load_specimen(tmp_path / "bad.npz")


def test_a_different_recipe_is_not_taken_from_the_shipped_files():
    """A shipped file is used only for the recipe it was made with: a disc with other flats
    than the shipped one of the same size and seed is built."""
    made, origin = specimen("disc", 60, 0, 0.15, 0.82, flat=0.5)
    assert origin == "built" and made.recipe["flat"] == 0.5


def _statistics(kind, n, seeds, material=FULL, **shape):
    cuts = [specimen(kind, n, seed, material.bond_gap, material.fraction, **shape)[0] for seed in seeds]
    return [specimen_statistics(material, {"s": c})["s"] for c in cuts]


def test_a_rebuilt_specimen_has_the_shipped_statistics():
    """A rebuild on this CPU (another sample on another CPU) against the 8 shipped packings
    of the same recipe: disks, fraction and coordination within 4 standard deviations (or
    1 disk), radii uniform in 1 +- 0.3 (measured: within 2.2 std here)."""
    shipped = _statistics("rectangle", 120, FULL.seeds)
    rebuilt = jd.geometry.rectangle_specimen(120, FULL.bond_gap, seed=11, fraction=FULL.fraction)
    again = specimen_statistics(FULL, {"s": rebuilt})["s"]
    for key in ("disks", "fraction", "coordination", "interior_coordination"):
        mean, std, _ = mean_and_spread([s[key] for s in shipped])
        assert abs(again[key] - mean) <= 4.0 * std + (1.0 if key == "disks" else 0.0), key
    assert again["r_max"] / again["r_min"] <= 1.3 / 0.7 + 1e-9  # uniform radii 1 +- 0.3
    assert again["r_cv"] == pytest.approx(0.3 / np.sqrt(3.0), abs=0.03)
    assert again["overlap"] <= 1e-9


def test_one_material_one_procedure():
    """Every specimen is cut from a periodic packing of one procedure, so their interiors
    are one material: the interior coordination of cells, rectangles, discs and twins
    agrees within 0.1 (measured over 8 packings: 4.487 cells, 4.469 rectangles, 4.481 discs
    of 500 disks, 4.472-4.475 twins) and the interior fraction within 0.02 (a wall-relaxed
    UCS specimen had mean coordination 3.87 against the cell's 4.5)."""
    cells = _statistics("cell", FULL.cell, FULL.seeds[:4])
    rectangles = _statistics("rectangle", 500, FULL.seeds[:4])
    discs = _statistics("disc", 500, FULL.seeds[:4])
    twins = [specimen_statistics(FULL, {"t": tunnel_twin(TUNNEL, 3.5e-3, seed, FULL.bond_gap)[0]})["t"]
             for seed in FULL.seeds[:2]]
    z = {name: np.mean([s["interior_coordination"] for s in group])
         for name, group in (("cell", cells), ("rectangle", rectangles), ("disc", discs), ("twin", twins))}
    assert max(z.values()) - min(z.values()) <= 0.1, z
    phi_cell = np.mean([s["fraction"] for s in cells])
    for group in (rectangles, twins):
        assert np.mean([s["interior_fraction"] for s in group]) == pytest.approx(phi_cell, abs=0.02)


def test_platens_grip_the_disks_at_the_cut_lines():
    """The faces of a cut rectangle are the disks that end within one mean radius of its cut
    lines, about two per mean diameter of face width (as many as a wall-relaxed face)."""
    cut = specimen("rectangle", 250, 0, FULL.bond_gap, FULL.fraction)[0]
    bottom, top, _, _ = cut.faces()
    y, r = cut.packing.x[:, 1], cut.packing.r
    np.testing.assert_array_equal(bottom, np.flatnonzero(y - r < cut.box[1] + r.mean()))
    for face in (bottom, top):
        assert 0.6 <= face.size / (cut.width / (2.0 * r.mean())) <= 1.6
    system, faces, height, _ = platen_system(cut, FULL.bond_gap)
    assert height == cut.height and not np.asarray(system.free).reshape(-1, 3)[faces[1]].any()


@pytest.fixture(scope="module")
def ensemble():
    material = FULL
    specimens, _ = material.strength_specimens("rectangle", 60, seeds=(0, 1))
    args = (8.7e10, 3.0e10, 3e5, 2e6, material.tan_phi)
    return PlatenEnsemble(specimens, uniaxial_test, material.bond_gap).locate(*args), args


@pytest.mark.slow
def test_an_ensemble_goes_on_past_unsettled_events_under_the_rule_it_is_given():
    """With a closing gap the strength search goes on under the ensemble's state rule (the
    engine's by default); without one it stops at the first unsettled event."""
    rectangles, _ = SMALL.strength_specimens("rectangle", seeds=(0,))
    closing = SMALL.closing_gap * SMALL.mean_radius
    rule = StateRule(bulk=10, iterations=10)
    assert StrengthEnsemble(rectangles, "uniaxial", SMALL.bond_reach, 64, closing_gap=closing,
                            rule=rule).stacked.go_on == rule
    assert StrengthEnsemble(rectangles, "uniaxial", SMALL.bond_reach, 64, closing_gap=closing).stacked.go_on == GO_ON
    assert StrengthEnsemble(rectangles, "uniaxial", SMALL.bond_reach, 64).stacked.go_on is None


@pytest.mark.slow
def test_an_ensemble_runs_its_members_in_one_program(ensemble):
    """The lax.map over the padded members gives each member's own run to round-off
    (measured 1e-15)."""
    platens, args = ensemble
    together = np.asarray(platens.strengths(*args))
    alone = np.array([float(t.strength(t(*args))) for t in platens.tests])
    np.testing.assert_allclose(together, alone, rtol=1e-12)


@pytest.mark.slow
def test_the_gradient_of_the_ensemble_mean_matches_central_differences(ensemble):
    """d(mean UCS)/d(k_n) and d/dN+ by the adjoint against central differences (h = 1e-5
    relative; measured agreement 1e-7)."""
    platens, (kn, kt, tensile, cohesion, tan_phi) = ensemble

    def mean_ucs(kn_, tensile_):
        return jnp.mean(platens.strengths(kn_, kt, tensile_, cohesion, tan_phi))

    value = jax.jit(mean_ucs)
    grad = jax.jit(jax.grad(mean_ucs, argnums=(0, 1)))(kn, tensile)
    fd_kn = float(central_difference(lambda v: value(v, tensile), kn, 1e-5))
    fd_t = float(central_difference(lambda v: value(kn, v), tensile, 1e-5))
    assert float(grad[0]) == pytest.approx(fd_kn, rel=1e-5)
    assert float(grad[1]) == pytest.approx(fd_t, rel=1e-5)


@pytest.mark.slow
def test_a_brazilian_ensemble_reads_the_bts_of_each_disc():
    specimens, _ = FULL.strength_specimens("disc", 60, seeds=(0, 1))
    args = (8.7e10, 3.0e10, 3e5, 2e6, FULL.tan_phi)
    platens = PlatenEnsemble(specimens, brazilian_test, FULL.bond_gap).locate(*args)
    test = platens.tests[1]
    assert test.diameter == pytest.approx(2.0 * specimens[1].radius, rel=1e-15)
    assert float(platens.strengths(*args)[1]) == pytest.approx(float(test.strength(test(*args))), rel=1e-12)


@pytest.mark.slow
def test_the_rve_study_runs_and_resumes(tmp_path):
    """``python -m calibration rve --small`` on one size per property: E, nu, UCS and BTS
    over two packings, the strengths those of the exact brittle search of the specimens;
    a second run reads its store only."""
    from calibration.studies.rve import run_rve

    material = Material(seeds=(0, 1))
    study = run_rve(tmp_path, material, cell_sizes=(100,), strength_sizes=(60,), progress=False)
    assert {r["property"] for r in study["rows"]} == {"E", "nu", "UCS", "BTS"}
    for row in study["rows"]:
        assert np.all(np.isfinite(row["values"])) and len(row["values"]) == 2 and row["cv"] >= 0
    v = study["values"]
    ucs = StrengthEnsemble(material.strength_specimens("rectangle", 60)[0], "uniaxial", material.bond_gap)
    expected = np.asarray(ucs(v["kn"], v["kt"], v["tensile"], v["cohesion"], material.tan_phi))
    row = next(r for r in study["rows"] if r["property"] == "UCS")
    np.testing.assert_allclose(row["values"], expected, rtol=1e-12)
    again = run_rve(tmp_path, material, cell_sizes=(100,), strength_sizes=(60,), progress=False)
    assert again["rows"] == study["rows"]
    assert (tmp_path / "rve.md").read_text().startswith("# Representative sizes")


def test_bonds_scaled_with_the_disks_keep_a_specimens_strengths():
    """A specimen of the same disks at half the mean radius, its bond strengths halved
    (Material.bonds_at), is a scaled copy: the same UCS and direct tensile strength, the
    same break sequence (2D springs are scale-free, a bond's stress scale is N+ / 2 r t)."""
    law = (5e10, 1e10, 8e4, 1e6, 0.5)
    readings = []
    for radius in (5e-3, 2.5e-3):
        material = Material(mean_radius=radius)
        rectangles, _ = material.strength_specimens("rectangle", 40, seeds=(0, 1))
        tensile, cohesion = Material().bonds_at(radius, *law[2:4])
        readings.append([np.asarray(StrengthEnsemble(rectangles, kind, 1.0, 400, closing_gap=0.05 * radius)(
            law[0], law[1], tensile, cohesion, law[4])) for kind in ("uniaxial", "tension")])
    np.testing.assert_allclose(readings[1], readings[0], rtol=1e-9)
    assert Material().bonds_at(5e-3, 1.0, 2.0) == (1.0, 2.0)


def test_the_scaled_model_is_read_from_its_lab_record():
    """Tunnel.of_record takes the block, the opening, the slice and the squeeze path from
    the shipped gauge test."""
    gauges = next(t for t in load_lab(LAB) if t.type == "gauges")
    tunnel = Tunnel.of_record(gauges)
    assert tunnel == Tunnel(width=0.3, radius=0.05, squeeze=1e-4, steps=4, thickness=1.0)
    np.testing.assert_allclose(tunnel.platen_path(), gauges.curve["squeeze"], rtol=1e-12)
