"""Scenes of both models with contact laws and increments, run by ``jaxdem run``: the same
numbers as the Python API, chunks and resume, outputs, figures and ``jaxdem plot``."""

import jax.numpy as jnp
import meshio
import numpy as np
import pytest

import jaxdem as jd
from jaxdem.cli import main
from jaxdem.contact import ContactState
from jaxdem.errors import SceneError
from jaxdem.geometry.honeycomb import honeycomb_rectangle
from jaxdem.io.plotting import disk_stress, pareto_front
from jaxdem.models.fhem import fhem_params, fhem_system
from jaxdem.scene import load_scene
from jaxdem.solve.chunked import run_in_chunks
from jaxdem.solve.fhem_static import solve_fhem
from jaxdem.solve.incremental import LoadPath, run_fhem, run_spfc

SPFC_LAW = """
title = "bonded lattice pulled apart"
[packing]
lattice = {nx = 6, ny = 5, radius = 0.01}
[springs]
kn = 2.0e8
kt = 5.0e7
[[disks]]
near = "bottom"
ux = 0.0
uy = 0.0
phi = 0.0
[[disks]]
near = "top"
ux = 0.0
uy = 4.0e-5
phi = 0.0
[law]
tensile = 1.0e3
cohesion = 2.0e3
tan_phi = 0.5
width = 0.05
[increments]
steps = 10
stop_after_drop = 0.5
"""

FHEM_LAW = """
title = "FHEM block pulled apart"
model = "fhem"
[mesh]
rectangle = {nx = 4, ny = 3}
a = 0.01
[material]
E = 1.0e9
nu = 0.25
element = "vem"
tau = 0.25
[[faces]]
name = "left"
ux = 0.0
[[faces]]
name = "bottom"
uy = 0.0
[[faces]]
name = "right"
ux = 4.0e-5
[law]
tensile = 3.0e5
cohesion = 1.0e6
tan_phi = 0.5
width = 0.05
[increments]
steps = 8
"""

FHEM_PLATE = """
title = "FHEM plate with a hole, weight and top traction"
model = "fhem"
[mesh]
rectangle = {nx = 8, ny = 6}
a = 0.01
holes = [[0.069, 0.045, 0.02]]
[material]
E = 1.0e9
nu = 0.25
element = "vem"
[gravity]
density = 2500.0
[[faces]]
name = "bottom"
ux = 0.0
uy = 0.0
[[faces]]
name = "top"
traction = [0.0, 1.0e5]
"""


def _write(tmp_path, text, name="scene.toml"):
    (tmp_path / name).write_text(text)
    return tmp_path / name


def _results(folder):
    with np.load(folder / "results.npz") as data:
        return {k: data[k] for k in data.files}


@pytest.mark.slow
def test_spfc_law_scene_is_the_python_api_and_its_chunks_resume(tmp_path):
    """The scene's run equals run_spfc on the same system, law and proportional path; run
    in chunks of 3 it gives the same increments to 1e-12; a run stopped after its first
    chunk resumes from its checkpoint and computes only the rest."""
    scene = load_scene(_write(tmp_path, SPFC_LAW))
    packing = jd.triangular_packing(6, 5, 0.01)
    topo = jd.detect_contacts(packing, [])
    assert scene.topology.n_contacts == topo.n_contacts
    law = jd.contact.bond_params(topo.n_contacts, kn=2e8, kt=5e7, tensile=1e3, cohesion=2e3, tan_phi=0.5, width=0.05)
    steps = 10
    presc = np.asarray(scene.params.prescribed)
    path = LoadPath(jnp.zeros((steps,) + presc.shape), jnp.arange(1, steps + 1)[:, None, None] / steps * presc)
    ref = run_spfc(scene.system, law, path, solver="newton", stop_after_drop=0.5)
    whole = scene.run(scene.path())
    np.testing.assert_allclose(whole.U, ref.U, rtol=0, atol=1e-18)
    # elastic to increment 5, cracks in 6, then stop_after_drop leaves 7-10 unattempted
    np.testing.assert_array_equal(ref.converged, np.arange(10) < 6)
    assert (np.asarray(ref.intact)[4] < 0.5).sum() < (np.asarray(ref.intact)[5] < 0.5).sum()

    calls = []

    def counted(*args):
        calls.append(1)
        if len(calls) == 2 and stop:
            raise KeyboardInterrupt
        return scene.run(*args)

    fresh = ContactState.fresh(topo.n_contacts)
    stop = True
    with pytest.raises(KeyboardInterrupt):
        run_in_chunks(counted, scene.path(), 3, fresh, 0.5, tmp_path / "ck.npz", "a", progress=False)
    stop, calls[:] = False, []
    chunked, resumed = run_in_chunks(counted, scene.path(), 3, fresh, 0.5, tmp_path / "ck.npz", "a", progress=False)
    assert resumed == 3 and len(calls) == 1  # increments 4-6, then the drop stops the run
    calls[:] = []
    again, resumed = run_in_chunks(counted, scene.path(), 3, fresh, 0.5, tmp_path / "ck.npz", "a", progress=False)
    assert resumed == 6 and not calls  # a finished run is only loaded
    np.testing.assert_array_equal(again.U, chunked.U)
    np.testing.assert_array_equal(chunked.converged, ref.converged)
    # to 1e-12 up to the peak, across the chunk boundary; the cracking increment 6 (hundreds
    # of secant iterations through the snap-back) lands on a nearby equilibrium that depends
    # on the round-off of its start (measured: as many broken bonds, two of them elsewhere)
    np.testing.assert_allclose(chunked.U[:5], np.asarray(ref.U)[:5], rtol=0, atol=1e-12 * 4e-5)
    np.testing.assert_array_equal(chunked.intact[:5] < 0.5, np.asarray(ref.intact)[:5] < 0.5)
    assert (chunked.intact[5] < 0.5).sum() == (np.asarray(ref.intact)[5] < 0.5).sum()
    calls[:] = []
    other, resumed = run_in_chunks(counted, scene.path(), 3, fresh, 0.5, tmp_path / "ck.npz", "b", progress=False)
    assert resumed == 0 and len(calls) == 2  # a checkpoint of another run is not used


