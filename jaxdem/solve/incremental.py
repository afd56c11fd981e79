"""Quasi-static incremental runs with contact laws that have history (SPFC).

A run is a :class:`LoadPath`: per increment, the point loads and the values of the
prescribed DOFs (displacement control moves platens or disks). Each increment
solves the nonlinear equilibrium (eq. 19 with the forces of a contact law)

    R(U) = B^T F(B U; history) - f_ext = 0   on the free DOFs,

from the previous state, then updates the history (damage, slip) at the
converged state; :func:`jax.lax.scan` chains the increments.

Two solvers:

- ``"newton"`` (smoothed laws, differentiable): Newton's method on the sparse
  consistent tangent ``sum_c B_c^T (dF/dDelta)_c B_c`` (non-symmetric with
  friction: KLU), with a backtracking line search on ``|R|``. The increment is a
  ``jax.custom_vjp``: its gradient is the implicit-function adjoint, one
  transposed solve with the converged tangent, never the unrolled iterations.
- ``"secant"`` (the paper's method, for the hard laws): solve with the secant
  stiffness ``F / Delta`` of every spring, over-relaxed by ``omega``; springs cut
  during the iterations stay cut (the failure index only grows), which is the
  paper's gradual removal. Not differentiated (the hard law has no useful
  gradient); its outputs carry ``stop_gradient``.

Loss of equilibrium (load control past the peak, snap-back) shows as an
increment that does not converge: the run keeps the last converged state for
all later increments, and :class:`IncrementalResult` reports ``converged`` per
increment, the first failed increment and the peak load, never NaN.

Units: the solve runs in units of the mean disk radius and ``k_ref`` (mean
``k_n``), as the linear solve does.
"""

from __future__ import annotations

from functools import partial

import equinox as eqx
import jax
import numpy as np
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from ..contact.bond import BondParams, ContactState, bond_law
from .linear import linear_solve
from .static import constrained_solve

LINE_SEARCH = 2.0 ** -np.arange(8.0)  # step lengths tried by Newton's line search


class LoadPath(eqx.Module):
    """Per increment: ``load`` and ``prescribed`` values, each ``(n_steps, n_bodies, dpb)``."""

    load: Float[Array, "steps nb dpb"]
    prescribed: Float[Array, "steps nb dpb"]


class IncrementalResult(eqx.Module):
    """Per increment: body DOFs ``U``, contact ``force`` ``(N, Q)``, support
    ``reaction``, intact fraction of every bond, ``converged``, ``iterations`` and
    the final relative ``residual``."""

    U: Float[Array, "steps nb dpb"]
    force: Float[Array, "steps nc 2"]
    reaction: Float[Array, "steps nb dpb"]
    intact: Float[Array, "steps nc"]
    state: ContactState
    converged: Bool[Array, " steps"]
    iterations: Int[Array, " steps"]
    residual: Float[Array, " steps"]

    def failed_at(self) -> int:
        """The first increment that lost equilibrium, ``-1`` if none (host)."""
        import numpy as np

        bad = np.flatnonzero(~np.asarray(self.converged))
        return int(bad[0]) if bad.size else -1


def _scales(system, bond: BondParams):
    k_ref = jnp.sum(bond.kn * system.mask) / jnp.maximum(jnp.sum(system.mask), 1.0)
    force_unit = k_ref * system.length * jnp.array([1.0, 1.0, system.length][: system.dpb], dtype=system.dtype)
    return k_ref, force_unit


def _forces(system, u, state, law):
    """Scaled contact forces and new state for scaled DOFs ``u``."""
    jump = jnp.einsum("cra,ca->cr", system.b, u[system.dofs])
    F, new = bond_law(jump, state, law)
    return F * system.mask[:, None], new


def _residual(system, u, state, law, f):
    F, _ = _forces(system, u, state, law)
    per_dof = jnp.einsum("cra,cr->ca", system.b, F)
    return jax.ops.segment_sum(per_dof.reshape(-1), system.dofs.reshape(-1), num_segments=system.n_dof) - f


def _relative(system, r, f, u):
    """``|R|`` on the free DOFs against the loads and reactions it balances, and the
    forces ``k_ref |u|`` the motion would cause elastically (in scaled units ``k_ref = 1``;
    this keeps the measure meaningful when every spring is cut)."""
    scale = jnp.linalg.norm(f) + jnp.linalg.norm(jnp.where(system.free, 0.0, r + f)) + jnp.linalg.norm(u)
    return _norm_free(system, r) / (scale + 1e-30)


