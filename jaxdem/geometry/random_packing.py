"""Seeded random polydisperse dense disk packings in a rectangle.

Radii are drawn from a uniform or lognormal size distribution, scaled so that
the disks fill the target packing fraction of a ``width x height`` box, placed at
random at 60 % of their size, grown in stages (PFC's radius expansion) and pushed
apart at each stage by minimising the harmonic overlap energy
``E = sum_pairs max(0, r_i + r_j - d_ij)^2 / 2 + walls`` (:func:`lbfgs`, neighbour lists
rebuilt between rounds). Whatever overlap survives the minimisation is removed by
shrinking all radii by the largest remaining relative overlap, so the result has
no overlap beyond ``1e-9`` relative. If the disks jam before the target (walls
lower the jamming fraction of small boxes), the growth is bisected to the
jamming point; a jammed fraction more than 3 % below the target is an error. Contacts then come from
:func:`detect_contacts` with a bond-gap tolerance (PFC's "bond gap"), and
:func:`remove_floating` drops disks that would have fewer than ``min_contacts``
bonds (rattlers).

Same seed, same packing with the same NumPy and CPU. The relaxation sums only by
NumPy's pairwise and sequential reductions (no BLAS, whose order depends on the CPU's
kernel), but a jammed packing is chaotic in round-off: a last-bit difference (another
NumPy, compiler or ``sqrt``) grows into another arrangement. So a rebuild elsewhere is
another sample of the same material: ship the packings that results depend on
(``jaxdem/data``, ``calibration/examples``) and compare rebuilds by
:func:`~jaxdem.geometry.packing_statistics`.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import eigsh
from scipy.spatial import cKDTree

from jaxdem.errors import InvalidGeometryError
from jaxdem.geometry.contacts import detect_contacts
from jaxdem.geometry.kinematics import jump_operator
from jaxdem.geometry.packing import Packing
from jaxdem.geometry.walls import platen

JAMMING_FRACTION = 0.84  # random close packing of 2D polydisperse disks, approximately
JAMMED_OVERLAP = 1e-6  # relative overlap left by the relaxation that marks a jammed state
FRACTION_SHORTFALL = 0.03  # accepted shortfall of the jammed fraction below the target


def random_packing(
    n: int,
    fraction: float = 0.80,
    aspect: float = 1.0,
    dispersity: float = 0.3,
    distribution: str = "uniform",
    seed: int = 0,
    rounds: int = 10,
) -> Packing:
    """A random dense packing of ``n`` disks in the box ``[0, W] x [0, H]``.

    **Arguments:**

    - `n`: number of disks.
    - `fraction`: target area fraction, below jamming (``< 0.84``).
    - `aspect`: ``H / W``; the box area follows from the disks and ``fraction``.
    - `dispersity`: ``uniform``: radii in ``[1 - d, 1 + d]``; ``lognormal``: sigma
      of ``log r``. Radii are then scaled so that their mean is 1 (times the
      jamming factor, at most 3 % below 1 in fraction, when the disks jam first).
    - `distribution`: ``"uniform"`` or ``"lognormal"``.
    - `seed`: NumPy seed; the same seed gives the same packing on the same CPU
      (module docstring).
    - `rounds`: radius-growth stages (from 60 % to 100 % of the final radii).

    **Returns:** a :class:`Packing` inside the box.
    """
    return Packing(*_grow(n, fraction, aspect, dispersity, distribution, seed, rounds)[:2])


def _grow(n, fraction, aspect=1.0, dispersity=0.3, distribution="uniform", seed=0, rounds=10, periodic=False):
    """Centres, radii and box of :func:`random_packing` (its docstring)."""
    if not 0.0 < fraction < JAMMING_FRACTION:
        raise InvalidGeometryError(
            f"packing fraction {fraction} must lie in (0, {JAMMING_FRACTION}) (random close packing)"
        )
    rng = np.random.default_rng(seed)
    if distribution == "uniform":
        if not 0.0 <= dispersity < 1.0:
            raise InvalidGeometryError(f"uniform dispersity must lie in [0, 1), got {dispersity}")
        r = rng.uniform(1.0 - dispersity, 1.0 + dispersity, n)
    elif distribution == "lognormal":
        r = rng.lognormal(0.0, dispersity, n)
    else:
        raise InvalidGeometryError(f"unknown size distribution {distribution!r}")
    r /= r.mean()
    width = np.sqrt(np.sum(np.pi * r**2) / fraction / aspect)
    box = np.array([width, aspect * width])
    x = rng.uniform(0.0, 1.0, (n, 2)) * box
    lo, hi = 0.0, None  # largest growth known unjammed, smallest known jammed
    for growth in np.linspace(0.6, 1.0, rounds):  # radius growth, as PFC's radius expansion
        relaxed = _relax(x, growth * r, box, periodic)
        if _worst_relative_overlap(relaxed, growth * r, box, periodic) > JAMMED_OVERLAP:
            hi = growth
            break
        x, lo = relaxed, growth
    if hi is not None:  # jammed before the target: bisect for the jamming point
        for _ in range(12):
            mid = 0.5 * (lo + hi)
            relaxed = _relax(x, mid * r, box, periodic)
            if _worst_relative_overlap(relaxed, mid * r, box, periodic) > JAMMED_OVERLAP:
                hi = mid
            else:
                x, lo = relaxed, mid
        achieved = fraction * lo**2
        if achieved < (1.0 - FRACTION_SHORTFALL) * fraction:
            raise InvalidGeometryError(
                f"random packing jammed at area fraction {achieved:.4f}, short of the target {fraction}; "
                "lower the fraction or use more disks (walls lower the jamming fraction of small boxes)"
            )
    r = lo * r
    worst = _worst_relative_overlap(x, r, box, periodic)
    r = r * (1.0 - worst - 1e-12) if worst > 0 else r
    return (np.mod(x, box) if periodic else x), r, box


def random_periodic_cell(n: int, fraction: float = 0.82, **options) -> tuple[Packing, np.ndarray]:
    """``(packing, cell)``: a random dense packing of ``n`` disks in a periodic cell: as
    :func:`random_packing` (same options) without walls, overlaps by minimum image; for
    ``detect_contacts(packing, cell=cell)`` and :func:`jaxdem.periodic_moduli`."""
    x, r, box = _grow(n, fraction, periodic=True, **options)
    return Packing(x, r), box


def _relax(x, r, box, periodic, skin=0.5, max_rebuilds=50):
    """Minimise the overlap energy, rebuilding the neighbour list until no disk has
    moved more than half the skin since the last build."""
    n = x.shape[0]
    for _ in range(max_rebuilds):
        pairs = _pairs(x, (2.0 + skin) * r.max(), box, periodic)
        relaxed = lbfgs(lambda flat: _overlap_energy(flat, r, pairs, box, periodic), x.ravel()).reshape(n, 2)
        moved = np.sqrt(((relaxed - x) ** 2).sum(axis=1)).max()
        x = relaxed
        if moved < 0.5 * skin * r.max():
            return x
    raise InvalidGeometryError("random packing: overlap relaxation did not settle; lower the fraction")


def _dot(a, b):
    """``a . b`` by NumPy's pairwise summation: the same bits on every CPU (a BLAS dot
    product's order depends on the CPU's kernel)."""
    return np.sum(a * b)


def lbfgs(fun, x, gtol=1e-13, max_iter=5000, memory=10, ftol=1e-18):
    """Minimise ``fun(x) -> (f, grad)`` by L-BFGS with a backtracking line search (Armijo,
    or Hager & Zhang's approximate Wolfe condition where ``f`` is down to round-off),
    every reduction a :func:`_dot` (no BLAS), so that a packing comes out bit for bit the
    same on any CPU with the same NumPy. Stops when ``max |grad| <= gtol``, when a step
    lowers ``f`` by less than ``ftol * max(|f|, 1)`` or after ``max_iter`` steps."""
    f, g = fun(x)
    s_hist, y_hist, rho_hist = [], [], []
    for _ in range(max_iter):
        if np.abs(g).max() <= gtol:
            break
        q = g.copy()  # two-loop recursion
        alphas = []
        for s, y, rho in zip(reversed(s_hist), reversed(y_hist), reversed(rho_hist)):
            a = rho * _dot(s, q)
            alphas.append(a)
            q -= a * y
        q *= _dot(s_hist[-1], y_hist[-1]) / _dot(y_hist[-1], y_hist[-1]) if s_hist else 1.0 / np.abs(g).max()
        for (s, y, rho), a in zip(zip(s_hist, y_hist, rho_hist), reversed(alphas)):
            q += (a - rho * _dot(y, q)) * s
        direction = -q
        slope = _dot(g, direction)
        if slope >= 0.0:  # not a descent direction: restart from steepest descent
            s_hist, y_hist, rho_hist = [], [], []
            direction, slope = -g / np.abs(g).max(), -_dot(g, g) / np.abs(g).max()
        step = 1.0
        for _ in range(40):
            x_new = x + step * direction
            f_new, g_new = fun(x_new)
            armijo = f_new <= f + 1e-4 * step * slope
            if armijo or (f_new <= f + 1e-8 * abs(f) and 0.9 * slope <= _dot(g_new, direction) <= -0.8 * slope):
                break  # Armijo, or approximate Wolfe (Hager & Zhang): f is at round-off, the slope informs
            step *= 0.5
        else:
            break
        s, y = x_new - x, g_new - g
        sy = _dot(s, y)
        if sy > 1e-300:
            s_hist.append(s), y_hist.append(y), rho_hist.append(1.0 / sy)
            if len(s_hist) > memory:
                del s_hist[0], y_hist[0], rho_hist[0]
        done = armijo and f - f_new <= ftol * max(abs(f), 1.0)
        x, f, g = x_new, f_new, g_new
        if done:
            break
    return x


def _pairs(x, reach, box, periodic):
    if periodic:
        return cKDTree(np.mod(x, box), boxsize=box).query_pairs(reach, output_type="ndarray").reshape(-1, 2)
    return cKDTree(x).query_pairs(reach, output_type="ndarray").reshape(-1, 2)


def _separation(x, pairs, box, periodic):
    d = x[pairs[:, 1]] - x[pairs[:, 0]]
    return d - box * np.round(d / box) if periodic else d


def _overlap_energy(flat, r, pairs, box, periodic):
    """The harmonic overlap energy and its gradient; every sum a pairwise or sequential
    NumPy reduction (:func:`_dot`, ``bincount``), never BLAS."""
    x = flat.reshape(-1, 2)
    n = x.shape[0]
    d = _separation(x, pairs, box, periodic)
    dist = np.sqrt((d**2).sum(axis=1))
    over = np.maximum(0.0, r[pairs[:, 0]] + r[pairs[:, 1]] - dist)
    f = (over / np.maximum(dist, 1e-300))[:, None] * d
    grad = np.stack([np.bincount(pairs[:, 0], f[:, k], n) - np.bincount(pairs[:, 1], f[:, k], n) for k in (0, 1)],
                    axis=1)
    if periodic:
        return 0.5 * _dot(over, over), grad.ravel()
    lo = np.maximum(0.0, r[:, None] - x)
    hi = np.maximum(0.0, x + r[:, None] - box)
    grad += -lo + hi
    energy = 0.5 * (_dot(over, over) + _dot(lo, lo) + _dot(hi, hi))
    return energy, grad.ravel()


def _worst_relative_overlap(x, r, box, periodic):
    pairs = _pairs(x, 2.2 * r.max(), box, periodic)
    dist = np.linalg.norm(_separation(x, pairs, box, periodic), axis=1)
    pair = ((r[pairs[:, 0]] + r[pairs[:, 1]] - dist) / (r[pairs[:, 0]] + r[pairs[:, 1]])).max(initial=0.0)
    if periodic:
        return max(pair, 0.0)
    wall = (np.maximum(r[:, None] - x, x + r[:, None] - box) / r[:, None]).max(initial=0.0)
    return max(pair, wall, 0.0)


def remove_floating(packing: Packing, contact_tol: float, min_contacts: int = 2, walls=(), cell=None) -> Packing:
    """Drop disks with fewer than ``min_contacts`` contacts, repeatedly, and keep the
    largest connected cluster (walls count as contacts and connect everything they touch;
    ``cell``: periodic, as in :func:`detect_contacts`).

    **Returns:** the reduced :class:`Packing` (order of the kept disks preserved).
    """
    keep = np.arange(packing.n)
    while True:
        topo = detect_contacts(packing.subset(keep), walls, contact_tol=contact_tol, cell=cell)
        counts = topo.coordination()[: keep.size]
        ok = counts >= min_contacts
        if not ok.all():
            keep = keep[ok]
            continue
        nb = topo.n_bodies
        graph = coo_matrix((np.ones(topo.n_contacts), (topo.i, topo.j)), shape=(nb, nb))
        _, label = connected_components(graph, directed=False)
        main = np.bincount(label[: keep.size]).argmax()
        in_main = label[: keep.size] == main
        if in_main.all():
            return packing.subset(keep)
        keep = keep[in_main]


def zero_energy_modes(packing: Packing, contact_tol: float) -> np.ndarray:
    """An orthonormal basis ``(3 n, m)`` of the zero-energy modes of the free bonded
    assembly with unit springs (3 DOF per disk, ``(u_x, u_y) / r_mean`` and ``phi``, the
    scaled units of :func:`jaxdem.models.spfc_system`): its 3 rigid-body modes and any
    mechanism. The stiffness is ``R^T R`` with ``R`` the rigidity matrix of the contact
    jumps (:func:`~jaxdem.geometry.kinematics.jump_operator`, eq. 17a); shift-invert
    Lanczos for the 9 lowest modes, ARPACK with a fixed start vector."""
    topo = detect_contacts(packing, contact_tol=contact_tol)
    length = float(np.mean(topo.radius))
    b = jump_operator(topo.normal, (topo.point - topo.centre[topo.i]) / length,
                      (topo.point - topo.centre[topo.j] - topo.shift) / length, True) * topo.mask[:, None, None]
    dofs = np.arange(3 * topo.n_bodies).reshape(-1, 3)
    cols = np.concatenate([dofs[topo.i], dofs[topo.j]], axis=1)  # (nc, 6)
    rows = np.arange(2 * topo.n_contacts).reshape(-1, 2)
    R = coo_matrix((b.ravel(), (np.repeat(rows, 6, axis=1).ravel(), np.tile(cols, (1, 2)).ravel())),
                   shape=(2 * topo.n_contacts, 3 * topo.n_bodies)).tocsr()
    K = (R.T @ R).tocsr()
    scale = K.diagonal().max()
    values, vectors = eigsh(K, k=min(9, K.shape[0] - 1), sigma=-1e-6 * scale, which="LM", v0=np.ones(K.shape[0]))
    return vectors[:, values < 1e-9 * scale]


def remove_mechanisms(packing: Packing, contact_tol: float, min_contacts: int = 2) -> Packing:
    """Drop the disks that move in a mechanism of the bonded assembly, repeatedly, then
    the disks :func:`remove_floating` drops.

    A disk on two bonds is held, but a chain of them is not: three disks on two bonds each
    between two anchors have 9 degrees of freedom and 8 constraints. Such mechanisms make
    the stiffness singular whatever the supports. The free assembly must have exactly its
    3 rigid-body modes as zero-energy modes (:func:`zero_energy_modes`); the modes beyond
    them, freed of their rigid part, point at the disks to drop (those that move at least
    a fifth as much as the one that moves most).

    **Returns:** the reduced :class:`Packing` (order of the kept disks preserved).
    """
    packing = remove_floating(packing, contact_tol, min_contacts)
    while True:
        null = zero_energy_modes(packing, contact_tol)
        if null.shape[1] <= 3:
            return packing
        n, length = packing.n, float(np.mean(packing.r))  # spfc_system's DOFs: (u_x, u_y) / length, phi
        rigid = np.zeros((3 * n, 3))
        rigid[0::3, 0] = rigid[1::3, 1] = 1.0
        rigid[0::3, 2], rigid[1::3, 2], rigid[2::3, 2] = -packing.x[:, 1] / length, packing.x[:, 0] / length, 1.0
        q, _ = np.linalg.qr(rigid)
        moving = null - q @ (q.T @ null)
        share = np.linalg.norm(moving.reshape(n, 3, -1), axis=(1, 2))
        packing = remove_floating(packing.subset(np.flatnonzero(share < 0.2 * share.max())), contact_tol, min_contacts)


def random_specimen(n: int, aspect: float = 2.0, fraction: float = 0.80, bond_gap: float = 0.05,
                    seed: int = 0, **options) -> Packing:
    """A bonded-particle specimen: :func:`random_packing` of ``n`` disks in a box of
    ``H / W = aspect`` whose bottom and top faces are flat (the disks were relaxed against
    them), with rattlers and disks with fewer than 2 bonds removed (``bond_gap``: the bond
    tolerance of :func:`detect_contacts`, walls at bottom and top counting)."""
    packing = random_packing(n, fraction, aspect, seed=seed, **options)
    return remove_floating(packing, bond_gap, 2, walls=[platen(packing, "bottom"), platen(packing, "top")])


def random_disc(n: int, flat: float = 0.35, fraction: float = 0.80, bond_gap: float = 0.05,
                seed: int = 0, **options) -> Packing:
    """A random Brazilian disc of about ``n`` disks, centred at the origin: the disks of a
    :func:`random_packing` in the box ``2R x 2R cos(flat)`` that lie inside the circle of
    radius ``R``, so that the disc is flattened at top and bottom where its surface makes
    the angle ``flat`` with the vertical axis (the box faces: platens then load several
    disks); cleaned as :func:`random_specimen`."""
    area = np.pi - 2.0 * (flat - np.sin(flat) * np.cos(flat))  # of the flattened disc, in R^2
    estimate = np.sqrt(np.pi * n / (fraction * area))  # R in mean disk radii
    box_n = int(round(n * 4.0 * np.cos(flat) / area * (estimate / (estimate - 1.0)) ** 2))  # rim layer lost
    x, r, box = _grow(box_n, fraction, aspect=np.cos(flat), seed=seed, **options)
    centre = 0.5 * box
    inside = np.linalg.norm(x - centre, axis=1) + r <= 0.5 * box[0]
    disc = Packing(x[inside] - centre, r[inside])
    return remove_floating(disc, bond_gap, 2, walls=[platen(disc, "bottom"), platen(disc, "top")])
