"""Sequentially linear analysis (SLA) of a brittle bonded SPFC assembly.

With brittle bonds (hard tension cut-off and Mohr-Coulomb limit, no softening) the
load path of a linear spring network is a sequence of linear solves: under the unit
loading (prescribed motion and/or forces) solve the assembly, scale the load by the
smallest multiplier ``lambda`` that brings one intact bond to its limit::

    tension:  lambda N = N+                       (N > 0, tension positive)
    shear:    lambda (|Q| + N tan phi) = c        (the Mohr-Coulomb line of eq. 20/21)

record ``lambda`` times the unit load reading, break that bond and solve again (the
saw-tooth method of lattice fracture models: Herrmann, Hansen & Roux; Rots'
sequentially linear analysis). The peak of the recorded loads is the strength of the
hard brittle law *exactly*: there is no increment size to choose, and the first entry is the first-crack load (the weakest-link functional).

A broken bond is open: it keeps ``residual`` of both springs in tension (so that the
assembly stays regular) and acts as a frictionless unilateral contact, its full normal
spring carrying compression. Which open bonds are closed is found by an active-set
iteration in every step; without gaps or prestress the problem stays positively
homogeneous, so the closed set found under the unit loading holds for every multiplier
and the analysis stays exact. Every step is one or a few
:func:`jaxdem.solve.solve_static`, so the recorded loads are differentiable in the
stiffnesses and the strengths (piecewise: the break sequence is locally constant), and
the whole run is a ``lax.scan`` of fixed length: one compilation serves every strength
field of the assembly.

Two ways to solve after a break (``update``):

- ``"low_rank"`` (default): the assembly with ``k`` broken bonds is the intact one plus a
  rank-``2k`` change ``U D U^T`` (``U`` the broken bonds' jump operators, ``D`` their
  stiffness changes), so by the Woodbury identity

      u = u_0 - W (I + D G)^{-1} D j_0,    W = K_0^{-1} U,  G = U^T W,

  with ``u_0`` the intact solution and ``j_0`` the broken bonds' jumps in it. ``K_0`` is
  factorised once per assembly (shared by every realisation of a study: it does not
  depend on the strengths), every break adds two back-substitutions for its columns of
  ``W``, and every closed-set iteration is a dense ``2k x 2k`` solve.
- ``"refactor"``: assemble and solve the damaged assembly anew at every iteration (the
  reference the low-rank path is tested against).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from jaxdem.contact.bond import check_law_values
from jaxdem.linalg.linear import linear_solve
from jaxdem.models.spfc import spfc_params
from jaxdem.solve.static import StaticSolution, constrained_solve, reduce_to_free, scaled_problem, solve_static

MAX_ACTIVE_SET = 30  # closed-set iterations per break


class SequentialResult(eqx.Module):
    """Per break ``s`` (``steps`` of them): ``load[s]`` the load reading at which bond
    ``broken[s]`` reached its limit in ``mode[s]`` (0 tension, 1 shear; -1 once nothing
    is left to break, with ``load`` 0); ``settled[s]`` whether the closed set of the open
    bonds converged; ``residual[s]`` the relative equilibrium residual of the solution
    (free-DOF imbalance over the reactions); ``intact`` the bonds left after the last
    break."""

    load: Float[Array, " steps"]
    broken: Int[Array, " steps"]
    mode: Int[Array, " steps"]
    settled: Bool[Array, " steps"]
    residual: Float[Array, " steps"]
    intact: Bool[Array, " nc"]

    @property
    def peak(self):
        """The largest load of the sequence: the strength of the brittle assembly."""
        return jnp.max(self.load)

    @property
    def peak_step(self):
        return jnp.argmax(self.load)

    @property
    def first_break_load(self):
        """The load reading at the first break."""
        return self.load[0]


def failure_multipliers(force, tensile, cohesion, tan_phi, intact, xp=jnp):
    """Per bond, the load multiplier that brings ``force`` ``(nc, 2)`` (``N, Q`` under the
    unit loading) to the tensile and to the shear limit (``inf`` where it never does, or
    the bond is not ``intact``): the brittle bond law's failure rule, for JAX (``xp=jnp``)
    and for the host searches (``xp=numpy``)."""
    N, Q = force[:, 0], force[:, 1]
    in_tension = intact & (N > 0)
    lam_t = xp.where(in_tension, tensile / xp.where(in_tension, N, 1.0), xp.inf)
    demand = xp.abs(Q) + N * tan_phi
    shears = intact & (demand > 0)
    lam_s = xp.where(shears, cohesion / xp.where(shears, demand, 1.0), xp.inf)
    return lam_t, lam_s


def sequentially_linear(system, kn, kt, tensile, cohesion, tan_phi, reading, steps: int,
                        load=None, prescribed=None, breakable: Bool[Array, " nc"] | None = None,
                        residual: float = 1e-6, update: str = "low_rank", flexibility=None,
                        method: str = "auto") -> SequentialResult:
    """Run ``steps`` breaks of the SLA (module docstring) on ``system``.

    **Arguments:**

    - `system`: an :class:`~jaxdem.models.SPFCSystem`.
    - `kn`, `kt`: spring stiffnesses, scalars or ``(nc,)``.
    - `tensile`, `cohesion`, `tan_phi`: bond strengths ``N+``, ``c`` and friction, scalars
      or ``(nc,)`` (a random field of :mod:`jaxdem.stochastic.fields`).
    - `reading`: ``StaticSolution -> scalar`` under the unit loading: the load a lab would
      read (a platen's reaction); it is scaled with each break's multiplier.
    - `steps`: number of breaks (static); choose it past the peak (``peak_step < steps - 1``).
    - `load`, `prescribed`: the unit loading (``spfc_params`` arguments).
    - `breakable`: ``(nc,)`` mask of the bonds that may break (default: every contact).
    - `residual`: stiffness fraction an open bond keeps, so that the assembly stays regular.
    - `update`: ``"low_rank"`` or ``"refactor"`` (module docstring).
    - `flexibility`: for ``"low_rank"``, the :func:`flexibility_matrix` of ``system`` at
      these ``kn, kt`` (faster breaks), or ``None`` (two back-substitutions per break).
    - `method`: linear solver (:func:`~jaxdem.solve.linear_solve`).

    **Returns:** a :class:`SequentialResult`. Concrete non-finite or negative parameters
    raise :class:`~jaxdem.errors.InvalidParameterError`.
    """
    check_law_values(kn=kn, kt=kt, tensile=tensile, cohesion=cohesion, tan_phi=tan_phi, residual=residual)
    if update not in ("low_rank", "refactor"):
        raise ValueError(f"unknown update {update!r}; use 'low_rank' or 'refactor'")
    nc = system.n_contacts
    full = lambda v: jnp.broadcast_to(jnp.asarray(v, dtype=system.dtype), (nc,))  # noqa: E731
    kn, kt, tensile, cohesion, tan_phi = map(full, (kn, kt, tensile, cohesion, tan_phi))
    breakable = (system.mask > 0) if breakable is None else jnp.asarray(breakable) & (system.mask > 0)
    params = spfc_params(system, kn, kt, load=load, prescribed=prescribed)

    def effective(intact, closed):
        return params.kn * jnp.where(intact | closed, 1.0, residual), params.kt * jnp.where(intact, 1.0, residual)

    solver = (_LowRank(system, params, effective, steps, residual, method, flexibility) if update == "low_rank"
              else _Refactor(system, params, effective, method))

    def step(carry, index):
        intact = carry[0]
        (sol, rel), settled = _closed_set(solver, carry)
        lam_t, lam_s = failure_multipliers(sol.contact_force, tensile, cohesion, tan_phi, intact & breakable)
        lam_b = jnp.minimum(lam_t, lam_s)
        bond = jnp.argmin(lam_b)
        done = ~jnp.isfinite(lam_b[bond])
        mode = jnp.where(done, -1, (lam_s[bond] < lam_t[bond]).astype(jnp.int32))
        carry = solver.broken(carry, bond, done, index)
        return carry, (jnp.where(done, 0.0, lam_b[bond]) * reading(sol), bond, mode, settled, rel)

    carry, (loads, broken, modes, settled, rel) = jax.lax.scan(step, solver.start(), jnp.arange(steps))
    return SequentialResult(loads, broken, modes, settled, rel, carry[0])


def flexibility_matrix(system, kn, kt, method: str = "auto"):
    """The dense inverse ``(n_dof, n_dof)`` of the intact, supported assembly in the
    scaled units of the low-rank update (``n_dof^2`` floats: 330 MB for 2 000 disks).
    Computed once per specimen and passed to every :func:`sequentially_linear` run, it
    turns each break's two back-substitutions into a gather of the bond's columns."""
    values = scaled_problem(system, spfc_params(system, kn, kt)).values
    reduced = reduce_to_free(system.pattern, values, system.free)
    return _solve_columns(system, reduced, jnp.eye(system.n_dof, dtype=system.dtype), method)


def _solve_columns(system, reduced, columns, method):
    """``K_0^-1 columns`` for the supported intact matrix ``reduced``, column by column
    (one host call for all of them with the CHOLMOD backend)."""
    return jax.vmap(lambda c: linear_solve(system.pattern, reduced, c, method), in_axes=1, out_axes=1)(columns)


def _closed_set(solver, carry):
    """The solution with the open bonds in compression closed (an active-set iteration).
    The closed set is found without gradients (it is piecewise constant); one more
    solution with it carries them."""
    frozen = jax.lax.stop_gradient(carry)

    def body(c):
        closed, _, it = c
        now = solver.compressed(frozen, closed)
        return now, jnp.any(now != closed), it + 1

    first = solver.compressed(frozen, jnp.zeros_like(carry[0]))
    closed, changed, _ = jax.lax.while_loop(lambda c: c[1] & (c[2] < MAX_ACTIVE_SET), body,
                                            (first, jnp.any(first), 0))
    return solver.solve(carry, closed), ~changed


def _solution(system, params, k_eff, U):
    """``(StaticSolution, relative residual)`` of displacements ``U`` (user units) of the
    assembly with springs ``k_eff``."""
    F = system.contact_forces(U, eqx.tree_at(lambda p: (p.kn, p.kt), params, k_eff))
    imbalance = system.generalised_forces(F) - system.external_forces(params)
    fixed = ~system.free.reshape(U.shape)
    reaction = jnp.where(fixed, imbalance, 0.0)
    rel = jnp.linalg.norm(jnp.where(fixed, 0.0, imbalance)) / jnp.maximum(jnp.linalg.norm(reaction), 1e-300)
    return StaticSolution(U, F, reaction, rel), rel


class _Refactor:
    """Solve the damaged assembly anew (``solve_static``)."""

    def __init__(self, system, params, effective, method):
        self.system, self.params, self.effective, self.method = system, params, effective, method

    def start(self):
        return (jnp.ones(self.system.n_contacts, dtype=bool),)

    def solve(self, carry, closed):
        k_eff = self.effective(carry[0], closed)
        sol = solve_static(self.system, eqx.tree_at(lambda p: (p.kn, p.kt), self.params, k_eff), method=self.method)
        return _solution(self.system, self.params, k_eff, sol.displacement)

    def compressed(self, carry, closed):
        """The open bonds in compression when ``closed`` are closed."""
        sol, _ = self.solve(carry, closed)
        return ~carry[0] & (self.system.jumps(jax.lax.stop_gradient(sol.displacement))[:, 0] < 0)

    def broken(self, carry, bond, done, step):
        return (carry[0].at[bond].set(carry[0][bond] & done),)


class _LowRank:
    """Woodbury updates of the intact assembly (module docstring). Carry: ``intact``,
    ``slots`` (the broken bonds in order, ``-1`` unused), ``W`` ``(n, 2 steps)``, ``G``."""

    def __init__(self, system, params, effective, steps, residual, method, flexibility):
        self.system, self.params, self.effective = system, params, effective
        self.steps, self.residual, self.method, self.flexibility = steps, residual, method, flexibility
        problem = scaled_problem(system, params)
        self.k_ref = problem.k_ref
        self.x0, _ = constrained_solve(system.pattern, problem.values, problem.load, system.free, problem.u_presc,
                                       method)
        self.reduced = reduce_to_free(system.pattern, problem.values, system.free)

    def start(self):
        n, r = self.system.n_dof, 2 * self.steps
        return (jnp.ones(self.system.n_contacts, dtype=bool), jnp.full((self.steps,), -1, dtype=jnp.int32),
                jnp.zeros((n, r), dtype=self.system.dtype), jnp.zeros((r, r), dtype=self.system.dtype))

    def _jumps(self, slots, v):
        """Scaled jumps ``(2 steps,)`` of the slotted bonds for scaled DOFs ``v`` ``(n,)``."""
        b = self.system.b[jnp.maximum(slots, 0)]
        return jnp.einsum("sra,sa->sr", b, v[self.system.dofs[jnp.maximum(slots, 0)]]).reshape(-1)

    def _correction(self, carry, closed, params, x0):
        """``(y, j0)``: the Woodbury coefficients of the broken bonds and their jumps in the
        intact solution (module docstring)."""
        _, slots, _, G = carry
        bond = jnp.maximum(slots, 0)
        d = jnp.stack([jnp.where(closed[bond], 0.0, params.kn[bond]), params.kt[bond]], axis=1)
        d = jnp.where((slots >= 0)[:, None], (self.residual - 1.0) * d / self.k_ref, 0.0).reshape(-1)
        j0 = self._jumps(slots, x0)
        return jnp.linalg.solve(jnp.eye(d.size, dtype=d.dtype) + d[:, None] * G, d * j0), j0

    def compressed(self, carry, closed):
        """The open bonds in compression when ``closed`` are closed: their jumps are
        ``j0 - G y``, so each iteration is a dense ``2 steps`` solve."""
        y, j0 = self._correction(carry, closed, *jax.lax.stop_gradient((self.params, self.x0)))
        _, slots, _, G = carry
        normal = (j0 - G @ y).reshape(-1, 2)[:, 0]
        hit = (slots >= 0) & (normal < 0)
        return jnp.zeros_like(closed).at[jnp.where(hit, slots, closed.shape[0])].set(True, mode="drop")

    def solve(self, carry, closed):
        intact, _, W, _ = carry
        y, _ = self._correction(carry, closed, self.params, self.x0)
        x = self.x0 - W @ y
        U = x.reshape(self.system.n_bodies, self.system.dpb) * self.system.dof_scale()
        return _solution(self.system, self.params, self.effective(intact, closed), U)

    def broken(self, carry, bond, done, step):
        """Slot ``step`` takes ``bond`` (nothing once ``done``): its columns of ``W`` and
        its row and column of ``G`` are written in place."""
        intact, slots, W, G = carry
        system = self.system
        dofs, b = system.dofs[bond], system.b[bond]
        if self.flexibility is None:
            columns = jnp.zeros((system.n_dof, 2), dtype=system.dtype).at[dofs].add(b.T)
            columns = jnp.where(system.free[:, None], columns, 0.0)
            new = _solve_columns(system, self.reduced, columns, self.method)
        else:  # K0^-1 P_f B^T from the flexibility's columns of the bond's DOFs
            new = self.flexibility[:, dofs] @ (jnp.where(system.free[dofs], 1.0, 0.0)[:, None] * b.T)
        new = jnp.where(done, 0.0, new)
        slots = slots.at[step].set(jnp.where(done, -1, bond).astype(slots.dtype))
        block = jax.vmap(lambda v: self._jumps(slots, v), in_axes=1, out_axes=1)(new)  # (2 steps, 2)
        block = jnp.where(jnp.repeat(slots >= 0, 2)[:, None], block, 0.0)
        G = jax.lax.dynamic_update_slice(G, block, (0, 2 * step))
        G = jax.lax.dynamic_update_slice(G, block.T, (2 * step, 0))
        return (intact.at[bond].set(intact[bond] & done), slots, jax.lax.dynamic_update_slice(W, new, (0, 2 * step)), G)
