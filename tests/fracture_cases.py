"""Small fracture tests for both models: the Brazilian disc and the notched beam in
three-point bending. Builders return the system, the law, the load path and the
positions of the contacts (or interfaces), shared by tests and benchmarks."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

import jaxdem as jd
from jaxdem.contact import bond_params, bonded_with_walls
from jaxdem.solve.incremental import LoadPath

BOND = dict(kn=1.0, kt=0.5, tensile=1e-3, cohesion=1e-2, tan_phi=0.5, tan_phi_r=0.5)


def _bonds(topo, width, **kw):
    """Bonded disk-disk contacts, shear-plastic; wall contacts carry compression and friction only."""
    return bonded_with_walls(topo, **dict(BOND, **kw), width=width, shear_breaks=False)


def _platen_path(system, steps, squeeze, body):
    presc = np.zeros((steps, system.n_bodies, system.dpb))
    presc[:, body, 1] = -np.linspace(0.0, squeeze, steps)
    return LoadPath(jnp.zeros_like(jnp.asarray(presc)), jnp.asarray(presc))


def spfc_brazilian(across=11, steps=30, squeeze=None, width=0.0):
    """A disc of diameter ``across`` disks (triangular lattice, radius 1) between a fixed
    bottom and a descending top platen, flattened where it meets them (a loading arc of
    about 2 x 20 degrees, so that every size loads several disks, not one or two).
    Returns ``(system, law, path, points, diameter)``."""
    packing = jd.geometry.lattice_disc(across)
    topo = jd.detect_contacts(packing, [jd.platen(packing, "bottom"), jd.platen(packing, "top")])
    system = jd.spfc_system(topo)
    squeeze = 4e-3 * across if squeeze is None else squeeze
    return system, _bonds(topo, width), _platen_path(system, steps, squeeze, -1), topo.point, 2.0 * across


def spfc_notched_beam(nx=24, ny=8, notch=3, steps=30, deflection=None, width=0.0):
    """A triangular-lattice beam on two supports (bottom corners) pushed down at mid-span;
    the bonds crossing ``x = L / 2`` in the bottom ``notch`` rows are cut in advance.
    Returns ``(system, law, path, points, (x_notch, y_tip), state)``."""
    packing = jd.triangular_packing(nx, ny)
    x, y = packing.x[:, 0], packing.x[:, 1]
    mid = 0.5 * (x.min() + x.max())
    topo = jd.detect_contacts(packing)
    fixed = np.zeros((topo.n_bodies, 3), bool)
    bottom = np.flatnonzero(y < y.min() + 0.1)
    top = np.flatnonzero(y > y.max() - 0.1)
    left, right = bottom[np.argmin(x[bottom])], bottom[np.argmax(x[bottom])]
    fixed[left, :2] = True
    fixed[right, 1] = True
    load = top[np.argsort(np.abs(x[top] - mid))[:2]]
    fixed[load, 1] = True
    system = jd.spfc_system(topo, fixed=fixed)
    deflection = 0.02 * nx if deflection is None else deflection
    presc = np.zeros((steps, topo.n_bodies, 3))
    presc[:, load, 1] = -np.linspace(0.0, deflection, steps)[:, None]
    path = LoadPath(jnp.zeros_like(jnp.asarray(presc)), jnp.asarray(presc))
    xi, xj = packing.x[topo.i, 0], packing.x[topo.j, 0]
    tip = y.min() + notch * np.sqrt(3.0)
    cut = ((xi - mid) * (xj - mid) < 0) & (topo.point[:, 1] < tip - 0.5 * np.sqrt(3.0))
    state = jd.contact.ContactState(jnp.where(jnp.asarray(cut), 2.0, 0.0), jnp.zeros(topo.n_contacts))
    return system, _bonds(topo, width), path, topo.point, (mid, tip), state


def first_broken(result, threshold=0.5):
    """Indices of the contacts that break in the first increment where any breaks (host),
    skipping those broken from the start."""
    intact = np.asarray(result.intact)
    initially = intact[0] < threshold
    broken = (intact < threshold) & ~initially[None]
    steps = np.flatnonzero(broken.any(axis=1))
    return (np.flatnonzero(broken[steps[0]]), int(steps[0])) if steps.size else (np.array([], int), -1)


def _fhem_law(system, width, **kw):
    options = dict(kn=1e4, kt=1e4, tensile=1e-3, cohesion=1e-2, tan_phi=0.5, tan_phi_r=0.5)
    options.update(kw)
    return bond_params(system.spring_dofs.shape[0], width=width, shear_breaks=False, **options)


def _node_path(system, steps, nodes, dy):
    presc = np.zeros((steps, system.n_nodes, 2))
    presc[:, nodes, 1] = -np.linspace(0.0, dy, steps)[:, None]
    return LoadPath(jnp.zeros_like(jnp.asarray(presc)), jnp.asarray(presc))


def fhem_brazilian(per_radius=4, steps=30, squeeze=None, width=0.0, element="vem"):
    """An FHEM disc of radius 1 (``per_radius`` cells), flattened at the poles (loading
    arcs of 2 x 20 degrees); bottom flat held, top flat pushed down. Returns
    ``(system, params, law, path, interface midpoints)``."""
    from jaxdem.geometry.honeycomb import honeycomb_mesh
    from jaxdem.models.fhem import fhem_params, fhem_system

    angles = np.linspace(0.0, 2 * np.pi, 73)[:-1]
    circle = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    cap = np.cos(0.35)
    outline = np.concatenate([circle[circle[:, 1] < -cap + 1e-12][:0], circle])
    outline = outline[np.abs(outline[:, 1]) < cap]
    outline = np.concatenate([outline, [[np.sin(0.35), cap], [-np.sin(0.35), cap], [-np.sin(0.35), -cap],
                                        [np.sin(0.35), -cap]]])
    order = np.argsort(np.arctan2(outline[:, 1], outline[:, 0]))
    mesh = honeycomb_mesh(outline[order], 1.0 / per_radius)
    ext = mesh.external
    top = ext[np.abs(mesh.edge_mid[ext, 1] - cap) < 1e-9]
    bottom = ext[np.abs(mesh.edge_mid[ext, 1] + cap) < 1e-9]
    fixed = np.zeros((mesh.edge_cell.size, 2), bool)
    fixed[top] = fixed[bottom] = True
    system = fhem_system(mesh, element, fixed=fixed)
    squeeze = 4e-3 if squeeze is None else squeeze
    return system, fhem_params(system, 1.0, 0.25), _fhem_law(system, width), _node_path(system, steps, top, squeeze), \
        mesh.edge_mid[mesh.interfaces[:, 0]]


def fhem_notched_beam(nx=16, ny=6, notch=2, steps=30, deflection=None, width=0.0, element="vem"):
    """An FHEM beam (hexagon side 1) on two supports, pushed down at mid-span, with the
    interfaces of the bottom ``notch`` rows crossing mid-span cut in advance. Returns
    ``(system, params, law, path, interface midpoints, (x_notch, y_tip), state)``."""
    from jaxdem.geometry.honeycomb import honeycomb_rectangle
    from jaxdem.models.fhem import fhem_params, fhem_system

    mesh = honeycomb_rectangle(nx, ny, 1.0)
    ext, mid = mesh.external, 0.5 * mesh.width
    x, y = mesh.edge_mid[:, 0], mesh.edge_mid[:, 1]
    bottom, top = ext[np.abs(y[ext]) < 1e-9], ext[np.abs(y[ext] - mesh.height) < 1e-9]
    fixed = np.zeros((mesh.edge_cell.size, 2), bool)
    ends = bottom[np.argsort(x[bottom])[[0, -1]]]
    fixed[ends, 1] = True
    fixed[ends[0], 0] = True
    load = top[np.argsort(np.abs(x[top] - mid))[:2]]
    fixed[load, 1] = True
    system = fhem_system(mesh, element, fixed=fixed)
    deflection = 2e-3 * nx if deflection is None else deflection
    points = mesh.edge_mid[mesh.interfaces[:, 0]]
    tip = 1.5 * notch
    cut = (np.abs(points[:, 0] - mid) < 0.9) & (points[:, 1] < tip)
    state = jd.contact.ContactState(jnp.where(jnp.asarray(cut), 2.0, 0.0), jnp.zeros(len(points)))
    return system, fhem_params(system, 1.0, 0.25), _fhem_law(system, width), _node_path(system, steps, load, deflection), \
        points, (mid, tip), state
