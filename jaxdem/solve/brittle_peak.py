"""The peak load of a brittle bonded SPFC assembly, exactly, with friction on closed cracks.

The sequentially linear analysis (:mod:`jaxdem.solve.sequential`, the saw-tooth method)
gives the strength of the hard brittle bond law: solve the assembly under the unit
loading, scale the load by the smallest multiplier that brings an intact bond to its
limit (eq. 20/21's tension cut-off and Mohr-Coulomb line), break that bond, repeat; the
peak of the recorded loads is the strength. Here a broken bond is a crack with the law of
the incremental runs (:mod:`jaxdem.contact.bond`): open in tension (``residual`` of both
springs), closed in compression with **Coulomb friction** ``|Q| <= tan(phi_r) |N|``:

======  ===========================================  ======================================
state   condition (jumps of the crack)                force ``(N, Q)``
======  ===========================================  ======================================
open    ``Delta_n >= 0``                              ``r k_n Delta_n, r k_t Delta_t``
stick   ``Delta_n < 0``, ``k_t |Delta_t| <= mu |N|``   ``k_n Delta_n, k_t Delta_t``
slip    ``Delta_n < 0``, ``k_t |Delta_t| > mu |N|``    ``k_n Delta_n, s mu |N| + r k_t Delta_t``
======  ===========================================  ======================================

(``mu = tan(phi_r)``, ``s = sign(Delta_t)``, ``r`` the residual.) Every state is linear
in the jumps and positively homogeneous, so the state of every crack under the unit
loading holds for every multiplier, and each step stays one linear problem. The friction
is *holonomic* (slip measured from the reference configuration, not accumulated along the
path): that is the one approximation against the incremental hard law, and its cost is
measured (``tests/test_brittle_peak.py``, README). With ``mu = 0`` the cracks are the
frictionless unilateral contacts of :func:`~jaxdem.solve.sequential.sequentially_linear`.

Two halves:

- :func:`search` (host, NumPy): the break sequence as a displacement-controlled platen
  sees it. A break whose multiplier lies below the travel reached so far is a snap-back:
  it happens in the cascade at that travel. The platen moves on only at a break above it,
  and the load it then reads, from the end of the cascade up to that break, is what
  a lab records; the peak is the largest of those. The search stops once the load at
  the end of a cascade has fallen :data:`CASCADE_DROP` below the peak.
  The intact assembly ``K_0`` is factorised once (CHOLMOD, cached per spring set), every
  break adds the crack's two columns ``W = K_0^-1 U`` (two back-substitutions), and every
  state iteration solves the Woodbury system ``(I + D G) z = D j_0`` of the cracks
  (``D`` their 2x2 stiffness changes, non-symmetric while they slip) with the inverse of
  ``I + D G`` kept up to date at ``O(k^2)`` per crack added or changed. It returns the state
  at the peak: the crack states, the bond that reached its limit and how
  (:class:`PeakState`).
- :func:`peak_load` (JAX): the load at that state, ``lambda(b*) * reading``, from one
  sparse solve of the cracked assembly. The state is locally constant in the parameters,
  so this is the peak's value and its exact derivative in the stiffnesses, strengths and
  friction: one implicit (adjoint) solve, never the break sequence.

:func:`brittle_strength` joins them in one pure function (the search is a
``pure_callback`` whose integer outputs carry no gradient), so that ``jit``, ``grad`` and
``vmap`` see an ordinary function of the parameters.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from jaxdem.contact.bond import RESIDUAL, check_law_values
from jaxdem.errors import InvalidParameterError, SingularAssemblyError
from jaxdem.linalg import cholesky
from jaxdem.models.spfc import solver_units, spfc_params
from jaxdem.solve.sequential import failure_multipliers
from jaxdem.solve.static import constrained_solve, scaled_problem

INTACT, OPEN, STICK, SLIP_POS, SLIP_NEG = 0, 1, 2, 3, 4  # contact states
# The search stops once the load at the end of a cascade has fallen this fraction below its
# peak. Deeper than a load path's PAST_PEAK (jaxdem.solve.incremental): a saw-tooth reads the
# load only at cascade ends, so one short cascade can dip below the peak and a later one rise
# above it; the main job's strengths are defined with this value.
CASCADE_DROP = 0.3
MAX_STATE_ITERATIONS = 30  # crack-state iterations per break


class PeakState(NamedTuple):
    """What :func:`search` found (host arrays): ``crack`` ``(nc,)`` the state of every
    contact at the peak (``INTACT``, ``OPEN``, ``STICK``, ``SLIP_POS``, ``SLIP_NEG``),
    ``bond`` the bond that reaches its limit there in ``mode`` (0 tension, 1 shear),
    ``breaks`` the bonds broken before it; ``bracketed``: the load fell :data:`CASCADE_DROP`
    below the peak within ``max_breaks`` (else the peak is a lower bound); ``settled``:
    every crack-state iteration converged (else the search stopped at the first step whose
    states cycle, friction admitting no consistent state there, and the peak is that of
    the steps before it); ``loads``: the load of every break
    searched and its ``multipliers`` (the scale of the unit loading at it);
    ``iterations``: state iterations per break."""

    crack: np.ndarray
    bond: int
    mode: int
    breaks: int
    bracketed: bool
    settled: bool
    loads: np.ndarray
    multipliers: np.ndarray
    iterations: np.ndarray


def _scaled_loading(system, k_ref, weights, prescribed, load):
    """Host arrays of the unit loading in the solver's scaled units (stiffness ``k_ref``,
    length ``system.length``): prescribed DOF values, external forces, and the reading's
    weights per DOF such that ``w . (J^T F_scaled)`` is the reading in user units."""
    L, dpb = system.length, system.dpb
    dof_scale = np.array([L, L, 1.0][:dpb])
    force_unit = k_ref * L * np.array([1.0, 1.0, L][:dpb])  # solver_units' force units at this k_ref
    free = np.asarray(system.free)
    u_p = np.where(free, 0.0, (np.asarray(prescribed) / dof_scale).reshape(-1))
    f = np.zeros(system.n_dof) if load is None else (np.asarray(load) / force_unit).reshape(-1)
    w = np.where(free, 0.0, (np.asarray(weights) * force_unit).reshape(-1))
    return u_p, f, w


class _Assembly:
    """Host form of the system: the jump operator ``J`` ``(2 nc, n_dof)`` (row ``2c + r``
    is jump ``r`` of contact ``c`` in units of the length scale) and its free columns ``J_f``."""

    def __init__(self, b, dofs, free):
        nc, _, m = b.shape
        rows = np.repeat(np.arange(2 * nc), m)
        cols = np.repeat(dofs[:, None, :], 2, axis=1).reshape(-1)
        self.J = sp.csr_matrix((b.reshape(-1), (rows, cols)), shape=(2 * nc, free.size))
        self.Jf = self.J[:, free].tocsr()

    def stiffness(self, k):
        """``J_f^T diag(k) J_f`` (free-free, CSC)."""
        return (self.Jf.T @ sp.diags(k) @ self.Jf).tocsc()


_factors: OrderedDict[tuple, object] = OrderedDict()
_factor_lock = threading.Lock()
FACTOR_CACHE = 16  # two ensembles of eight specimens


def clear_cache() -> None:
    """Forget the cached factors and searches (benchmarks time cold runs this way)."""
    with _factor_lock:
        _factors.clear()
        _searched.clear()


def _factor(K):
    """A cached CHOLMOD factor of the free-free intact matrix ``K`` (``cholespy``, or
    SciPy's SuperLU without it); an assembly whose every DOF is prescribed has none."""
    if K.shape[0] == 0:
        return lambda rhs: np.zeros_like(rhs, dtype=np.float64)
    coo = K.tocoo()
    key = (K.shape[0], coo.nnz, hash(coo.data.tobytes()), hash(coo.row.tobytes()), hash(coo.col.tobytes()))
    with _factor_lock:
        hit = _factors.get(key)
        if hit is not None:
            _factors.move_to_end(key)
            return hit
    if cholesky.available():
        try:
            solver = cholesky.cholespy.CholeskySolverD(K.shape[0], coo.row.astype(np.int32), coo.col.astype(np.int32),
                                                       coo.data.astype(np.float64), cholesky.cholespy.MatrixType.COO)
        except ValueError as exc:
            raise SingularAssemblyError("the intact assembly is not positive definite: a mechanism (a disk or a "
                                        "cluster held by fewer bonds than it has degrees of freedom)") from exc

        def solve(rhs):
            rhs = np.ascontiguousarray(rhs, dtype=np.float64)
            x = np.zeros_like(rhs)
            solver.solve(rhs, x)
            return x
    else:  # pragma: no cover - cholespy is a declared dependency
        solve = sp.linalg.factorized(K)
    with _factor_lock:
        _factors[key] = solve
        while len(_factors) > FACTOR_CACHE:
            _factors.popitem(last=False)
    return solve


def _change(state, kn, kt, mu, residual):
    """The cracks' stiffness changes ``D`` ``(k, 2, 2)`` from the intact ``diag(k_n, k_t)``
    (host; :func:`contact_blocks`)."""
    return contact_blocks(state, kn, kt, mu, residual, np) - contact_blocks(np.zeros_like(state), kn, kt, mu,
                                                                            residual, np)


def classify(jump, kn, kt, mu):
    """The crack state of each jump ``(k, 2)`` (module docstring's table)."""
    dn, dt = jump[:, 0], jump[:, 1]
    closed = dn < 0
    stick = closed & (kt * np.abs(dt) <= mu * kn * np.abs(dn))
    slip = np.where(dt >= 0, SLIP_POS, SLIP_NEG)
    return np.where(~closed, OPEN, np.where(stick, STICK, slip)).astype(np.int8)


class _Capacitance:
    """The inverse of the Woodbury capacitance matrix ``M = I + D G`` of the cracks
    (module docstring), kept up to date at ``O(k^2)`` per change: a new crack borders
    ``M`` (Schur complement), a crack that changes state changes two rows of it (a rank-2
    update). Every :data:`REFRESH` updates it is recomputed from scratch, so that round-off
    does not accumulate."""

    REFRESH = 64

    def __init__(self):
        self.inverse = np.zeros((0, 0))
        self.D = np.zeros((0, 2, 2))
        self.updates = 0

    def refresh(self, G):
        k = self.D.shape[0]
        M = np.eye(2 * k) + np.einsum("crs,csj->crj", self.D, G.reshape(k, 2, 2 * k)).reshape(2 * k, 2 * k)
        self.inverse = np.linalg.inv(M)
        self.updates = 0

    def grow(self, G, block):
        """Add a crack with stiffness change ``block`` (2x2); ``G`` is the grown ``U^T K_0^-1 U``."""
        k = self.D.shape[0]
        A12 = np.einsum("crs,csj->crj", self.D, G[: 2 * k, 2 * k:].reshape(k, 2, 2)).reshape(2 * k, 2)
        A21 = block @ G[2 * k:, : 2 * k]
        S = np.linalg.inv(np.eye(2) + block @ G[2 * k:, 2 * k:] - A21 @ self.inverse @ A12)
        left, right = self.inverse @ A12, A21 @ self.inverse
        self.inverse = np.block([[self.inverse + left @ S @ right, -left @ S], [-S @ right, S]])
        self.D = np.concatenate([self.D, block[None]])
        self._count(G)

    def change(self, G, i, block):
        """Crack ``i`` now has stiffness change ``block``."""
        rows = slice(2 * i, 2 * i + 2)
        R = (block - self.D[i]) @ G[rows]
        C = self.inverse[:, rows]
        self.inverse = self.inverse - C @ np.linalg.solve(np.eye(2) + R @ C, R @ self.inverse)
        self.D[i] = block
        self._count(G)

    def _count(self, G):
        self.updates += 1
        if self.updates >= self.REFRESH:
            self.refresh(G)


def search(system, kn, kt, tensile, cohesion, tan_phi, tan_phi_r, weights, prescribed, load=None,
           breakable=None, residual: float = RESIDUAL, max_breaks: int = 400, past_peak: float = CASCADE_DROP
           ) -> PeakState:
    """The break sequence of the brittle assembly (module docstring) on the host.

    **Arguments:**

    - `system`: an :class:`~jaxdem.models.SPFCSystem`.
    - `kn`, `kt`, `tensile`, `cohesion`, `tan_phi`, `tan_phi_r`: the bond law, scalars or
      ``(nc,)`` (user units; ``tan_phi_r`` the crack friction ``mu``).
    - `weights`: ``(n_bodies, dpb)`` the reading ``sum(weights * reaction)``: the load a lab
      reads (a platen's reaction); only prescribed DOFs count.
    - `prescribed`, `load`: the unit loading (``spfc_params`` arguments).
    - `breakable`: ``(nc,)`` the bonds that may break (default every real contact).
    - `residual`: stiffness fraction an open crack keeps.
    - `max_breaks`: the most breaks searched.

    **Returns:** a :class:`PeakState`. Non-finite or negative law values raise
    :class:`~jaxdem.errors.InvalidParameterError`, and so does a loading under which no
    bond reaches a limit.
    """
    check_law_values(kn=kn, kt=kt, tensile=tensile, cohesion=cohesion, tan_phi=tan_phi, tan_phi_r=tan_phi_r,
                     residual=residual)
    b, dofs = np.asarray(system.b, dtype=np.float64), np.asarray(system.dofs)
    free, mask = np.asarray(system.free), np.asarray(system.mask) > 0
    nc = b.shape[0]
    full = lambda v: np.broadcast_to(np.asarray(v, dtype=np.float64), (nc,)).copy()  # noqa: E731
    kn, kt, tensile, cohesion, tan_phi, mu = map(full, (kn, kt, tensile, cohesion, tan_phi, tan_phi_r))
    breakable = mask if breakable is None else np.asarray(breakable, dtype=bool) & mask
    k_ref, units = solver_units(kn, mask, system.length, system.dpb, xp=np)
    force = units[0]  # scaled forces are F / force
    kn_s, kt_s = np.where(mask, kn / k_ref, 0.0), np.where(mask, kt / k_ref, 0.0)
    tensile_s, cohesion_s = tensile / force, cohesion / force
    u_p, f, w = _scaled_loading(system, k_ref, weights, prescribed, load)

    asm = _Assembly(b, dofs, free)
    stiff = np.stack([kn_s, kt_s], axis=1)
    solve = _factor(asm.stiffness(stiff.reshape(-1)))
    jp = asm.J @ u_p
    x0 = solve(f[free] - asm.Jf.T @ (stiff.reshape(-1) * jp))
    jumps0 = (asm.Jf @ x0 + jp).reshape(nc, 2)
    rho = (asm.J @ w).reshape(nc, 2)  # reading = sum_c rho_c . F_c
    # forces of a rigid motion are round-off: no limit is reached through them
    round_off = 1e-12 * max(kn_s.max(), kt_s.max()) * max(np.abs(x0).max(initial=0.0), np.abs(u_p).max())

    JW = np.zeros((2 * nc, 2 * max_breaks))  # J_f K_0^-1 U of the cracks
    G = np.zeros((2 * max_breaks, 2 * max_breaks))  # U^T K_0^-1 U
    cracks = np.zeros(max_breaks, dtype=np.int64)
    state = np.zeros(max_breaks, dtype=np.int8)
    intact = np.ones(nc, dtype=bool)
    loads, multipliers, iterations = [], [], []
    best = (-np.inf, None)
    travel = 0.0  # the largest multiplier so far: the platen's travel under displacement control
    settled_all, bracketed = True, False
    capacitance = _Capacitance()
    for k in range(max_breaks + 1):
        B = cracks[:k]
        j0 = jumps0[B]
        settled, single, seen = False, False, {state[:k].tobytes()}
        Gk = G[: 2 * k, : 2 * k]
        for it in range(MAX_STATE_ITERATIONS):
            z = capacitance.inverse @ np.einsum("crs,cs->cr", capacitance.D, j0).reshape(-1)
            jB = j0 - (Gk @ z).reshape(k, 2)
            new = classify(jB, kn_s[B], kt_s[B], mu[B])
            changed = np.flatnonzero(new != state[:k])
            if changed.size == 0:
                settled = True
                break
            if single:  # change only the first crack that violates its state's law (Murty's least-index rule)
                changed = changed[:1]
            state[changed] = new[changed]
            blocks = _change(state[changed], kn_s[B][changed], kt_s[B][changed], mu[B][changed], residual)
            if changed.size > 8:
                capacitance.D[changed] = blocks
                capacitance.refresh(Gk)
            else:
                for i, block in zip(changed, blocks):
                    capacitance.change(Gk, i, block)
            key = state[:k].tobytes()
            if key in seen:  # a cycle: every crack at once, then one at a time, then give up (unsettled)
                if single:
                    break
                single, seen = True, set()
            seen.add(key)
        iterations.append(it + 1)
        if not settled:  # no state satisfies the crack law from here (a cycle): stop, the peak so far stands
            settled_all = False
            break
        jumps = jumps0 - (JW[:, : 2 * k] @ z).reshape(nc, 2)
        F = stiff * jumps
        F[B] = np.einsum("crs,cs->cr", contact_blocks(state[:k], kn_s[B], kt_s[B], mu[B], residual, np), jumps[B])
        reading = float(np.sum(rho * F))
        live = intact & breakable & (np.abs(F).max(axis=1) > round_off)
        lam_t, lam_s = failure_multipliers(F, tensile_s, cohesion_s, tan_phi, live, xp=np)
        lam = np.minimum(lam_t, lam_s)
        bond = int(np.argmin(lam))
        if not np.isfinite(lam[bond]) or k == max_breaks:
            break
        loads.append(lam[bond] * reading)
        multipliers.append(lam[bond])
        if lam[bond] >= travel:  # the platen moves on: the load rises from reading * travel to the break
            if reading * travel < (1.0 - past_peak) * best[0]:  # the last cascade ended this far below the peak
                bracketed = True
                break
            travel = lam[bond]
            if loads[-1] > best[0]:
                crack = np.zeros(nc, dtype=np.int8)
                crack[B] = state[:k]
                best = (loads[-1], (crack, bond, int(lam_s[bond] < lam_t[bond]), k))
        # else a snap-back: the bond breaks in the cascade at the travel reached
        # break the bond: its columns of J_f K_0^-1 U and of G, and its first state
        column = JW[:, 2 * k: 2 * k + 2] = asm.Jf @ solve(asm.Jf[2 * bond: 2 * bond + 2].toarray().T)
        rows = (2 * np.append(B, bond)[:, None] + np.arange(2)).reshape(-1)
        G[: 2 * k + 2, 2 * k: 2 * k + 2] = column[rows]
        G[2 * k: 2 * k + 2, : 2 * k] = G[: 2 * k, 2 * k: 2 * k + 2].T
        cracks[k] = bond
        state[k] = classify(jumps[bond][None], kn_s[[bond]], kt_s[[bond]], mu[[bond]])[0]
        intact[bond] = False
        capacitance.grow(G[: 2 * k + 2, : 2 * k + 2],
                         _change(state[k: k + 1], kn_s[[bond]], kt_s[[bond]], mu[[bond]], residual)[0])
    if best[1] is None:
        raise InvalidParameterError("no bond of the assembly reaches a limit under this loading (a rigid motion, "
                                    "or no breakable bond)")
    crack, bond, mode, breaks = best[1]
    return PeakState(crack, bond, mode, breaks, bracketed, settled_all, np.asarray(loads), np.asarray(multipliers),
                     np.asarray(iterations))


def contact_blocks(crack, kn, kt, mu, residual, xp=jnp):
    """The 2x2 contact stiffness ``(nc, 2, 2)`` of every contact in state ``crack``
    (intact: ``diag(k_n, k_t)``; cracks: the module docstring's table), in JAX or, with
    ``xp = numpy``, on the host (:func:`search`)."""
    closed = crack >= STICK
    sign = xp.where(crack == SLIP_POS, 1.0, xp.where(crack == SLIP_NEG, -1.0, 0.0))
    knn = xp.where((crack == INTACT) | closed, kn, residual * kn)
    ktt = xp.where((crack == INTACT) | (crack == STICK), kt, residual * kt)
    zero = xp.zeros_like(knn)
    return xp.stack([xp.stack([knn, zero], -1), xp.stack([-sign * mu * kn, ktt], -1)], -2)


def peak_solution(system, kn, kt, mu, crack, prescribed, load=None, residual: float = RESIDUAL,
                  method: str = "auto", symmetric: bool = False):
    """JAX: ``(U, F, reaction)`` (user units) of the assembly with its contacts in state
    ``crack`` under the unit loading: one sparse solve with the 2x2 contact stiffnesses of
    :func:`contact_blocks`. ``symmetric``: whether no crack slips (then CHOLMOD may solve
    it; otherwise KLU, the slip coupling being non-symmetric)."""
    # the solver's units and the scaled unit loading (its diagonal assembly is unused: XLA drops it)
    k_ref, _, _, f, u_presc = scaled_problem(system, spfc_params(system, kn, kt, load=load, prescribed=prescribed))
    K = contact_blocks(crack, kn, kt, mu, residual) * system.mask[:, None, None]
    values = system.pattern.assemble(jnp.einsum("cra,crs,csb->cab", system.b, K / k_ref, system.b))
    u, _ = constrained_solve(system.pattern, values, f, system.free, u_presc,
                             method if symmetric else "direct", symmetric=symmetric)
    U = u.reshape(system.n_bodies, system.dpb) * system.dof_scale()
    F = jnp.einsum("crs,cs->cr", K, system.jumps(U))
    reaction = jnp.where(system.free.reshape(U.shape), 0.0, system.generalised_forces(F))
    return U, F, reaction


def peak_load(system, kn, kt, tensile, cohesion, tan_phi, tan_phi_r, weights, prescribed, state, load=None,
              residual: float = RESIDUAL, method: str = "auto", symmetric: bool = False):
    """JAX: the load at the peak ``state`` (``crack, bond, mode``; :func:`search`): the
    reading of :func:`peak_solution` times the multiplier that brings ``bond`` to its limit
    in ``mode``. Differentiable in every law parameter (the state is locally constant)."""
    crack, bond, mode = state
    nc = system.n_contacts
    full = lambda v: jnp.broadcast_to(jnp.asarray(v, dtype=system.dtype), (nc,))  # noqa: E731
    kn, kt, tensile, cohesion, tan_phi, mu = map(full, (kn, kt, tensile, cohesion, tan_phi, tan_phi_r))
    _, F, reaction = peak_solution(system, kn, kt, mu, crack, prescribed, load, residual, method, symmetric)
    reading = jnp.sum(jnp.asarray(weights) * reaction)
    N, Q = F[bond, 0], F[bond, 1]
    lam = jnp.where(mode == 0, tensile[bond] / N, cohesion[bond] / (jnp.abs(Q) + N * tan_phi[bond]))
    return lam * reading


class PeakInfo(NamedTuple):
    """JAX arrays that :func:`brittle_strength` returns beside the peak: ``breaks`` before
    the peak, ``bracketed`` and ``settled``, the ``crack`` states at the peak
    (:class:`PeakState`), and per break searched
    the ``load`` and the load ``multiplier`` (the unit loading's scale: a platen's travel
    for a unit platen motion), ``NaN`` after the last."""

    breaks: jax.Array
    bracketed: jax.Array
    settled: jax.Array
    crack: jax.Array
    load: jax.Array
    multiplier: jax.Array


class _HostSystem(NamedTuple):
    """What :func:`search` reads of a system, as host arrays (one member of a batch)."""

    b: np.ndarray
    dofs: np.ndarray
    free: np.ndarray
    mask: np.ndarray
    length: float
    dpb: int
    n_dof: int


_searched: OrderedDict[tuple, PeakState] = OrderedDict()
SEARCH_CACHE = 64  # the searches of the last calls, by their inputs


def brittle_strength(system, weights, prescribed, kn, kt, tensile, cohesion, tan_phi, tan_phi_r, breakable=None,
                     load=None, residual: float = RESIDUAL, max_breaks: int = 400, symmetric: bool = False):
    """``(peak, info)``: the peak load of the brittle assembly (module docstring) as a pure
    JAX function of everything, law parameters and assembly alike: :func:`search` in a host
    callback (its integer outputs carry no gradient), then :func:`peak_load` at the state
    it found. ``jit``, ``grad`` and ``vmap`` over parameters see an ordinary function
    (stacked assemblies of one shape run under ``lax.map``: KLU batches one sparsity
    pattern only); ``info`` is a
    :class:`PeakInfo`. Arguments as :func:`search`; ``symmetric=True`` asserts that no
    crack slips (``tan_phi_r = 0``), so that CHOLMOD may solve the peak state."""
    nc = system.n_contacts
    law = tuple(jnp.broadcast_to(jnp.asarray(a, system.dtype), (nc,))
                for a in (kn, kt, tensile, cohesion, tan_phi, tan_phi_r))
    breakable = system.mask > 0 if breakable is None else jnp.asarray(breakable)
    load_arr = jnp.zeros((system.n_bodies, system.dpb), system.dtype) if load is None else jnp.asarray(load)

    def host(*arrays):
        arrays = tuple(np.asarray(a) for a in arrays)
        key = (system.length, residual, max_breaks) + tuple(hash(a.tobytes()) for a in arrays)
        with _factor_lock:
            s = _searched.get(key)
        if s is None:  # a value and its gradient at one point (a Jacobian, an LM step) search once
            b, dofs, free, mask, weights, prescribed, load, breakable, *law = arrays
            member = _HostSystem(b, dofs, free, mask, system.length, system.dpb, system.n_dof)
            s = search(member, *law, weights, prescribed, load, breakable, residual, max_breaks)
            with _factor_lock:
                _searched[key] = s
                while len(_searched) > SEARCH_CACHE:
                    _searched.popitem(last=False)
        history = np.full((2, max_breaks), np.nan)
        history[0, : s.loads.size], history[1, : s.loads.size] = s.loads, s.multipliers
        return (s.crack.astype(np.int32), np.int32(s.bond), np.int32(s.mode), np.int32(s.breaks),
                np.bool_(s.bracketed), np.bool_(s.settled), history.astype(system.dtype))

    shapes = (jax.ShapeDtypeStruct((nc,), jnp.int32),) + tuple(jax.ShapeDtypeStruct((), t) for t in (
        jnp.int32, jnp.int32, jnp.int32, jnp.bool_, jnp.bool_)) + (jax.ShapeDtypeStruct((2, max_breaks), system.dtype),)
    arrays = (system.b, system.dofs, system.free, system.mask, weights, prescribed, load_arr, breakable)
    crack, bond, mode, breaks, bracketed, settled, history = jax.pure_callback(
        host, shapes, *jax.lax.stop_gradient(arrays + law), vmap_method="sequential")
    peak = peak_load(system, *law, weights, prescribed, (crack, bond, mode), load, residual, symmetric=symmetric)
    return peak, PeakInfo(breaks, bracketed, settled, crack, history[0], history[1])