def _tangent(system, u, state, law):
    jump = jnp.einsum("cra,ca->cr", system.b, u[system.dofs])
    D = jax.vmap(jax.jacfwd(lambda j, s, p: bond_law(j, s, p)[0]), in_axes=(0, 0, 0))(
        jump, state, _per_contact(law))
    D = D * system.mask[:, None, None]
    return system.pattern.assemble(jnp.einsum("cra,crs,csb->cab", system.b, D, system.b))


def _per_contact(law: BondParams):
    """``law`` with scalars broadcast so that ``vmap`` runs over contacts."""
    n = law.kn.shape[0]
    return jax.tree_util.tree_map(lambda v: jnp.broadcast_to(v, (n,)), law)


def _reduced(system, values):
    free = system.free
    keep = free[system.pattern.rows] & free[system.pattern.cols]
    pivot = jnp.zeros_like(values).at[system.pattern.diag].set(jnp.where(free, 0.0, 1.0))
    return jnp.where(keep, values, 0.0) + pivot


def _norm_free(system, r):
    return jnp.linalg.norm(jnp.where(system.free, r, 0.0))


def _newton(system, tol, max_iter, u0, state, law, f):
    """Newton with line search from ``u0`` (prescribed entries already set)."""

    def body(carry):
        u, _, it = carry
        r = _residual(system, u, state, law, f)
        values = _reduced(system, _tangent(system, u, state, law))
        du = linear_solve(system.pattern, values, jnp.where(system.free, -r, 0.0), "direct", symmetric=False)
        trial = jax.vmap(lambda a: _norm_free(system, _residual(system, u + a * du, state, law, f)))(LINE_SEARCH)
        u = u + jnp.asarray(LINE_SEARCH)[jnp.argmin(trial)] * du
        return u, _relative(system, _residual(system, u, state, law, f), f, u), it + 1

    def cond(carry):
        _, res, it = carry
        return (res > tol) & (it < max_iter) & jnp.isfinite(res)

    r0 = _relative(system, _residual(system, u0, state, law, f), f, u0)
    u, res, it = jax.lax.while_loop(cond, body, (u0, r0, 0))
    return u, res, it


def _increment(system, tol, max_iter):
    """The Newton increment as a function with an implicit (adjoint) gradient."""

    @jax.custom_vjp
    def solve(u0, state, law, f):
        return _newton(system, tol, max_iter, u0, state, law, f)

    def fwd(u0, state, law, f):
        out = _newton(system, tol, max_iter, u0, state, law, f)
        return out, (out[0], u0, state, law, f)

    def bwd(saved, cotangent):
        u, u0, state, law, f = saved
        u_bar = jnp.where(system.free, cotangent[0], 0.0)
        values = _reduced(system, _tangent(system, u, state, law))
        lam = linear_solve(system.pattern, values, u_bar, "direct", symmetric=False, transpose=True)
        # the prescribed entries of u equal those of u0: their cotangent passes straight through
        u0_bar = jnp.where(system.free, 0.0, cotangent[0])
        _, vjp = jax.vjp(lambda s, p, g: jnp.where(system.free, _residual(system, u, s, p, g), 0.0), state, law, f)
        s_bar, law_bar, f_bar = vjp(-lam)
        # u's prescribed entries also enter R: the adjoint carries them into u0
        _, vjp_u = jax.vjp(lambda v: jnp.where(system.free, _residual(system, v, state, law, f), 0.0), u)
        u0_bar = u0_bar + jnp.where(system.free, 0.0, vjp_u(-lam)[0])
        return u0_bar, s_bar, law_bar, f_bar

    solve.defvjp(fwd, bwd)
    return solve


