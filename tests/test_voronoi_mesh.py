"""Random convex cells (jaxdem.geometry.voronoi): the cells tile the outline and share their
edges exactly, have the honeycomb's mean area, and an FHEM on them passes the patch test
up to the penalty's own consistency error; the virtual lab cuts its specimens from them."""

from __future__ import annotations

import numpy as np
import pytest

from calibration.lab.fhem import fhem_brazilian, fhem_uniaxial
from jaxdem.errors import InvalidGeometryError, InvalidParameterError
from jaxdem.geometry.honeycomb import _area
from jaxdem.geometry.voronoi import HEXAGON_AREA, voronoi_mesh
from jaxdem.models.fhem import fhem_params, fhem_system
from jaxdem.solve.fhem_static import solve_fhem_jit

W = np.sqrt(3.0) * 6  # a rectangle six hexagons wide, twice as high
RECTANGLE = np.array([[-W / 2, -W], [W / 2, -W], [W / 2, W], [-W / 2, W]])


def _disc(sides=36):
    angles = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    return 5.0 * np.stack([np.cos(angles), np.sin(angles)], axis=1)


@pytest.mark.parametrize("outline", [RECTANGLE, _disc()], ids=["rectangle", "disc"])
def test_cells_tile_the_outline_and_share_their_edges(outline):
    mesh = voronoi_mesh(outline, 1.0, seed=3)
    area = _area(outline)
    assert mesh.n_cells == round(area / HEXAGON_AREA)
    assert abs(mesh.area_error) < 1e-12  # measured 0 to 2e-16
    for cell in mesh.vertices():
        e = np.roll(cell, -1, axis=0) - cell
        assert np.all(e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0] > 0)  # convex
    first, second = mesh.interfaces.T
    np.testing.assert_allclose(mesh.edge_length[first], mesh.edge_length[second], rtol=1e-12)
    np.testing.assert_allclose(mesh.edge_normal[first], -mesh.edge_normal[second], atol=1e-12)
    perimeter = np.sum(np.linalg.norm(np.roll(outline, -1, axis=0) - outline, axis=1))
    assert mesh.edge_length[mesh.external].sum() == pytest.approx(perimeter, rel=1e-12)
    assert set(mesh.face) == {f"side{k}" for k in range(len(outline))}
    assert mesh.edge_length.min() >= 0.05  # the merge removes edges below snap * a
    sizes = np.array([_area(c) for c in mesh.cells])
    raw = np.array([_area(c) for c in voronoi_mesh(outline, 1.0, seed=3, relax=0).cells])
    # measured coefficients of variation: 0.14-0.17 relaxed (boundary cells are cut), 0.45-0.55 not
    assert sizes.std() / sizes.mean() < 0.25 < raw.std() / raw.mean()


def test_a_seed_is_one_mesh_and_bad_input_is_named():
    one, again, other = (voronoi_mesh(RECTANGLE, 1.0, seed=s) for s in (1, 1, 2))
    np.testing.assert_array_equal(one.edge_mid, again.edge_mid)
    assert one.edge_mid.shape != other.edge_mid.shape or np.abs(one.edge_mid - other.edge_mid).max() > 0.1
    for bad in (dict(a=0.0), dict(a=1.0, snap=0.5), dict(a=1.0, relax=-1)):
        with pytest.raises(InvalidGeometryError):
            voronoi_mesh(RECTANGLE, **bad)
    with pytest.raises(InvalidGeometryError, match="convex"):
        voronoi_mesh(RECTANGLE[::-1], 1.0)


SQUARE = np.array([[-15.0, -15.0], [15.0, -15.0], [15.0, 15.0], [-15.0, 15.0]])  # the scaled block, a = 1 cm
TUNNEL = (0.0, 0.0, 5.0)  # its opening: 5 cells per radius


def test_cells_around_a_hole_are_convex_and_follow_its_circle():
    """A hole is cut as the honeycomb cuts it: each circle is replaced by chords whose ends
    lie on it, the cells stay convex, and the cells' area is the outline's less the chords'
    polygon, exactly (the area error is the segments between chords and arcs)."""
    mesh = voronoi_mesh(SQUARE, 1.0, seed=0, holes=[TUNNEL])
    for cell in mesh.vertices():
        e = np.roll(cell, -1, axis=0) - cell
        assert np.all(e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0] > 0)
    first, second = mesh.interfaces.T
    np.testing.assert_allclose(mesh.edge_length[first], mesh.edge_length[second], rtol=1e-12)
    assert set(mesh.face) == {"side0", "side1", "side2", "side3", "hole0"}
    chords = mesh.external[mesh.face == "hole0"]
    tangent = mesh.edge_normal[chords] @ np.array([[0.0, 1.0], [-1.0, 0.0]])
    ends = mesh.edge_mid[chords][:, None, :] + 0.5 * mesh.edge_length[chords][:, None, None] * np.stack(
        [-tangent, tangent], axis=1)
    np.testing.assert_allclose(np.linalg.norm(ends, axis=-1), TUNNEL[2], rtol=1e-9)
    corners = ends[np.argsort(np.arctan2(ends[:, 0, 1], ends[:, 0, 0])), 0]
    cells_area = sum(_area(c) for c in mesh.vertices())
    assert cells_area == pytest.approx(_area(SQUARE) - _area(corners), rel=1e-12)
    # measured: the chords' segments, 1.4e-3 of the area at 5 cells per radius (2.1-2.7e-3 at 4, 3.0-3.7e-4 at 12)
    assert 0 < mesh.area_error < 2e-3
    assert mesh.edge_length.min() >= 0.05
    seeds = round((_area(SQUARE) - np.pi * TUNNEL[2] ** 2) / HEXAGON_AREA)
    assert seeds - 2 <= mesh.n_cells <= seeds  # a seed whose cell the hole swallows is dropped


