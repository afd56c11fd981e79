"""FHEM beyond the rectangle block: meshes with holes, Kirsch, gravity (eq. 4's V),
Eshelby forces (eq. 5), interior BEM fields (eq. 7), support checks and the penalty
study in float64 and float32."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxdem.elements import ELEMENTS, hexagon_boundary, polygon_boundary, polygon_centroid
from jaxdem.elements.bem_interior import interior_displacement, interior_stress
from jaxdem.elements.segment_integrals import domain_moments
from jaxdem.errors import FloatingBodyError, InvalidGeometryError, InvalidParameterError, RigidBodyModeError
from jaxdem.geometry.honeycomb import honeycomb_mesh, honeycomb_rectangle
from jaxdem.models.fhem import fhem_params, fhem_system, traction_loads
from jaxdem.solve.fhem_static import cell_stress, solve_fhem, solve_fhem_jit


def _faces(mesh):
    return {f: mesh.external[mesh.face == f] for f in np.unique(mesh.face)}


def test_hole_meshes_share_crossings_and_converge_in_area():
    errors = []
    for per_radius in (2, 4, 8):
        mesh = honeycomb_rectangle(int(5 * per_radius), int(5 * per_radius), 1.0 / per_radius, holes=[(0.0, 0.0, 1.0)])
        side = _faces(mesh)
        assert sorted(side) == ["bottom", "hole0", "left", "right", "top"]
        ends = mesh.edge_mid[side["hole0"]]
        assert np.all(np.linalg.norm(ends, axis=1) < 1.0)  # chords lie inside the circle
        assert np.abs(mesh.edge_mid[mesh.interfaces[:, 0]] - mesh.edge_mid[mesh.interfaces[:, 1]]).max() < 1e-12
        for cell in mesh.cells:  # every clipped cell stays convex with a positive area
            edge = np.roll(cell, -1, axis=0) - cell
            turn = edge[:, 0] * np.roll(edge, -1, axis=0)[:, 1] - edge[:, 1] * np.roll(edge, -1, axis=0)[:, 0]
            assert len(cell) >= 3 and np.all(turn > -1e-12)
        errors.append(mesh.area_error)
    # measured: +1.6e-3, +2.3e-4, +9.4e-5 (the chords cut the hole's area short)
    assert 0 < errors[2] < errors[0] < 3e-3


def test_convex_polygon_outline_and_bad_domains():
    mesh = honeycomb_mesh(np.array([[0, 0], [10, 0], [5, 8]]), 0.5, holes=[(5, 3, 1.5)])
    assert sorted(np.unique(mesh.face)) == ["hole0", "side0", "side1", "side2"]
    assert abs(mesh.area_error) < 0.02  # measured 1.05 %: slivers dropped in the acute corners
    with pytest.raises(InvalidGeometryError, match="convex"):
        honeycomb_mesh(np.array([[0, 0], [4, 0], [4, 4], [2, 1], [0, 4]]), 0.5)
    with pytest.raises(InvalidGeometryError, match="radius"):
        honeycomb_rectangle(4, 4, 1.0, holes=[(3.0, 3.0, 0.5)])


@pytest.mark.slow
def test_kirsch_plate_against_the_continuum_under_refinement():
    from kirsch import S, fhem_kirsch, kirsch_fem

    errors = []
    for per_radius in (2, 4, 8):
        mesh, system, params, (index, points, half) = fhem_kirsch(per_radius, int(8 * per_radius / np.sqrt(3)))
        sol = solve_fhem(system, params)
        fhem = np.asarray(sol.interface_traction)[index, 0]
        fem, scf, _ = kirsch_fem(mesh.width, mesh.height, points, half, refine=1)
        away = points[:, 1] > 2.0
        errors.append(np.sqrt(np.mean((fhem[away] - fem[away]) ** 2)) / S)
    # sigma_xx on the ligament interfaces beyond 2 R, rms against the P2 continuum of the same
    # plate: measured 1.8 %, 1.5 %, 0.30 % (0.11 % with 16 cells per radius)
    assert errors[0] < 0.025 and errors[2] < 0.005 and errors[2] < errors[0] / 3
    assert scf / S == pytest.approx(3.15, abs=0.01)  # this 7.8 R plate; 3 for the infinite one


@pytest.mark.slow
def test_trefftz_cells_beat_the_former_vem_on_kirsch_and_the_gravity_column():
    """Per row count, the hybrid-Trefftz cell is at least as accurate as the VEM
    at its former default stabilisation (``tau = 1/4`` on today's scale)."""
    from kirsch import S, fhem_kirsch, kirsch_fem

    kirsch = {}
    for per_radius in (2, 4):
        fem = None
        for element, tau in (("trefftz", 1.0), ("vem", 0.25)):
            mesh, system, params, (index, points, half) = fhem_kirsch(per_radius, int(8 * per_radius / np.sqrt(3)),
                                                                      element)
            params = fhem_params(system, 1.0, 0.25, load=params.load, tau=tau)
            fhem = np.asarray(solve_fhem(system, params).interface_traction)[index, 0]
            fem = kirsch_fem(mesh.width, mesh.height, points, half, refine=1)[0] if fem is None else fem
            away = points[:, 1] > 2.0
            kirsch[element, per_radius] = np.sqrt(np.mean((fhem[away] - fem[away]) ** 2)) / S
    # measured: Trefftz 0.77 %, 0.28 %; VEM tau = 1/4: 1.95 %, 1.53 % (tau = 1: 0.48 %, 0.082 %)
    assert kirsch["trefftz", 2] < kirsch["vem", 2] and kirsch["trefftz", 4] < kirsch["vem", 4]
    assert kirsch["trefftz", 4] < 0.5 * kirsch["trefftz", 2]
    for rows in (4, 8):
        trefftz, vem = _column("trefftz", rows), _column("vem", rows, tau=0.25)
        # measured: sigma_yy rms 3.2e-3, 1.2e-3 (VEM 4.6e-3, 2.1e-3); settlement -9e-6, +1e-5 (VEM 1.4e-3, 5.7e-4)
        assert trefftz[0] < vem[0] and abs(trefftz[1]) < 5e-5 < abs(vem[1]) and abs(trefftz[2] - 1.0) < 5e-8


@pytest.mark.slow
def test_trefftz_interior_stress_under_gravity_converges():
    """The interior field of a Trefftz cell (modes + the body force's particular solution)
    against the column's exact stress, at points inside the cells of the middle row."""
    from jaxdem.elements import trefftz_interior_stress

    errors = []
    for rows in (4, 8):
        E, nu, rho_g = 2.0, 0.25, 1e-3
        mesh = honeycomb_rectangle(rows // 2, rows, 8.0 / rows)
        side = _faces(mesh)
        fixed = np.zeros((mesh.edge_cell.size, 2), bool)
        fixed[side["bottom"], 1] = fixed[side["left"], 0] = fixed[side["right"], 0] = True
        system = fhem_system(mesh, "trefftz", fixed=fixed)
        U = np.asarray(solve_fhem(system, fhem_params(system, E, nu, body_force=[0.0, -rho_g])).displacement)
        worst = 0.0
        for cell, (vertices, centre) in enumerate(zip(mesh.cells, mesh.centres)):
            if len(vertices) != 6 or abs(centre[1] - mesh.height / 2) > mesh.a:
                continue
            edges = np.arange(mesh.cell_first_edge[cell], mesh.cell_first_edge[cell + 1])
            points = 0.5 * vertices  # halfway to the corners, cell coordinates
            sigma = np.asarray(trefftz_interior_stress(polygon_boundary(vertices), points, U[edges].ravel(), E, nu,
                                                       mesh.a, body=[0.0, -rho_g]))
            syy = -rho_g * (mesh.height - (points[:, 1] * mesh.a + centre[1]))
            exact = np.stack([nu / (1 - nu) * syy, syy, 0 * syy], axis=1)
            worst = max(worst, np.abs(sigma - exact).max() / (rho_g * mesh.height))
        errors.append(worst)
    # measured, largest over the points: 1.7 %, 0.78 % of rho g H (first order, pointwise)
    assert errors[1] < 0.6 * errors[0] and errors[0] < 0.025


def test_kirsch_concentration_tends_to_three_as_the_plate_grows():
    from kirsch import S, kirsch_fem

    scf = [kirsch_fem(w, w, np.array([[0.01, 1.5]]), 0.0, refine=0)[1] / S for w in (4.0, 8.0, 16.0)]
    # measured: 3.52, 3.15, 3.04: falling towards Kirsch's 3
    assert scf[0] > scf[1] > scf[2] > 3.0 and scf[2] < 3.07


@pytest.mark.parametrize("element", ["trefftz", "vem", "bem"])
def test_body_force_resultant_of_one_cell(element):
    parts_of, _, body = ELEMENTS[element]
    for boundary in (hexagon_boundary(1), polygon_boundary(np.array([[0, 0], [1, 0], [1, 0.5], [0.2, 0.8]]))):
        T = np.asarray(body(parts_of(boundary), 0.25))
        resultant = (np.repeat(boundary.lengths, 2)[:, None] * T).reshape(-1, 2, 2).sum(axis=0) / boundary.area
        if element != "bem":
            assert np.abs(resultant - np.eye(2)).max() < 1e-14
        else:  # measured: 1.040 on the hexagon, 1.047 / 1.057 on the quadrilateral (eq. 4's V)
            assert 1.02 < resultant[0, 0] < 1.07 and 1.02 < resultant[1, 1] < 1.07


def test_domain_integrals_equal_quadrature():
    b = hexagon_boundary(1)
    g, w = np.polynomial.legendre.leggauss(200)
    g, w = 0.5 * (g + 1), 0.5 * w
    for x in (b.nodes[0], np.array([0.1, 0.2])):
        ln, rr = 0.0, np.zeros((2, 2))
        for k in range(6):  # fan of triangles from x, Duffy-mapped
            p, q = b.vertices[k], b.vertices[(k + 1) % 6]
            cross = abs((p - x)[0] * (q - x)[1] - (p - x)[1] * (q - x)[0])
            if cross < 1e-14:
                continue
            U, V = np.meshgrid(g, g, indexing="ij")
            r = U[..., None] * ((p - x) + V[..., None] * (q - p))
            R2 = np.sum(r * r, axis=-1)
            W = np.outer(w, w) * U * cross
            ln += np.sum(W * 0.5 * np.log(R2))
            rr += np.einsum("ab,abi,abk->ik", W, r, r / R2[..., None])
        d_ln, d_rr = domain_moments(x[None], b.nodes, 0.5 * b.lengths, b.tangents, b.normals)
        assert abs(d_ln[0] - ln) < 5e-9 * abs(ln)  # measured 4e-10, 2.3e-9: the reference's log apex
        assert np.abs(d_rr[0] - rr).max() < 1e-12


def _column(element, rows, E=2.0, nu=0.25, rho_g=1e-3, tau=1.0):
    """Laterally confined column under its own weight (oedometric, plane strain)."""
    mesh = honeycomb_rectangle(rows // 2, rows, 8.0 / rows)
    side = _faces(mesh)
    fixed = np.zeros((mesh.edge_cell.size, 2), bool)
    fixed[side["bottom"], 1] = fixed[side["left"], 0] = fixed[side["right"], 0] = True
    system = fhem_system(mesh, element, fixed=fixed)
    params = fhem_params(system, E, nu, body_force=[0.0, -rho_g], tau=tau)
    sol = solve_fhem(system, params)
    stress = np.asarray(cell_stress(system, params, sol.displacement))
    centroid = np.array([polygon_centroid(c) * mesh.a + x for c, x in zip(mesh.cells, mesh.centres)])
    exact = -rho_g * (mesh.height - centroid[:, 1])
    M = E * (1 - nu) / ((1 + nu) * (1 - 2 * nu))
    top = np.asarray(sol.displacement)[side["top"], 1].mean() / (-rho_g * mesh.height**2 / (2 * M)) - 1.0
    weight = np.asarray(sol.reaction)[:, 1].sum() / (rho_g * mesh.area)
    return np.sqrt(np.mean((stress[:, 1] - exact) ** 2)) / (rho_g * mesh.height), top, weight


def test_gravity_column_converges_with_vem_cells():
    (s4, top4, w4), (s16, top16, w16) = _column("vem", 4), _column("vem", 16)
    # measured: sigma_yy rms 4.9e-3 -> 7.4e-4 of rho g H; top settlement 1.5e-3 -> 1.2e-4
    assert s4 < 6e-3 and s16 < 1e-3 and abs(top4) < 2e-3 and abs(top16) < 2e-4
    assert abs(w4 - 1.0) < 5e-8 and abs(w16 - 1.0) < 5e-8  # supports carry the weight: 5e-10, 1.1e-8


def test_gravity_with_the_paper_cell_keeps_its_patch_error():
    s, top, weight = _column("bem", 8)
    # measured: sigma_yy rms 2.5 %, settlement -2.5 %, reactions 2.0 % above the weight
    assert 0.01 < s < 0.04 and -0.04 < top < -0.01 and 1.01 < weight < 1.03


@pytest.mark.parametrize("element", ["trefftz", "vem"])
def test_eshelby_forces_of_a_uniform_eigenstrain_strain_the_body_freely(element):
    mesh = honeycomb_rectangle(4, 4, 1.0)
    side = _faces(mesh)
    fixed = np.zeros((mesh.edge_cell.size, 2), bool)
    fixed[side["left"], 0] = True
    fixed[side["bottom"][0], 1] = True
    system = fhem_system(mesh, element, fixed=fixed)
    eps = np.array([1e-3, 2e-3, 0.5e-3])
    params = fhem_params(system, 1.0, 0.3, eigenstrain=np.tile(eps, (mesh.n_cells, 1)))
    sol = solve_fhem(system, params)
    U = np.asarray(sol.displacement)
    x = mesh.edge_mid
    A = np.zeros((U.size, 3))  # remove the rigid motion the supports allow
    A[0::2, 0], A[1::2, 1], A[0::2, 2], A[1::2, 2] = 1.0, 1.0, -x[:, 1], x[:, 0]
    d = (U - x @ np.array([[eps[0], eps[2]], [eps[2], eps[1]]]).T).ravel()
    d -= A @ np.linalg.lstsq(A, d, rcond=None)[0]
    # measured: displacement error 3.8e-9 of the field, stresses 2e-11, springs unstretched
    assert np.abs(d).max() < 1e-7 * 2e-3 * mesh.width
    assert np.abs(np.asarray(cell_stress(system, params, sol.displacement))).max() < 1e-9
    assert np.abs(np.asarray(sol.interface_traction)).max() < 1e-9


@pytest.mark.parametrize("element", ["trefftz", "vem"])
def test_confined_swelling_stress(element):
    E, nu, e = 1.0, 0.3, 1e-3
    mesh = honeycomb_rectangle(4, 4, 1.0)
    side = _faces(mesh)
    fixed = np.zeros((mesh.edge_cell.size, 2), bool)
    fixed[side["left"], 0] = fixed[side["right"], 0] = True
    fixed[side["bottom"][0], 1] = True
    system = fhem_system(mesh, element, fixed=fixed)
    params = fhem_params(system, E, nu, eigenstrain=np.tile([e, e, 0.0], (mesh.n_cells, 1)))
    stress = np.asarray(cell_stress(system, params, solve_fhem(system, params).displacement))
    mu, lam = E / (2 * (1 + nu)), E * nu / ((1 + nu) * (1 - 2 * nu))
    eps_y = 2 * (lam + mu) * e / (lam + 2 * mu)  # sigma_yy = 0, eps_xx = 0
    sxx = lam * (eps_y - 2 * e) - 2 * mu * e
    assert np.abs(stress[:, 0] - sxx).max() < 1e-6 * abs(sxx) and np.abs(stress[:, 1:]).max() < 1e-6 * abs(sxx)


@pytest.mark.slow
def test_interior_fields_of_the_bem_cell_eq7():
    E, nu = 2.0, 0.25
    mu, lam = E / 2.5, E * nu / ((1 + nu) * (1 - 2 * nu))
    eps = np.array([[1e-3, 0.4e-3], [0.4e-3, -0.5e-3]])
    sig = lam * np.trace(eps) * np.eye(2) + 2 * mu * eps
    xi = jnp.array([0.2, -0.1])
    errors = []
    for n in (1, 4, 16):
        b = hexagon_boundary(n)
        shift = jnp.tile(jnp.array([1.0, -2.0]), b.nodes.shape[0])
        moved = interior_displacement(b, xi, shift, jnp.zeros_like(shift), E, nu, 1.0)
        assert np.abs(np.asarray(moved) - [1.0, -2.0]).max() < 1e-14  # translation: exact
        u, p = jnp.asarray((b.nodes @ eps.T).ravel()), jnp.asarray((b.normals @ sig.T).ravel())
        s = np.asarray(interior_stress(b, xi, u, p, E, nu, 1.0))
        errors.append(np.abs(s - [sig[0, 0], sig[1, 1], sig[0, 1]]).max() / np.abs(sig).max())
    # exact boundary data of a uniform strain: stress error 2.6e-2, 2.7e-3, 1.6e-4 (like n^-2)
    assert errors[0] < 0.03 and errors[2] < 2e-4 and errors[1] / errors[2] > 10


def test_supports_are_checked_before_the_solve():
    mesh = honeycomb_rectangle(3, 3)
    side = _faces(mesh)
    fixed = np.zeros((mesh.edge_cell.size, 2), bool)
    system = fhem_system(mesh, "vem", fixed=fixed)
    with pytest.raises(FloatingBodyError):
        solve_fhem(system, fhem_params(system, 1.0, 0.25))
    fixed[side["left"], 0] = True  # x held, y free
    system = fhem_system(mesh, "vem", fixed=fixed)
    with pytest.raises(RigidBodyModeError, match="1 unconstrained"):
        solve_fhem(system, fhem_params(system, 1.0, 0.25))


def _block_error(dtype, alpha):
    mesh = honeycomb_rectangle(8, 8, 1.0)
    side = _faces(mesh)
    fixed = np.zeros((mesh.edge_cell.size, 2), bool)
    fixed[side["left"], 0] = True
    fixed[side["left"][np.argmin(mesh.edge_mid[side["left"], 1])], 1] = True
    system = fhem_system(mesh, "vem", fixed=fixed, dtype=dtype)
    load = traction_loads(system, side["right"], [1e-3, 0.0])
    assert load.sum(axis=0) == pytest.approx([1e-3 * mesh.height, 0.0])
    sol = solve_fhem(system, fhem_params(system, 1.0, 0.25, alpha=alpha, load=load))
    strain = np.asarray(sol.displacement, dtype=np.float64)[side["right"], 0].mean() / mesh.width
    return 1e-3 / strain * (1 - 0.25**2) - 1.0


def test_penalty_study_float64_and_float32():
    # float64, measured: -5.5e-2 at 1e1, -5.9e-7 at 1e6, 2.0e-6 at 1e9
    assert _block_error("float64", 1e1) == pytest.approx(-0.0553, rel=0.01)
    assert abs(_block_error("float64", 1e6)) < 1e-6 and abs(_block_error("float64", 1e9)) < 5e-6
    # float32, measured: -5.7e-3 at 1e2, -1.4e-3 at 1e3 (the default); beyond, round-off wins
    assert abs(_block_error("float32", 1e2) + 5.7e-3) < 1e-3 and abs(_block_error("float32", None)) < 3e-3
    for dtype, alpha in (("float64", 1e10), ("float32", 1e4)):
        with pytest.raises(InvalidParameterError, match="too large"):
            _block_error(dtype, alpha)
    with pytest.raises(ValueError, match="float64"):
        fhem_system(honeycomb_rectangle(2, 2), "bem", dtype="float32")


def test_gravity_and_eigenstrain_are_absent_from_the_graph_when_not_given():
    import jax

    mesh = honeycomb_rectangle(2, 2)
    fixed = np.zeros((mesh.edge_cell.size, 2), bool)
    fixed[mesh.external] = True
    system = fhem_system(mesh, "vem", fixed=fixed)
    plain = fhem_params(system, 1.0, 0.25)
    loaded = fhem_params(system, 1.0, 0.25, body_force=[0.0, -1.0], eigenstrain=np.ones((mesh.n_cells, 3)))
    count = [len(jax.make_jaxpr(system.nodal_loads)(p).jaxpr.eqns) for p in (plain, loaded)]
    assert count[0] <= 3 < count[1]
    assert solve_fhem_jit(system, plain).displacement.shape == (mesh.edge_cell.size, 2)