@pytest.mark.slow
def test_cli_run_of_an_incremental_spfc_scene_and_plot(tmp_path, capsys):
    """``jaxdem run`` writes the per-increment results, the curve, a ParaView series whose
    crack map is the run's, and the figures; ``jaxdem plot`` redraws one increment."""
    scene_file = _write(tmp_path, SPFC_LAW)
    out = tmp_path / "out"
    assert main(["run", str(scene_file), "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "peak load (increment)" in printed and "broken bonds at the end" in printed
    res = _results(out)
    steps = 10
    assert res["U"].shape[:1] == (steps,) and res["intact"].shape[0] == steps
    curve = np.genfromtxt(out / "curve.csv", delimiter=",", names=True)
    np.testing.assert_array_equal(curve["load"], res["curve_load"])
    # displacement control: the load is the reaction of the moving disks along their motion
    scene = load_scene(scene_file)
    top = ~np.asarray(scene.system.free).reshape(-1, 3)[:, 1] & (np.asarray(scene.params.prescribed)[:, 1] > 0)
    np.testing.assert_allclose(res["curve_load"], res["reaction"][:, top, 1].sum(axis=1), rtol=1e-12)
    assert res["curve_load"][0] > 0 and np.max(res["curve_load"]) > 2 * res["curve_load"][-1]  # peak, then the crack
    broken = (res["intact"] < 0.5).sum(axis=1)
    for k in (0, steps - 1):
        vtu = meshio.read(out / "series" / f"state_{k:04d}.vtu")
        assert int((vtu.cell_data["intact"][1] < 0.5).sum()) == broken[k]
    for name in ("force_chains", "cracks", "displacement", "stress", "load_displacement"):
        assert (out / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (out / "cracks.png").unlink()
    assert main(["plot", str(out), "--figures", "cracks", "--increment", "2"]) == 0
    assert (out / "cracks.png").exists() and not (out / "cracks.png").samefile(out / "stress.png")


@pytest.mark.slow
def test_fhem_law_scene_is_run_fhem_and_its_series_carries_damage(tmp_path):
    scene = load_scene(_write(tmp_path, FHEM_LAW))
    mesh = honeycomb_rectangle(4, 3, 0.01)
    face = {f: mesh.external[mesh.face == f] for f in ("left", "bottom", "right")}
    fixed = np.zeros((mesh.edge_cell.size, 2), bool)
    fixed[face["left"], 0] = fixed[face["bottom"], 1] = fixed[face["right"], 0] = True
    system = fhem_system(mesh, "vem", fixed=fixed)
    presc = np.zeros((system.n_nodes, 2))
    presc[face["right"], 0] = 4e-5
    np.testing.assert_array_equal(np.asarray(scene.system.free), np.asarray(system.free))
    params = fhem_params(system, 1e9, 0.25, tau=0.25)
    kn = 1e6 * 1e9 / 0.01  # alpha E / a
    law = jd.contact.bond_params(system.spring_dofs.shape[0], kn=kn, kt=kn, tensile=3e5, cohesion=1e6,
                                 tan_phi=0.5, width=0.05, shear_breaks=False)
    path = LoadPath(jnp.zeros((8, system.n_nodes, 2)), jnp.arange(1, 9)[:, None, None] / 8 * presc)
    ref = run_fhem(system, params, law, path, solver="newton")
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "scene.toml"), "--out", str(out), "--no-progress"]) == 0
    res = _results(out)
    np.testing.assert_allclose(res["U"], ref.U, rtol=0, atol=1e-18)
    assert (res["intact"][-1] < 0.5).any() and res["converged"].all()  # the block cracks, in equilibrium
    vtu = meshio.read(out / "series" / "state_0007.vtu")
    broken = (res["intact"][7] < 0.5).astype(float)  # one spring per interface here
    cells = mesh.edge_cell[mesh.interfaces]  # (ni, 2)
    expected = np.bincount(cells.ravel(), np.repeat(broken, 2), mesh.n_cells) / np.bincount(cells.ravel(),
                                                                                          minlength=mesh.n_cells)
    order = np.argsort([len(c) for c in mesh.cells], kind="stable")  # VTK blocks by corner count
    np.testing.assert_allclose(np.concatenate(vtu.cell_data["damage"]), expected[order], rtol=1e-15)
    assert 0 < expected.max()
    stress = np.concatenate(vtu.cell_data["stress"])
    cells = np.genfromtxt(out / "cells.csv", delimiter=",", names=True)
    assert np.allclose(np.sort(stress[:, 0]), np.sort(cells["sxx"]), rtol=1e-12)


