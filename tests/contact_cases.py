"""Small hand-checkable SPFC systems for the contact-law tests: a chain of three disks
pulled apart (Fig. 3), and two disks sheared under a normal load."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from jaxdem.geometry.contacts import detect_contacts
from jaxdem.geometry.packing import Packing
from jaxdem.models.spfc import spfc_system
from jaxdem.solve.incremental import LoadPath


def chain(steps=20, stretch=4e-3, load_control=False):
    """Disks at x = 0, 2, 4 (radius 1); the left one held. Displacement control moves the
    right disk by up to ``stretch``; load control pulls it with up to ``stretch`` (a force)
    with its ``u_y, phi`` held."""
    system = spfc_system(detect_contacts(Packing(np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]]), np.ones(3))),
                         fixed=np.array([[1, 1, 1], [0, 0, 0], [not load_control, 1, 1]], bool))
    ramp = np.zeros((steps, 3, 3))
    ramp[:, 2, 0] = np.linspace(0.0, stretch, steps)
    zeros = np.zeros_like(ramp)
    path = LoadPath(jnp.asarray(ramp if load_control else zeros), jnp.asarray(zeros if load_control else ramp))
    return system, path


def shear_pair(steps=30, slide=1e-2, normal_load=1e-3):
    """Disk 1 pressed against the held disk 0 by ``normal_load`` (its ``u_x`` free) and slid
    tangentially by up to ``slide`` (its ``u_y`` prescribed, no rotation)."""
    system = spfc_system(detect_contacts(Packing(np.array([[0.0, 0.0], [2.0, 0.0]]), np.ones(2))),
                         fixed=np.array([[1, 1, 1], [0, 1, 1]], bool))
    load, presc = np.zeros((steps, 2, 3)), np.zeros((steps, 2, 3))
    load[:, 1, 0] = -normal_load
    presc[:, 1, 1] = np.linspace(0.0, slide, steps)
    return system, LoadPath(jnp.asarray(load), jnp.asarray(presc))


def two_cells(a=1.0, element="vem"):
    """Two rectangular FHEM cells (``sqrt(3)/2 a x a``) sharing one vertical interface of
    length ``a``; the outer edges of the left cell held, those of the right cell
    prescribed in x and y (so neither cell can turn about its interface node)."""
    from jaxdem.geometry.honeycomb import honeycomb_mesh
    from jaxdem.models.fhem import fhem_system

    w = np.sqrt(3.0) * a
    mesh = honeycomb_mesh(np.array([[0.0, -a / 2], [w, -a / 2], [w, a / 2], [0.0, a / 2]]), a,
                          face_names=("bottom", "right", "top", "left"))
    fixed = np.zeros((mesh.edge_cell.size, 2), bool)
    fixed[mesh.external] = True
    right_cell = int(np.argmax(mesh.centres[:, 0]))
    right = mesh.external[mesh.edge_cell[mesh.external] == right_cell]
    return mesh, fhem_system(mesh, element, fixed=fixed), right


def pull_and_shear(mesh, right, steps, pull=0.0, shear=0.0):
    """A :class:`LoadPath` that moves the right cell's outer edges by up to ``(pull, shear)``."""
    presc = np.zeros((steps, mesh.edge_cell.size, 2))
    ramp = np.linspace(0.0, 1.0, steps)
    presc[:, right, 0] = pull * ramp[:, None]
    presc[:, right, 1] = shear * ramp[:, None]
    return LoadPath(jnp.zeros_like(jnp.asarray(presc)), jnp.asarray(presc))
