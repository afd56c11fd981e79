"""ParaView output: the VTK files load back with their fields."""

import xml.etree.ElementTree as ET

import meshio
import numpy as np
from fracture_cases import _bonds, _platen_path
from test_fhem_assembly import _tension_block

import jaxdem as jd
from jaxdem.io.vtk import fhem_grid, spfc_grid, spfc_series, write_series
from jaxdem.solve.incremental import run_spfc


def _disc():
    packing = jd.geometry.lattice_disc(7)
    topology = jd.detect_contacts(packing, [jd.platen(packing, "bottom"), jd.platen(packing, "top")])
    return packing, topology, jd.spfc_system(topology)


def test_spfc_state_reads_back_with_its_fields(tmp_path):
    packing, topology, system = _disc()
    prescribed = np.zeros((system.n_bodies, 3))
    prescribed[-1, 1] = -1e-3
    sol = jd.solve.solve(system, jd.spfc_params(system, 1.0, 0.3, prescribed=prescribed))
    spfc_grid(topology, sol.displacement, sol.contact_force).write(tmp_path / "state.vtu")
    back = meshio.read(tmp_path / "state.vtu")
    np.testing.assert_array_equal(back.points[:, :2], packing.x)
    np.testing.assert_array_equal(back.point_data["radius"], packing.r)
    U = np.asarray(sol.displacement)[: packing.n]
    np.testing.assert_array_equal(back.point_data["displacement"][:, :2], U[:, :2])
    np.testing.assert_array_equal(back.point_data["rotation"], U[:, 2])
    disk_disk = topology.j < packing.n
    lines = back.cells_dict["line"]
    np.testing.assert_array_equal(lines, np.stack([topology.i[disk_disk], topology.j[disk_disk]], axis=1))
    N = back.cell_data_dict["N"]["line"]
    np.testing.assert_array_equal(N, np.asarray(sol.contact_force)[disk_disk, 0])
    assert len(back.cells_dict["vertex"]) == packing.n and N.min() < 0  # compressed disc


def test_incremental_run_writes_a_pvd_series_with_the_crack_map(tmp_path):
    packing, topology, system = _disc()
    result = run_spfc(system, _bonds(topology, 0.0), _platen_path(system, 12, 0.03, -1), solver="secant")
    pvd = spfc_series(topology, result, tmp_path)
    files = [d.attrib["file"] for d in ET.parse(pvd).getroot().iter("DataSet")]
    assert len(files) == 12
    disk_disk = topology.j < packing.n
    intact = np.asarray(result.intact)
    for k, file in enumerate(files):
        back = meshio.read(tmp_path / file)
        np.testing.assert_array_equal(back.cell_data_dict["intact"]["line"], intact[k, disk_disk])
    assert intact[-1, disk_disk].min() == 0.0  # bonds broke during the run, and the files show it


def test_fhem_cells_read_back_as_polygons_with_stresses(tmp_path):
    from jaxdem.solve.fhem_static import cell_stress, solve_fhem

    mesh, system, _, params = _tension_block("vem", nx=5)
    sol = solve_fhem(system, params)
    stress = np.asarray(cell_stress(system, params, sol.displacement))
    pvd = write_series([fhem_grid(mesh, sol.displacement, stress)], tmp_path, "fhem", times=[0.5])
    assert ET.parse(pvd).getroot().find("Collection/DataSet").attrib["timestep"] == "0.5"
    back = meshio.read(tmp_path / "fhem_0000.vtu")
    sizes = sorted({len(c) for c in mesh.cells})
    assert len(sizes) > 1  # clipped boundary cells: polygons of several sizes
    read = {len(block.data[0]): (block.data, data) for block, data in zip(back.cells, back.cell_data["stress"])}
    corners = mesh.vertices()
    for k in sizes:
        cells = [c for c in range(mesh.n_cells) if len(mesh.cells[c]) == k]
        conn, data = read[k]
        np.testing.assert_array_equal(data, stress[cells])
        np.testing.assert_array_equal(back.points[conn[0], :2], corners[cells[0]])
    moved = np.concatenate(mesh.vertex_displacements(sol.displacement))
    np.testing.assert_array_equal(back.point_data["displacement"][:, :2], moved)