@pytest.mark.slow
def test_a_fracture_energy_in_the_law_table_softens_the_interfaces(tmp_path):
    """``fracture_energy`` (here with a unit) reaches the FHEM interfaces as bond_params'
    own: the scene runs run_fhem with the softening law, whose cracks still carry tension
    where the brittle law's carry none."""
    soft = load_scene(_write(tmp_path, FHEM_LAW.replace("width = 0.05",
                                                        'width = 0.05\nfracture_energy = "0.02 kJ/m2"')))
    brittle = load_scene(_write(tmp_path, FHEM_LAW))
    kn = 1e6 * 1e9 / 0.01  # alpha E / a
    law = jd.contact.bond_params(soft.system.spring_dofs.shape[0], kn=kn, kt=kn, tensile=3e5, cohesion=1e6,
                                 tan_phi=0.5, width=0.05, shear_breaks=False, fracture_energy=20.0)
    ref = run_fhem(soft.system, soft.params, law, soft.path(), solver="newton")
    res = soft.run(soft.path())
    np.testing.assert_allclose(res.U, ref.U, rtol=0, atol=1e-18)
    # the cracked interfaces still carry tension on their softening branch, the brittle ones none
    cut = brittle.run(brittle.path())
    cracked = np.asarray(cut.intact)[-1] < 0.5
    assert cracked.any() and np.asarray(cut.force)[-1, cracked, 0].max() < 1e-3 * 3e5
    assert np.asarray(res.force)[-1, cracked, 0].min() > 0.5 * 3e5


def test_linear_fhem_scene_balances_its_loads(tmp_path):
    """A VEM plate with a hole under its weight and a top traction: the scene is solve_fhem
    of the same system, and the support reactions balance traction plus weight (the cells'
    area) to round-off. (BEM cells would not: their body-force resultant is 4 % too large,
    see docs/guide/fhem.md.)"""
    scene = load_scene(_write(tmp_path, FHEM_PLATE))
    sol = scene.solve()
    mesh = scene.mesh
    top = mesh.external[mesh.face == "top"]
    weight = 2500.0 * 9.81 * mesh.area
    R = np.asarray(sol.reaction).sum(axis=0)
    # measured 1.1e-9 relative: round-off of the penalty springs (alpha = 1e6)
    assert R[1] == pytest.approx(-(1e5 * mesh.edge_length[top].sum() - weight), rel=1e-8)
    ref = solve_fhem(scene.system, fhem_params(scene.system, 1e9, 0.25, load=scene.params.load,
                                                body_force=[0.0, -2500.0 * 9.81]))
    np.testing.assert_allclose(sol.displacement, ref.displacement, rtol=0, atol=1e-20)
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "scene.toml"), "--out", str(out), "--no-progress"]) == 0
    nodes = np.genfromtxt(out / "nodes.csv", delimiter=",", names=True)
    np.testing.assert_array_equal(nodes["uy"], np.asarray(sol.displacement)[:, 1])
    assert meshio.read(out / "state.vtu").cell_data["stress"]