def test_bad_holes_are_named():
    with pytest.raises(InvalidGeometryError, match="cuts the outline"):
        voronoi_mesh(SQUARE, 1.0, holes=[(12.0, 0.0, 5.0)])
    with pytest.raises(InvalidGeometryError, match="too coarse"):
        voronoi_mesh(SQUARE, 3.0, holes=[TUNNEL])
    with pytest.raises(InvalidGeometryError, match="overlap"):
        voronoi_mesh(SQUARE, 1.0, holes=[(-4.0, 0.0, 4.5), (4.0, 0.0, 4.5)])


@pytest.mark.parametrize("holes", [(), (TUNNEL,)], ids=["block", "tunnel"])
def test_patch_test_is_exact_but_for_the_penalty(holes):
    """A linear displacement field (uniform strain plus a rigid motion) prescribed on the
    boundary of a Voronoi block is the FHEM's solution inside, but for the penalty
    springs' compliance: each interface opens by its cells' traction over the spring, so
    the error falls as 1 / alpha (measured 5.5e-4 / alpha here, 4.1e-4 / alpha on the
    honeycomb): no error of the cells or of the mesh."""
    mesh = voronoi_mesh(SQUARE if holes else RECTANGLE, 1.0, seed=3, holes=holes)
    fixed = np.zeros((mesh.edge_cell.size, 2), dtype=bool)
    fixed[mesh.external] = True
    system = fhem_system(mesh, "trefftz", plane="stress", fixed=fixed)
    x = mesh.edge_mid
    exact = x @ np.array([[1e-3, 4e-4], [4e-4, -7e-4]]).T + np.array([0.3, -0.2]) + 0.1 * np.stack([-x[:, 1], x[:, 0]], 1)
    errors = []
    for alpha in (1e3, 1e4):
        u = np.asarray(solve_fhem_jit(system, fhem_params(system, 2.0, 0.3, prescribed=exact, alpha=alpha)).displacement)
        errors.append(np.abs(u - exact).max() / np.abs(exact).max())
    # measured 5.55e-7 and 5.55e-8 (ratio 9.996); at 1e6, 7.5e-10: round-off takes over
    assert errors[0] * 1e3 < 1e-3 and errors[0] / errors[1] == pytest.approx(10.0, rel=0.01)


def test_lab_specimens_on_voronoi_cells_have_the_cells_modulus():
    """The glued UCS rectangle on random cells: its modulus is the lab's E (the cells are
    exact under uniform strain; the penalty alpha = 1e3 and the glued ends move it by ~1 %);
    the Brazilian disc keeps its flats on the platens."""
    E, nu, strain = 69e9, 0.26, 1e-4
    test = fhem_uniaxial(6, mesh="voronoi", seed=5)
    presc = np.zeros((test.system.n_nodes, 2))
    presc[test.top, 1] = -strain * test.height
    solution = solve_fhem_jit(test.system, fhem_params(test.system, E, nu, alpha=1e3, prescribed=presc))
    modulus = -float(np.asarray(solution.reaction)[test.top, 1].sum()) * test.stress_per_load / strain
    assert modulus == pytest.approx(E, rel=0.03)
    disc = fhem_brazilian(6, mesh="voronoi", seed=5)
    flats = disc.mesh.edge_mid[np.concatenate([disc.bottom, disc.top])]
    np.testing.assert_allclose(np.abs(flats[:, 1]), 0.5 * np.sqrt(3.0) * 6 * np.cos(0.35), rtol=1e-12)
    with pytest.raises(Exception, match="mesh"):
        fhem_uniaxial(6, mesh="squares")


@pytest.mark.slow
def test_friction_fit_on_random_cells_reaches_the_granite_ratio():
    """On random cells, with c / tan(phi) below T (the Mohr-Coulomb line caps the
    interfaces' tension), both strengths scale with c and UCS/BTS rises with tan(phi)
    alone: the fit finds the friction that gives Lac du Bonnet's 22.2 and T, c from its
    BTS; the strengths at the fitted law are the lab's."""
    from calibration.jobs.fhem_fit import fit_fhem_friction
    from calibration.lab.fhem import fhem_strength

    E, nu, ucs_lab, bts_lab = 69e9, 0.26, 200e6, 9e6
    uniaxial, brazilian = [fhem_uniaxial(6, mesh="voronoi", seed=2)], [fhem_brazilian(6, mesh="voronoi", seed=2)]
    # this one mesh: UCS/BTS 14.1 at tan(phi) = 2.5, 32.8 at 4 (measured)
    tensile, cohesion, tan_phi, ratio, evaluations = fit_fhem_friction(
        uniaxial, brazilian, E, nu, ucs_lab, bts_lab, 1.0, bracket=(2.5, 4.0), tol=0.03)
    assert ratio == pytest.approx(ucs_lab / bts_lab, rel=0.03) and evaluations <= 10
    assert 2.5 < tan_phi < 4.0 and cohesion == pytest.approx(tensile, rel=1e-12)
    bts = fhem_strength(brazilian[0], E, nu, tensile, cohesion, tan_phi)[0]
    assert bts == pytest.approx(bts_lab, rel=1e-9)
    with pytest.raises(InvalidParameterError, match="converged in no platen increment"):
        fhem_strength(fhem_brazilian(4, mesh="voronoi", seed=2), E, nu, tensile, cohesion, tan_phi)
