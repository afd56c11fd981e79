"""Scene files, the jaxdem command line, outputs and the force-chain figure."""

import numpy as np
import pytest

import jaxdem as jd
from jaxdem.cli import main
from jaxdem.errors import SceneError
from jaxdem.scene import load_scene
from jaxdem.solve import solve

LATTICE_SCENE = """
title = "lattice under a point load"
[packing]
lattice = {nx = 6, ny = 4, radius = 0.01}
[springs]
kn = 2.0e8
kt = 5.0e7
[[walls]]
side = "bottom"
[[disks]]
ids = [20]
force = [0.0, -100.0]
moment = 0.5
[[disks]]
near = "left"
ux = 0.0
"""


def test_scene_matches_the_python_api(tmp_path):
    (tmp_path / "s.toml").write_text(LATTICE_SCENE)
    scene = load_scene(tmp_path / "s.toml")
    sol = scene.solve()
    packing = jd.triangular_packing(6, 4, 0.01)
    topo = jd.detect_contacts(packing, [jd.platen(packing, "bottom")])
    fixed = np.zeros((topo.n_bodies, 3), dtype=bool)
    fixed[-1] = True
    fixed[: packing.n, 0] = np.isclose(packing.x[:, 0], packing.x[:, 0].min())  # near = "left", within R / 2
    assert np.array_equal(np.asarray(scene.system.free).reshape(-1, 3), ~fixed)
    load = np.zeros((topo.n_bodies, 3))
    load[20] = [0.0, -100.0, 0.5]
    system = jd.spfc_system(topo, fixed=fixed)
    ref = solve(system, jd.spfc_params(system, 2e8, 5e7, load=load))
    assert np.allclose(sol.displacement, ref.displacement, rtol=0, atol=1e-18)
    assert float(np.asarray(sol.reaction)[:, 1].sum()) == pytest.approx(100.0, rel=1e-12)


def test_cli_solve_writes_csv_outputs(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(LATTICE_SCENE)
    assert main(["solve", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]) == 0
    assert "equilibrium residual" in capsys.readouterr().out
    disks = np.genfromtxt(tmp_path / "out" / "disks.csv", delimiter=",", names=True)
    contacts = np.genfromtxt(tmp_path / "out" / "contacts.csv", delimiter=",", names=True)
    assert disks.dtype.names == ("id", "x", "y", "r", "ux", "uy", "phi")
    assert contacts.dtype.names == ("i", "j", "N", "Q")
    sol = load_scene(tmp_path / "s.toml").solve()
    assert np.allclose(disks["uy"], np.asarray(sol.displacement)[:24, 1], rtol=1e-15, atol=0)
    assert np.allclose(contacts["N"], np.asarray(sol.contact_force)[:, 0], rtol=1e-15, atol=1e-12)
    png = (tmp_path / "out" / "force_chains.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    import meshio

    vtu = meshio.read(tmp_path / "out" / "state.vtu")  # ParaView file: the same numbers
    np.testing.assert_array_equal(vtu.point_data["displacement"][:, 1], disks["uy"])


def test_demo_runs_on_shipped_data(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "demo packing (shipped data, demo_packing.csv): 593 disks" in out  # data, not a rebuild from a seed
    residual = float(out.split("equilibrium residual")[1].split()[0])
    assert residual < 1e-10
    balance = float(out.split("force balance |loads + reactions|")[1].split()[0])
    assert balance < 1e-8
    assert (tmp_path / "force_chains.png").stat().st_size > 10_000


def test_later_entries_only_change_what_they_name(tmp_path):
    text = LATTICE_SCENE + '[[disks]]\nnear = "left"\nforce = [1.0, 0.0]\n[[walls]]\nside = "top"\nuy = "free"\n'
    (tmp_path / "s.toml").write_text(text)
    scene = load_scene(tmp_path / "s.toml")
    free = np.asarray(scene.system.free).reshape(-1, 3)
    left = np.isclose(scene.packing.x[:, 0], scene.packing.x[:, 0].min())
    assert not free[: scene.packing.n][left, 0].any()  # still held by the first entry
    assert np.allclose(np.asarray(scene.params.load)[: scene.packing.n][left, 0], 1.0)
    assert free[-1].tolist() == [False, True, False]  # top wall: only uy freed


def test_gravity_and_eigenforce_tables(tmp_path):
    text = LATTICE_SCENE + '[gravity]\ndensity = 2500.0\n[eigenforces]\nlambda_n = -3.0\n'
    (tmp_path / "g.toml").write_text(text)
    scene = load_scene(tmp_path / "g.toml")
    assert scene.params.body_force is not None and scene.params.eigen is not None
    sol = scene.solve()
    weight = 2500.0 * 9.81 * np.pi * 0.01**2 * 24
    assert float(np.asarray(sol.reaction)[:, 1].sum()) == pytest.approx(100.0 + weight, rel=1e-10)


@pytest.mark.parametrize("text, message", [
    (LATTICE_SCENE.replace("kt = 5.0e7", "kt = 5.0e7\nkz = 1"), r"unknown key\(s\) \['kz'\] in \[springs\]"),
    (LATTICE_SCENE.replace("[springs]", "[sprongs]"), "unknown key"),
    (LATTICE_SCENE.replace("moment = 0.5", "moment = 'big'"), "moment must be a number"),
    (LATTICE_SCENE.replace('lattice = {nx = 6, ny = 4, radius = 0.01}', 'csv = "a.csv"\nyade = "b.txt"'), "exactly one of"),
    (LATTICE_SCENE.replace("ids = [20]", "ids = [99]"), "disk ids must lie in"),
    (LATTICE_SCENE.replace("kn = 2.0e8\n", ""), r"\[springs\] needs 'kn'"),
    ("title = 'x'\n[springs]\nkn = 1\nkt = 1\n", r"needs a \[packing\] table"),
])
def test_bad_scenes_are_named(tmp_path, text, message):
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(SceneError, match=message):
        load_scene(tmp_path / "bad.toml")


def test_cli_reports_errors_without_traceback(tmp_path, capsys):
    (tmp_path / "bad.toml").write_text(LATTICE_SCENE.replace("[[walls]]\nside = \"bottom\"\n", ""))
    with pytest.raises(SystemExit) as exit_info:
        main(["solve", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "o")])
    assert exit_info.value.code == 2
    assert "RigidBodyModeError" in capsys.readouterr().err