@pytest.mark.slow
def test_relax_and_max_increment_keys_reach_the_incremental_run(tmp_path):
    scene = load_scene(_write(tmp_path, SPFC_LAW.replace("steps = 10", "steps = 10\nrelax = 500\nmax_increment = false")))
    assert scene.increments.options()["relax"] == 500 and scene.increments.options()["max_increment"] is None
    law = jd.contact.bond_params(scene.topology.n_contacts, kn=2e8, kt=5e7, tensile=1e3, cohesion=2e3, tan_phi=0.5,
                                 width=0.05)
    ref = run_spfc(scene.system, law, scene.path(), solver="newton", stop_after_drop=0.5, relax=500,
                   max_increment=None)
    np.testing.assert_allclose(scene.run(scene.path()).U, ref.U, rtol=0, atol=1e-18)
    defaults = load_scene(_write(tmp_path, SPFC_LAW)).increments.options()
    assert defaults["relax"] == 0 and defaults["max_increment"] == 0.1


@pytest.mark.parametrize("text, message", [
    (FHEM_LAW.replace('name = "right"', 'name = "rite"'), r"name must be one of the mesh's faces"),
    (FHEM_LAW.replace("nu = 0.25", "nu = 0.5"), r"\[material\]: Poisson ratio 0.5"),
    (FHEM_LAW.replace("rectangle = {nx = 4, ny = 3}", ""), "exactly one of 'rectangle' or 'outline'"),
    (FHEM_LAW.replace("[law]", "[lawz]"), r"unknown key\(s\) \['lawz'\]"),
    (FHEM_LAW.replace("width = 0.05", "width = 0.0\n[solver]\nmethod = 'direct'").replace(
        "steps = 8", "steps = 8\nsolver = 'newton'"), "needs a smoothed law"),
    (FHEM_PLATE + "[increments]\nsteps = 3\n", r"\[increments\] needs a \[law\]"),
    (SPFC_LAW.replace("tensile = 1.0e3", "tensile = -1.0"), "tensile must be non-negative"),
    (SPFC_LAW.replace("steps = 10", "steps = 0"), r"steps must be an integer >= 1"),
    (SPFC_LAW.replace("stop_after_drop = 0.5", "stop_after_drop = 1.5"), r"stop_after_drop must lie in"),
    (SPFC_LAW.replace("stop_after_drop = 0.5", "relax = -1"), r"relax must be an integer >= 0"),
    (SPFC_LAW.replace("stop_after_drop = 0.5", "max_increment = 0.0"), r"max_increment must be positive"),
    (SPFC_LAW.replace("stop_after_drop = 0.5", "max_increment = true"), r"max_increment"),
    ('model = "dem"\n' + SPFC_LAW, "model must be one of"),
    (FHEM_LAW.replace("width = 0.05", 'width = 0.05\nfracture_energy = "20 MPa"'), r"fracture_energy"),
    (FHEM_LAW.replace("width = 0.05", "width = 0.05\nfracture_energy = 1.0e-9"), "snap back by itself"),
    (FHEM_LAW.replace("width = 0.05", "width = 0.05\nfracture_energy = -1.0"), "must be positive"),
])
def test_bad_law_and_fhem_scenes_are_named(tmp_path, text, message):
    with pytest.raises(SceneError, match=message):
        load_scene(_write(tmp_path, text))


def test_disk_stress_sums_to_the_boundary_forces():
    """Love-Weber: in equilibrium, sum_i A_i sigma_i = sym sum over wall contacts and loads of
    x (x) f (measured to 1e-12 relative on a compressed, sheared lattice with rotations)."""
    packing = jd.triangular_packing(6, 5, 1.0)
    walls = [jd.platen(packing, "bottom"), jd.platen(packing, "top")]
    topo = jd.detect_contacts(packing, walls)
    system = jd.spfc_system(topo)
    presc = np.zeros((topo.n_bodies, 3))
    presc[-1, :2] = [2e-3, -1e-3]
    load = np.zeros((topo.n_bodies, 3))
    load[7, :2] = [0.3, -0.2]
    sol = jd.solve.solve(system, jd.spfc_params(system, 1.0, 0.4, load=load, prescribed=presc))
    sigma = disk_stress(topo, sol.contact_force)
    total = (np.pi * topo.radius[:, None] ** 2 * sigma).sum(axis=0)
    F = np.asarray(sol.contact_force)
    n = topo.normal
    f = F[:, :1] * n + F[:, 1:] * np.stack([-n[:, 1], n[:, 0]], axis=1)
    wall = topo.j >= topo.n_disks
    m = np.einsum("ca,cb->ab", topo.point[wall], f[wall]) + np.einsum("ia,ib->ab", packing.x, load[: packing.n, :2])
    m = 0.5 * (m + m.T)
    np.testing.assert_allclose(total, [m[0, 0], m[1, 1], m[0, 1]], rtol=0, atol=1e-12 * np.abs(m).max())


