"""Every bad input raises a named error whose message names the problem."""

import numpy as np
import pytest
from helpers import lattice_with_platens

import jaxdem as jd
from jaxdem.errors import (
    FloatingBodyError,
    InvalidParameterError,
    OverlapError,
    RigidBodyModeError,
    SingularAssemblyError,
)
from jaxdem.solve import solve


def test_floating_disk_is_named():
    packing = jd.Packing([[0.0, 0.0], [2.0, 0.0], [10.0, 10.0]], [1.0, 1.0, 1.0])
    topo = jd.detect_contacts(packing, [jd.Wall((0.0, -1.0), (0.0, 1.0))])
    with pytest.raises(FloatingBodyError, match=r"no contact .*: \[2\]"):
        jd.spfc_system(topo)


def test_overlap_is_named():
    packing = jd.Packing([[0.0, 0.0], [1.5, 0.0]], [1.0, 1.0])
    with pytest.raises(OverlapError, match="disks 0 and 1"):
        jd.detect_contacts(packing)


def test_unsupported_assembly_names_its_rigid_modes():
    packing = jd.triangular_packing(4, 3)
    system = jd.spfc_system(jd.detect_contacts(packing))  # no walls, nothing prescribed
    with pytest.raises(RigidBodyModeError, match=r"3 unconstrained rigid-body mode\(s\).*disk 0"):
        solve(system, jd.spfc_params(system, 1.0, 0.5, load=np.ones((12, 3))))


def test_frictionless_platens_leave_sliding_free():
    packing, topo, system = lattice_with_platens(4, 3)
    kt = np.where(topo.is_wall_contact, 0.0, 0.5)
    with pytest.raises(RigidBodyModeError, match=r"1 unconstrained .*translation x"):
        solve(system, jd.spfc_params(system, 1.0, kt))


def test_rotation_without_tangential_springs_is_a_local_mechanism():
    packing, topo, system = lattice_with_platens(4, 3)
    kt = np.where(topo.is_wall_contact, 0.5, 0.0)  # frictional platens, frictionless contacts
    with pytest.raises(RigidBodyModeError, match=r"rotation with k_t = 0.*: disk 4, disk 5, disk 6, disk 7$"):
        solve(system, jd.spfc_params(system, 1.0, kt))
    # dropping rotations makes the same springs a valid (central-force) model
    _, _, flat = lattice_with_platens(4, 3, rotations=False)
    assert float(solve(flat, jd.spfc_params(flat, 1.0, kt, load=np.ones((flat.n_bodies, 2)))).residual) < 1e-12


def test_single_contact_disk_is_a_local_mechanism():
    packing = jd.Packing([[0.0, 0.0]], [1.0])
    topo = jd.detect_contacts(packing, [jd.Wall((0.0, -1.0), (0.0, 1.0), "floor")])
    system = jd.spfc_system(topo)
    with pytest.raises(RigidBodyModeError, match="disk 0"):
        solve(system, jd.spfc_params(system, 1.0, 1.0))


@pytest.mark.parametrize("bad", [-1.0, np.nan, np.inf])
def test_negative_or_nan_stiffness(bad):
    packing, topo, system = lattice_with_platens(4, 3)
    kn = np.ones(topo.n_contacts)
    kn[5] = bad
    with pytest.raises(InvalidParameterError, match=r"kn must be finite and non-negative; contacts \[5\]"):
        solve(system, jd.spfc_params(system, kn, 0.5))
    with pytest.raises(InvalidParameterError, match="kt"):
        solve(system, jd.spfc_params(system, 1.0, np.where(np.arange(topo.n_contacts) == 2, bad, 0.5)))


def test_nan_load_and_zero_stiffness():
    packing, topo, system = lattice_with_platens(4, 3)
    with pytest.raises(InvalidParameterError, match="load contains NaN"):
        solve(system, jd.spfc_params(system, 1.0, 0.5, load=np.full((system.n_bodies, 3), np.nan)))
    with pytest.raises(InvalidParameterError, match="every normal stiffness kn is zero"):
        solve(system, jd.spfc_params(system, 0.0, 0.5))


@pytest.mark.parametrize("method", ["cholesky", "direct"])
def test_mechanism_inside_a_supported_cluster_is_a_singular_assembly(method):
    # a square frame of four disks with central springs only is a shear mechanism;
    # its supports remove the rigid modes, so only the solve can tell
    packing = jd.Packing([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0], [2.0, 2.0]], np.ones(4))
    topo = jd.detect_contacts(packing)
    fixed = np.zeros((4, 2), dtype=bool)
    fixed[0] = True
    fixed[1, 1] = True
    system = jd.spfc_system(topo, rotations=False, fixed=fixed)
    load = np.zeros((4, 2))
    load[2, 0] = 1.0
    with pytest.raises(SingularAssemblyError, match="singular"):
        solve(system, jd.spfc_params(system, 1.0, 0.0, load=load), method=method)


def test_cluster_hanging_from_one_contact_has_a_free_rotation_about_it():
    # a block that touches a fixed disk at a single point can rotate about that point:
    # no single translation or centroid rotation is free, only their combination
    packing = jd.triangular_packing(4, 3)
    anchor = np.array([[packing.x[1, 0], packing.x[:, 1].min() - 2.0]])
    packing = jd.Packing(np.concatenate([packing.x, anchor]), np.ones(packing.n + 1))
    topo = jd.detect_contacts(packing)
    fixed = np.zeros((topo.n_bodies, 3), dtype=bool)
    fixed[-1] = True
    system = jd.spfc_system(topo, fixed=fixed)
    with pytest.raises(RigidBodyModeError, match=r"1 unconstrained rigid-body mode\(s\) among \[a combination\]"):
        solve(system, jd.spfc_params(system, 1.0, 0.5))