def _secant(system, tol, max_iter, omega, u0, state, law, f):
    """The paper's secant iteration with gradual removal (module docstring)."""
    k_diag = jnp.stack([law.kn, law.kt], axis=1) * jnp.ones((system.n_contacts, 2))

    def iterate(carry):
        u, kappa, _, it = carry
        trial = ContactState(kappa, state.slip)
        F, new = _forces(system, u, trial, law)
        jump = jnp.einsum("cra,ca->cr", system.b, u[system.dofs])
        plastic = jnp.stack([jnp.zeros_like(state.slip), state.slip], axis=1)
        # secant stiffness of each spring, about its plastic offset
        opening = jump - plastic
        ok = jnp.abs(opening) > 1e-14
        secant = jnp.where(ok, F / jnp.where(ok, opening, 1.0), k_diag)
        blocks = jnp.einsum("cra,cr,crb->cab", system.b, secant * system.mask[:, None], system.b)
        # forces of the plastic offsets move to the right-hand side
        offset = jnp.einsum("cra,cr->ca", system.b, secant * plastic * system.mask[:, None])
        rhs = f + jax.ops.segment_sum(offset.reshape(-1), system.dofs.reshape(-1), num_segments=system.n_dof)
        target, _ = constrained_solve(system.pattern, system.pattern.assemble(blocks), rhs, system.free,
                                      jnp.where(system.free, 0.0, u),
                                      "direct", symmetric=False)
        u_new = jnp.where(system.free, u + omega * (target - u), u)
        kappa = jnp.maximum(kappa, new.kappa)
        res = _relative(system, _residual(system, u_new, ContactState(kappa, state.slip), law, f), f, u_new)
        return u_new, kappa, res, it + 1

    def cond(carry):
        _, _, res, it = carry
        return (res > tol) & (it < max_iter) & jnp.isfinite(res)

    u, kappa, res, it = jax.lax.while_loop(cond, iterate, (u0, state.kappa, jnp.asarray(1e30, u0.dtype), 0))
    return u, res, it, ContactState(kappa, state.slip)


def run_increments(system, law: BondParams, path: LoadPath, solver: str = "newton", tol: float = 1e-10,
                   max_iter: int = 50, omega: float = 1.0, state: ContactState | None = None) -> IncrementalResult:
    """Run ``path`` on the SPFC ``system`` with the contact ``law`` (module docstring).

    **Arguments:**

    - `system`: from :func:`jaxdem.models.spfc_system`; its prescribed DOFs follow
      ``path.prescribed``.
    - `law`: :class:`~jaxdem.contact.BondParams` (user units).
    - `path`: the :class:`LoadPath`.
    - `solver`: ``"newton"`` (smoothed laws, differentiable) or ``"secant"`` (hard laws).
    - `tol`: relative residual per increment; `max_iter`: iterations per increment
      (Newton; the secant iteration gets ten times as many); `omega`: secant
      over-relaxation.
    - `state`: initial history (default: intact, no slip).

    **Returns:** an :class:`IncrementalResult`. Pure and jittable.
    """
    if solver not in ("newton", "secant"):
        raise ValueError(f"solver must be 'newton' or 'secant', got {solver!r}")
    k_ref, force_unit = _scales(system, law)
    scaled = law.scaled(k_ref * system.length, system.length)
    state = ContactState.fresh(system.n_contacts, system.dtype) if state is None else state
    state = ContactState(state.kappa, state.slip / system.length)
    dof_scale = system.dof_scale()
    newton = _increment(system, tol, max_iter)

    def step(carry, x):
        u, st, ok_so_far = carry
        load, presc = x
        f = (load / force_unit).reshape(-1)
        u0 = jnp.where(system.free, u, (presc / dof_scale).reshape(-1))
        if solver == "newton":
            u1, res, it = newton(u0, st, scaled, f)
            during = st
        else:  # springs cut during the iterations stay cut
            u1, res, it, during = jax.lax.stop_gradient(
                _secant(system, tol, 10 * max_iter, omega, u0, st, scaled, f))
        ok = ok_so_far & (res <= tol) & jnp.all(jnp.isfinite(u1))
        u_out = jnp.where(ok, u1, u)
        during = jax.tree_util.tree_map(lambda a, b: jnp.where(ok, a, b), during, st)
        F, st1 = _forces(system, u_out, during, scaled)
        st_out = jax.tree_util.tree_map(lambda a, b: jnp.where(ok, a, b), st1, st)
        r = _residual(system, u_out, during, scaled, f)
        reaction = jnp.where(system.free, 0.0, r + f).reshape(system.n_bodies, system.dpb) * force_unit
        out = (u_out.reshape(system.n_bodies, system.dpb) * dof_scale, F * k_ref * system.length, reaction,
               _intact(st_out, scaled), ok, it, res)
        return (u_out, st_out, ok), out

    u_start = jnp.zeros(system.n_dof, system.dtype)
    (_, final, _), (U, F, reaction, intact, ok, it, res) = jax.lax.scan(
        step, (u_start, state, jnp.array(True)), (path.load, path.prescribed))
    final = ContactState(final.kappa, final.slip * system.length)
    return IncrementalResult(U, F, reaction, intact, final, ok, it, res)


def _intact(state, law):
    from ..contact.bond import intact_fraction

    return intact_fraction(state.kappa, law.width)
