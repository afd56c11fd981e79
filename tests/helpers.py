"""Shared builders and the one finite-difference helper used by every gradient test."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import jaxdem as jd


def central_difference(f, x, h):
    """Central difference ``(f(x + h e_k) - f(x - h e_k)) / 2h`` for every entry of ``x``.

    ``x`` may be a scalar or an array; ``h`` is a step relative to ``max(|x_k|, 1)``.
    Returns an array shaped like ``x``.
    """
    x = np.asarray(x, dtype=np.float64)
    flat = x.reshape(-1)
    out = np.empty_like(flat)
    for k in range(flat.size):
        step = h * max(abs(flat[k]), 1.0)
        up, down = flat.copy(), flat.copy()
        up[k] += step
        down[k] -= step
        out[k] = (float(f(up.reshape(x.shape))) - float(f(down.reshape(x.shape)))) / (2 * step)
    return out.reshape(x.shape)


def relative_error(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def lattice_with_platens(nx=6, ny=5, radius=1.0, rotations=True, fixed=None):
    """A triangular block between a fixed bottom and a fixed top platen (topology, system)."""
    packing = jd.triangular_packing(nx, ny, radius)
    topo = jd.detect_contacts(packing, [jd.platen(packing, "bottom"), jd.platen(packing, "top")])
    return packing, topo, jd.spfc_system(topo, rotations=rotations, fixed=fixed)


DATA = Path(__file__).parent / "data"


def shipped_packing(name):
    """A random packing the tests use, shipped as ``tests/data/NAME.csv``: random packings
    are chaotic in round-off, so a rebuild from its seed on another CPU would be other
    disks (``tests/data/make_packings.py`` rebuilds them)."""
    return jd.geometry.read_csv(DATA / f"{name}.csv")


def shipped_cell(name):
    """``(packing, cell)``: a shipped random periodic cell (``tests/data/NAME.npz``)."""
    specimen = jd.geometry.load_specimen(DATA / f"{name}.npz")
    return specimen.packing, specimen.cell


def random_with_platens(n=120, seed=3, contact_tol=0.05, rotations=True):
    """The random packing of ``n`` disks and ``seed`` (rattlers removed; shipped,
    :func:`shipped_packing`) between two platens."""
    packing = shipped_packing(f"walls-n{n}-seed{seed}")
    walls = [jd.platen(packing, "bottom"), jd.platen(packing, "top")]
    topo = jd.detect_contacts(packing, walls, contact_tol=contact_tol)
    return packing, topo, jd.spfc_system(topo, rotations=rotations)


def compression(system, delta=1e-3, kn=1.0, kt=0.5):
    """Params: top platen (last body) pushed down by ``delta``, springs ``kn, kt``."""
    prescribed = np.zeros((system.n_bodies, system.dpb))
    prescribed[-1, 1] = -delta
    return jd.spfc_params(system, kn, kt, prescribed=prescribed)