def test_pareto_front_and_the_help_texts(capsys):
    assert pareto_front([1.0, 2.0, 3.0, 0.5], [0.1, 0.2, 0.01, 0.5]).tolist() == [3, 0, 2]
    for command in ([], ["run"], ["plot"], ["report"]):
        with pytest.raises(SystemExit) as info:
            main(command + ["--help"])
        assert info.value.code == 0
    text = capsys.readouterr().out
    assert "model = \"fhem\"" in text and "--full" in text and "--increment" in text and "checkpoint" in text


@pytest.mark.slow
def test_shipped_example_scenes_load_and_the_fhem_plate_runs(tmp_path, capsys):
    from importlib import resources

    data = resources.files("jaxdem") / "data"
    tension = load_scene(data / "bonded_tension.toml")
    assert tension.incremental and tension.increments.chunk == 8 and tension.increments.solver == "newton"
    assert main(["run", str(data / "fhem_plate.toml"), "--out", str(tmp_path), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    residual = float(printed.split("equilibrium residual")[1].split()[0])
    assert residual < 1e-12 and (tmp_path / "stress.png").exists()


def test_values_with_units_are_converted_and_wrong_units_are_named(tmp_path):
    """``E = "1 GPa"``, ``a = "10 mm"``, ``ux = "40 um"``, strengths in kPa give the same
    scene as SI numbers; a unit of the wrong kind or an unknown one is a SceneError."""
    si = load_scene(_write(tmp_path, FHEM_LAW, "si.toml"))
    text = (FHEM_LAW.replace("a = 0.01", 'a = "10 mm"').replace("E = 1.0e9", 'E = "1 GPa"')
            .replace("ux = 4.0e-5", 'ux = "40 um"').replace("tensile = 3.0e5", 'tensile = "300 kPa"'))
    units = load_scene(_write(tmp_path, text, "units.toml"))
    np.testing.assert_allclose(units.params.prescribed, si.params.prescribed, rtol=1e-15)
    assert float(units.params.E) == 1e9 and units.mesh.a == 0.01
    np.testing.assert_allclose(units.law.tensile, si.law.tensile, rtol=1e-15)
    for bad, message in (('E = "10 mm"', r"\[material\]\.E needs a stress unit \(Pa, kPa, MPa, GPa\), got 'mm'"),
                         ('E = "1 Gpa"', "needs a stress unit"), ('E = "ten GPa"', "must be a number or 'value unit'"),
                         ('nu = "0.25 Pa"', "takes a plain number")):
        with pytest.raises(SceneError, match=message):
            load_scene(_write(tmp_path, FHEM_LAW.replace(bad.split(" = ")[0] + " = " + ("1.0e9" if bad.startswith("E")
                                                                                          else "0.25"), bad)))
    with pytest.raises(SceneError, match=r"\[springs\]\.kn needs a stiffness unit"):
        load_scene(_write(tmp_path, SPFC_LAW.replace("kn = 2.0e8", 'kn = "2e8 N"')))


@pytest.mark.slow
def test_load_controlled_curve_is_the_work_conjugate_pair(tmp_path):
    """Under load control (a point force, nothing prescribed to move) the curve's load is the
    load factor times |sum f| and its displacement U . f / |sum f|, so that their product
    is the work of the applied loads."""
    text = SPFC_LAW.replace('uy = 4.0e-5\nphi = 0.0', 'uy = "free"\nforce = [0.0, 2.0e2]').replace(
        "stop_after_drop = 0.5\n", "").replace("steps = 10", "steps = 4")
    scene = load_scene(_write(tmp_path, text))
    assert not np.asarray(scene.params.prescribed).any()
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "scene.toml"), "--out", str(out), "--no-progress"]) == 0
    res = _results(out)
    f = np.asarray(scene.params.load)
    top = f[:, 1] > 0
    total = f[:, 1].sum()
    np.testing.assert_allclose(res["curve_load"], np.arange(1, 5) / 4 * total, rtol=1e-15)
    np.testing.assert_allclose(res["curve_displacement"], res["U"][:, top, 1] @ f[top, 1] / total, rtol=1e-12)
    assert res["converged"].all() and (np.diff(res["curve_displacement"]) > 0).all()
