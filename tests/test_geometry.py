"""Packings, readers and contact detection (host-side topology)."""

from importlib import resources

import numpy as np
import pytest

import jaxdem as jd
from jaxdem.errors import EmptyPackingError, InvalidGeometryError, OverlapError
from jaxdem.geometry import (
    detect_contacts,
    packing_statistics,
    random_packing,
    read_csv,
    read_yade,
    remove_floating,
    triangular_periodic_cell,
    write_csv,
)


def test_triangular_lattice_contacts_are_the_six_lattice_directions():
    packing = jd.triangular_packing(7, 6, radius=0.5)
    topo = detect_contacts(packing)
    # rows of 7 give 6 horizontal bonds; between rows, 2 * 7 - 1 diagonal bonds
    assert topo.n_contacts == 6 * 6 + 5 * 13
    angles = np.degrees(np.arctan2(topo.normal[:, 1], topo.normal[:, 0])) % 60.0
    assert np.allclose(np.minimum(angles, 60.0 - angles), 0.0, atol=1e-9)
    assert np.abs(topo.gap).max() < 1e-12
    assert np.allclose(np.linalg.norm(topo.branch, axis=1), 1.0)
    assert topo.coordination().max() == 6


def test_periodic_cell_every_disk_has_six_contacts():
    packing, cell = triangular_periodic_cell(4, 6, radius=2.0)
    topo = detect_contacts(packing, cell=cell)
    assert (topo.coordination() == 6).all()
    assert topo.n_contacts == 3 * packing.n
    assert np.allclose(np.linalg.norm(topo.branch, axis=1), 4.0)
    assert np.abs(topo.shift).max() > 0  # contacts across the cell boundary


def test_random_packing_is_reproducible_dense_and_overlap_free():
    a = random_packing(150, fraction=0.8, dispersity=0.3, seed=11)
    b = random_packing(150, fraction=0.8, dispersity=0.3, seed=11)
    c = random_packing(150, fraction=0.8, dispersity=0.3, seed=12)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.r, b.r)
    assert not np.array_equal(a.x, c.x)
    xmin, ymin, xmax, ymax = a.bounds()
    fraction = a.area.sum() / ((xmax - xmin) * (ymax - ymin))
    assert fraction == pytest.approx(0.8, rel=1e-5)  # measured: 2e-7
    assert a.r.max() / a.r.min() == pytest.approx(1.3 / 0.7, rel=0.05)
    detect_contacts(a, overlap_tol=1e-9)  # no overlap beyond 1e-9 relative
    topo = detect_contacts(a, contact_tol=0.05)
    assert topo.coordination().mean() > 3.5


def test_regenerated_demo_packing_has_the_shipped_statistics():
    """A rebuild from the seed is another sample of the shipped packing's material (round-off
    chaos: another CPU gave 587 disks where the shipped CSV has 593), so it is compared by its
    statistics. Bounds: about 5 standard deviations over seeds 7-16 (measured: disks 590 +- 2.2,
    fraction 0.809 +- 0.0025, coordination 4.017 +- 0.024, interior 4.24 +- 0.031, r_cv
    0.171 +- 0.004); a rebuild on this CPU gave 592 disks."""
    from scipy.stats import kstest

    from jaxdem.cli import DEMO_CONTACT_TOL, demo_packing

    shipped = packing_statistics(read_csv(resources.files("jaxdem") / "data" / "demo_packing.csv"), DEMO_CONTACT_TOL)
    built = demo_packing()
    again = packing_statistics(built, DEMO_CONTACT_TOL)
    assert abs(again["disks"] - shipped["disks"]) <= 12
    assert again["fraction"] == pytest.approx(shipped["fraction"], abs=0.012)
    assert again["coordination"] == pytest.approx(shipped["coordination"], abs=0.12)
    assert again["interior_coordination"] == pytest.approx(shipped["interior_coordination"], abs=0.16)
    assert again["r_cv"] == pytest.approx(0.3 / np.sqrt(3.0), abs=0.02)  # uniform radii 1 +- 0.3
    assert again["overlap"] <= 1e-9 and shipped["overlap"] <= 1e-9
    assert 0.69e-3 <= again["r_min"] and again["r_max"] <= 1.31e-3
    assert kstest(built.r, "uniform", args=(0.7e-3, 0.6e-3)).pvalue > 1e-3  # radii: uniform in [0.7, 1.3] mm


def test_packing_minimiser_reaches_the_exact_minimum():
    """The relaxation's own L-BFGS (no BLAS in its reductions) on an ill-conditioned convex
    quadratic (condition 1e4), whose matrix comes from LAPACK's QR and BLAS products, so its
    bits, and where the line search stops at round-off, differ between CPUs. Measured: the
    exact minimiser to 1.0e-8 relative on one CPU, 5.4e-7 on another (SciPy's L-BFGS-B,
    which it replaced, stops at 1.3e-6 there)."""
    from jaxdem.geometry.random_packing import lbfgs

    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.standard_normal((40, 40)))
    a = q @ np.diag(np.logspace(0, 4, 40)) @ q.T
    b = rng.standard_normal(40)
    x = lbfgs(lambda x: (0.5 * x @ a @ x - b @ x, a @ x - b), np.zeros(40), gtol=1e-12, ftol=0.0)
    exact = np.linalg.solve(a, b)
    assert np.abs(x - exact).max() < 1e-6 * np.abs(exact).max()


def test_lognormal_packing_and_jamming_limit():
    p = random_packing(80, fraction=0.75, dispersity=0.25, distribution="lognormal", seed=1)
    assert p.n == 80
    with pytest.raises(InvalidGeometryError, match="random close packing"):
        random_packing(50, fraction=0.9)


def test_remove_floating_leaves_only_connected_disks():
    p = random_packing(200, fraction=0.8, seed=5)
    kept = remove_floating(p, contact_tol=0.05, min_contacts=2)
    assert (detect_contacts(kept, contact_tol=0.05).coordination() >= 2).all()
    assert 150 < kept.n <= p.n


def test_csv_and_yade_readers(tmp_path):
    p = random_packing(30, fraction=0.7, seed=2)
    write_csv(p, tmp_path / "p.csv")
    q = read_csv(tmp_path / "p.csv")
    assert np.array_equal(p.x, q.x) and np.array_equal(p.r, q.r)
    (tmp_path / "reordered.csv").write_text("r,id,y,x\n0.5,0,2.0,1.0\n0.25,1,2.0,1.75\n")
    q = read_csv(tmp_path / "reordered.csv")
    assert np.allclose(q.x, [[1.0, 2.0], [1.75, 2.0]]) and np.allclose(q.r, [0.5, 0.25])
    (tmp_path / "yade.txt").write_text("#format x_y_z_r\n0 0 5.0 1\n2 0 -3.0 1\n# end\n")
    y = read_yade(tmp_path / "yade.txt")
    assert np.allclose(y.x, [[0, 0], [2, 0]]) and np.allclose(y.r, 1.0)
    (tmp_path / "bad.csv").write_text("x,y\n1,2\n")
    with pytest.raises(InvalidGeometryError, match=r"missing CSV columns \['r'\]"):
        read_csv(tmp_path / "bad.csv")
    (tmp_path / "bad.txt").write_text("0 0 1\n")
    with pytest.raises(InvalidGeometryError, match="4 columns"):
        read_yade(tmp_path / "bad.txt")


def test_contact_tolerance_and_overlap():
    near = jd.Packing([[0.0, 0.0], [2.0 + 1e-7, 0.0]], [1.0, 1.0])
    assert detect_contacts(near, contact_tol=1e-6).n_contacts == 1
    assert detect_contacts(near, contact_tol=1e-8).n_contacts == 0
    over = jd.Packing([[0.0, 0.0], [2.0, 0.0], [3.9, 0.0]], [1.0, 1.0, 1.0])
    with pytest.raises(OverlapError, match="disks 1 and 2"):
        detect_contacts(over)
    wall = jd.Wall((0.0, -0.99), (0.0, 1.0), "floor")
    with pytest.raises(OverlapError, match="wall 'floor'"):
        detect_contacts(near, [wall])


def test_wall_contacts_and_padding():
    p = jd.triangular_packing(4, 3)
    topo = detect_contacts(p, [jd.platen(p, "bottom")])
    wall = topo.is_wall_contact
    assert wall.sum() == 4
    assert np.allclose(topo.normal[wall], [0.0, -1.0])
    assert np.allclose(topo.point[wall][:, 1], -1.0)
    padded = topo.padded(topo.n_contacts + 7)
    assert padded.n_contacts == topo.n_contacts + 7 and padded.n_active == topo.n_contacts
    with pytest.raises(ValueError, match="capacity"):
        topo.padded(3)


def test_bad_packings():
    with pytest.raises(EmptyPackingError):
        jd.Packing(np.zeros((0, 2)), np.zeros(0))
    with pytest.raises(InvalidGeometryError, match="non-positive radius for disks \\[1\\]"):
        jd.Packing([[0, 0], [1, 0]], [1.0, -1.0])
    with pytest.raises(InvalidGeometryError, match="non-finite"):
        jd.Packing([[0, np.nan]], [1.0])
