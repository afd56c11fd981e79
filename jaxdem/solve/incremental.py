"""Quasi-static incremental runs with contact laws that have history (SPFC and FHEM).

A run is a :class:`LoadPath`: per increment, the point loads and the values of the
prescribed DOFs (displacement control moves platens, disks or cell edges). Each
increment solves the nonlinear equilibrium

    R(u) = K_lin u + sum_c w_c B_c^T F(B_c u; history) - f_ext = 0   on the free DOFs,

with the contact jumps ``B_c u`` and weights ``w_c`` of a :class:`ContactModel`:
SPFC (eq. 19; ``B`` of eq. 17a, no linear part) or FHEM (the cells' stiffness as
``K_lin``, the interface springs of eq. 6 carrying the law's tractions, ``w`` the
edge length). Each increment starts from the previous state, solves, then updates
the history (damage, slip) at the converged state; :func:`jax.lax.scan` chains
the increments. Every increment starts from a tangent predictor
(:func:`_predict`); then one of two solvers:

- ``"newton"`` (smoothed laws, differentiable): Newton's method on the sparse
  consistent tangent ``sum_c B_c^T (dF/dDelta)_c B_c`` (non-symmetric with
  friction: KLU), with a backtracking line search on ``|R|``; where it stalls, the
  secant iteration below crosses the jump and Newton polishes. The increment is an
  ``equinox.filter_custom_vjp``: its gradient is the implicit-function adjoint, one
  transposed solve with the converged tangent, never the unrolled iterations.
- ``"secant"`` (the paper's method, for the hard laws): solve with the secant
  stiffness ``F / Delta`` of every spring, over-relaxed by ``omega``; springs cut
  during the iterations stay cut (the failure index only grows), which is the
  paper's gradual removal. Not differentiated (the hard law has no useful
  gradient); its outputs carry ``stop_gradient``.

Where both fail, a cascade of breaks or a frictional slide that has no nearby
equilibrium for Newton's tangent and makes the secant iteration cycle, ``relax``
steps of dynamic relaxation (:func:`_relax`: explicit damped dynamics to rest, as
PFC reaches a static state) can follow, then a Newton polish.

Loss of equilibrium (load control past the peak, snap-back, an assembly that has
fallen apart) shows as an increment that does not converge, or that balances
only through the residual stiffness of cut springs, which moves a free DOF by more
than ``MAX_INCREMENT`` (in mean radii or cell sides, or radians) in one increment, far outside the
small-displacement theory of eq. (17a): the run keeps the last converged state for all
later increments, and :class:`IncrementalResult` reports ``converged`` per
increment, the first failed increment and the peak reaction, never NaN.

Units: SPFC runs in units of the mean disk radius and ``k_ref`` (mean ``k_n``),
FHEM in units of ``a`` and ``E``, as the linear solves do.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float, Int

from jaxdem.contact.bond import BondParams, ContactState, bond_law
from jaxdem.errors import InvalidParameterError
from jaxdem.linalg.linear import linear_solve
from jaxdem.linalg.sparse import SparsePattern
from jaxdem.models.spfc import solver_units
from jaxdem.solve.static import constrained_solve, reduce_to_free

PAST_PEAK = 0.2  # a strength test's peak counts once its load has fallen this fraction below it
LINE_SEARCH = 2.0 ** -np.arange(8.0)  # step lengths tried by Newton's line search
FIRST_ATTEMPT = 12  # Newton iterations before the secant fallback takes over
MAX_INCREMENT = 0.1  # largest free-DOF change per increment (mean radii, radians): beyond it, a collapse
LOCAL_DAMPING = 0.7  # PFC's local damping of dynamic relaxation (force fraction against the velocity)
REGULARISER = 1e-10  # added to the free diagonal, relative to its largest entry


class ContactModel(eqx.Module):
    """The assembly seen by the incremental solver, in scaled units (build it with
    :func:`spfc_contact_model` or :func:`fhem_contact_model`).

    ``b`` ``(nc, 2, m)`` jump operators and ``dofs`` ``(nc, m)``; ``weight`` ``(nc,)``
    (0 on padding); ``linear`` values of the contact-free stiffness on ``pattern``
    (FHEM cells) or ``None``; ``dof_unit`` and ``force_unit`` ``(n_dof,)`` convert to
    user units, ``contact_unit`` the contact forces; ``shape`` of ``U``."""

    b: Float[Array, "nc 2 m"]
    dofs: Int[Array, "nc m"]
    weight: Float[Array, " nc"]
    free: Bool[Array, " ndof"]
    pattern: SparsePattern
    linear: Float[Array, " nnz"] | None
    dof_unit: Float[Array, " ndof"]
    force_unit: Float[Array, " ndof"]
    contact_unit: Float[Array, ""]
    length_unit: Float[Array, ""]
    f_const: Float[Array, " ndof"]
    eigen: Float[Array, "nc 2"] | None
    shape: tuple = eqx.field(static=True)

    @property
    def n_dof(self) -> int:
        return int(self.free.shape[0])

    @property
    def n_contacts(self) -> int:
        return int(self.weight.shape[0])


def spfc_contact_model(system, law: BondParams, eigen=None, body_force=None):
    """``(model, scaled law)`` of an SPFC system; units: mean radius and mean ``k_n``.
    Optional constant eigenforces ``eigen`` ``(nc, 2)`` (eq. 10-11, inside the law) and
    ``body_force`` (weight per area, as in SPFC) act in every increment."""
    if system.dtype != jnp.float64:
        raise InvalidParameterError("incremental runs are float64 only (the KLU backend)")
    k_ref, per_body = solver_units(law.kn, system.mask, system.length, system.dpb)
    force_unit = jnp.tile(per_body, system.n_bodies)
    f_const = jnp.zeros(system.n_dof)
    if body_force is not None:
        weight = jnp.zeros((system.n_bodies, system.dpb)).at[: system.n_disks, :2].add(
            system.disk_area[:, None] * jnp.asarray(body_force)[None, :])
        f_const = weight.reshape(-1) / force_unit
    model = ContactModel(system.b, system.dofs, system.mask, system.free, system.pattern, None,
                         jnp.tile(system.dof_scale(), system.n_bodies), force_unit, k_ref * system.length,
                         jnp.asarray(system.length), f_const,
                         None if eigen is None else jnp.asarray(eigen) / (k_ref * system.length),
                         (system.n_bodies, system.dpb))
    return model, law.scaled(k_ref * system.length, system.length)


def fhem_contact_model(system, params, law: BondParams):
    """``(model, scaled law)`` of an FHEM assembly whose interface springs follow ``law``
    (tractions: stiffness per length, strengths as stresses); units ``a`` and ``E``.
    The elastic cells form the linear part; body force and eigenstrain of ``params``
    load every increment (``params.load`` and the linear penalty ``params.alpha`` are
    not used: the path carries the loads, the law the springs). The law's
    ``residual`` is taken relative to the cells' stiffness ``E / a`` rather than to the
    penalty ``k_n``, which would leave a cut interface far too stiff."""
    if system.dtype != "float64":
        raise InvalidParameterError("incremental runs are float64 only (the KLU backend)")
    values = system.pattern.assemble(*system.cell_blocks(params), jnp.zeros((system.spring_dofs.shape[0], 4, 4)))
    eye = jnp.eye(2)
    b = jnp.einsum("crk,kl->crl", system.spring_frame, jnp.concatenate([-eye, eye], axis=1))
    n_dof = 2 * system.n_nodes
    f_const = system.nodal_loads(eqx.tree_at(lambda p: p.load, params, jnp.zeros_like(params.load)))
    model = ContactModel(b, system.spring_dofs, system.spring_length, system.free, system.pattern, values,
                         jnp.full(n_dof, system.a), jnp.full(n_dof, params.E * system.a), params.E,
                         jnp.asarray(system.a), f_const, None, (system.n_nodes, 2))
    scaled = law.scaled(params.E, system.a)  # tractions in units of E, jumps of a
    penalty = jnp.sum(scaled.kn * system.spring_length) / jnp.sum(system.spring_length)
    return model, eqx.tree_at(lambda p: p.residual, scaled, scaled.residual / penalty)


class LoadPath(eqx.Module):
    """Per increment: ``load`` and ``prescribed`` values, each ``(n_steps, *U.shape)``."""

    load: Float[Array, "steps ..."]
    prescribed: Float[Array, "steps ..."]


class IncrementalResult(eqx.Module):
    """Per increment: DOFs ``U``, contact ``force`` (``(N, Q)`` or interface tractions),
    support ``reaction``, intact fraction of every bond, ``converged``, ``iterations``
    and the final relative ``residual``. Increments after a loss of equilibrium or after
    the ``stop_after_drop`` rule of :func:`run_increments` are not attempted: they repeat
    the last state with ``converged`` false and zero ``iterations``."""

    U: Float[Array, "steps ..."]
    force: Float[Array, "steps nc 2"]
    reaction: Float[Array, "steps ..."]
    intact: Float[Array, "steps nc"]
    state: ContactState
    converged: Bool[Array, " steps"]
    iterations: Int[Array, " steps"]
    residual: Float[Array, " steps"]

    def peak_reaction(self, *index) -> float:
        """Largest ``|reaction[index]|`` (a sum when ``index`` selects several DOFs)
        over the converged increments (host)."""
        r = np.asarray(self.reaction)[(slice(None),) + index].reshape(self.reaction.shape[0], -1).sum(axis=1)
        r = np.abs(r)[np.asarray(self.converged)]
        return float(r.max()) if r.size else 0.0

    def failed_at(self) -> int:
        """The first increment that lost equilibrium, ``-1`` if none (host)."""
        bad = np.flatnonzero(~np.asarray(self.converged))
        return int(bad[0]) if bad.size else -1


def _jumps(model, u):
    return jnp.einsum("cra,ca->cr", model.b, u[model.dofs])


def _forces(model, u, state, law):
    """Scaled contact forces and new state for scaled DOFs ``u``."""
    F, new = bond_law(_jumps(model, u), state, law, model.eigen)
    return F * (model.weight > 0)[:, None], new


def _internal(model, u, F):
    """Internal forces ``K_lin u + sum_c w_c B_c^T F_c`` (scaled)."""
    per_dof = jnp.einsum("cra,cr->ca", model.b, F * model.weight[:, None])
    r = jax.ops.segment_sum(per_dof.reshape(-1), model.dofs.reshape(-1), num_segments=model.n_dof)
    return r if model.linear is None else r + model.pattern.matvec(model.linear, u)


def _residual(model, u, state, law, f):
    return _internal(model, u, _forces(model, u, state, law)[0]) - f


def _relative(model, r, f, u):
    """``|R|`` on the free DOFs against the loads and reactions it balances, and the
    forces ``k_ref |u|`` the motion would cause elastically (in scaled units ``k_ref = 1``;
    this keeps the measure meaningful when every spring is cut)."""
    scale = jnp.linalg.norm(f) + jnp.linalg.norm(jnp.where(model.free, 0.0, r + f)) + jnp.linalg.norm(u)
    return _norm_free(model, r) / (scale + 1e-30)


def _contact_blocks(model, D):
    """``w B^T D B`` per contact."""
    return jnp.einsum("cra,crs,csb->cab", model.b, D * model.weight[:, None, None], model.b)


def _assemble(model, blocks):
    """Contact blocks (the pattern's last group) plus the linear part."""
    values = model.pattern.assemble_group(len(model.pattern.slots) - 1, blocks)
    return values if model.linear is None else values + model.linear


def _tangent(model, u, state, law):
    D = jax.vmap(jax.jacfwd(lambda j, s, p, e: bond_law(j, s, p, e)[0]), in_axes=(0, 0, 0, 0))(
        _jumps(model, u), state, _per_contact(law), model.eigen)
    return _assemble(model, _contact_blocks(model, D))  # padding slots have weight 0
def _per_contact(law: BondParams):
    """``law`` with scalars broadcast so that ``vmap`` runs over contacts."""
    n = law.kn.shape[0]
    return jax.tree_util.tree_map(lambda v: jnp.broadcast_to(v, (n,)), law)


def _reduced(model, values):
    """Free-free block with unit pivots on prescribed DOFs, and a tiny diagonal shift
    (``REGULARISER``) so that a singular tangent at a limit point (a peak under load
    control) gives a failed increment, not a failed factorisation."""
    diag = jnp.abs(values[model.pattern.diag])
    shift = REGULARISER * jnp.max(jnp.where(model.free, diag, 0.0))
    return reduce_to_free(model.pattern, values, model.free, shift)


def _norm_free(model, r):
    return jnp.linalg.norm(jnp.where(model.free, r, 0.0))


def _tangent_method(linear: str) -> str:
    """The solver of the (non-symmetric) tangent systems for the secant solver ``linear``:
    AMG's GMRES with ``"amg"``, else KLU (CHOLMOD needs symmetry)."""
    return "amg" if linear == "amg" else "direct"


def _newton(model, tol, max_iter, u0, state, law, f, linear="direct"):
    """Newton with line search from ``u0`` (prescribed entries already set)."""

    def body(carry):
        u, r, _, it = carry
        values = _reduced(model, _tangent(model, u, state, law))
        du = linear_solve(model.pattern, values, jnp.where(model.free, -r, 0.0), _tangent_method(linear),
                          symmetric=False)
        trial = jax.vmap(lambda a: _norm_free(model, _residual(model, u + a * du, state, law, f)))(LINE_SEARCH)
        u = u + jnp.asarray(LINE_SEARCH)[jnp.argmin(trial)] * du
        r = _residual(model, u, state, law, f)
        return u, r, _relative(model, r, f, u), it + 1

    def cond(carry):
        _, _, res, it = carry
        return (res > tol) & (it < max_iter) & jnp.isfinite(res)

    r0 = _residual(model, u0, state, law, f)
    u, _, res, it = jax.lax.while_loop(cond, body, (u0, r0, _relative(model, r0, f, u0), 0))
    return u, res, it


def _newton_with_fallback(model, tol, max_iter, u0, state, law, f, linear="direct", relax=0):
    """Newton; where it stalls (a steep smoothed softening, w << increment), the secant
    iteration crosses the jump and Newton polishes its answer; where that fails too and
    ``relax > 0``, dynamic relaxation (:func:`_relax`, at most ``relax`` steps) crosses
    it, and Newton polishes again. ``(u, res, iterations, kappa)``: ``kappa`` is the
    damage the solution stands on, the increment's start but after a relaxation (whose
    cuts stay cut). The first attempt gets at most ``FIRST_ATTEMPT`` iterations:
    converging increments need 1-3."""
    u, res, it = _newton(model, tol, min(max_iter, FIRST_ATTEMPT), u0, state, law, f, linear)

    def fallback(_):
        across, _, n_secant, _ = _secant(model, tol, 10 * max_iter, 1.0, u0, state, law, f, linear)
        u2, res2, n_newton = _newton(model, tol, max_iter, across, state, law, f, linear)
        return _relaxed(Increment(model, u0, state, law, f), (u2, res2, it + n_secant + n_newton), tol=tol,
                        max_iter=max_iter, relax=relax, linear=linear)

    return jax.lax.cond(res <= tol, lambda _: (u, res, it, state.kappa), fallback, None)


class Increment(NamedTuple):
    """One increment's problem: the ``model``, the predictor ``u0`` (prescribed entries set),
    the history ``state`` at its start, the scaled ``law`` and the scaled loads ``f``."""

    model: ContactModel
    u0: Float[Array, " ndof"]
    state: ContactState
    law: BondParams
    f: Float[Array, " ndof"]


def _relaxed(increment: Increment, attempt, *, tol, max_iter, relax, linear):
    """``(u, res, it, kappa)``: the ``attempt`` ``(u, res, it)``, on the start's damage, where
    it converged or ``relax = 0``; else dynamic relaxation from the predictor
    (:func:`_relax`) and a Newton polish on the damage it reached."""
    model, u0, state, law, f = increment
    u, res, it = attempt
    if not relax:
        return u, res, it, state.kappa

    def relaxation(_):
        u_dr, _, n_dr, kappa = _relax(model, tol, relax, u0, state, law, f)
        reached = ContactState(kappa, state.slip)
        u_nt, res_nt, n_nt = _newton(model, tol, max_iter, u_dr, reached, law, f, linear)
        return u_nt, res_nt, it + n_dr + n_nt, kappa

    return jax.lax.cond(res <= tol, lambda _: (u, res, it, state.kappa), relaxation, None)


def _relax(model, tol, max_iter, u0, state, law, f):
    """Dynamic relaxation of one increment: the free DOFs move as fictitious masses under
    the out-of-balance forces ``-R(u)``, with the local non-viscous damping of PFC
    (:data:`LOCAL_DAMPING`), from ``u0`` until ``|R|`` meets ``tol`` (:func:`_relative`) or
    ``max_iter`` steps; ``(u, res, steps, kappa)``. Springs cut during the steps stay cut,
    as in the secant iteration's gradual removal (``kappa`` only grows; the slip is the
    increment's start): without that, a bond that a rebound brings back below its
    strength heals, and a cascade cycles without end (measured on a 120-disk rectangle:
    no convergence in 4e5 steps where this converges in 5e3). The price is the damage of
    the dynamic overshoot, which the static path would not reach: 5.8e-4 of the
    displacement in the softening increments of a smoothed two-bond chain. It needs no stiffness to be
    regular or descending: it crosses a local snap-back, a frictional slide or a
    mechanism (a slab splitting off a free face) dynamically, as an explicit DEM does,
    and comes to rest where they stop. Masses: half the absolute row sums of the intact
    elastic stiffness (Gershgorin), so that a unit time step is stable for every state
    the springs can reach, whose stiffness is at most the intact one."""
    k_diag = jnp.stack([law.kn, law.kt], axis=1) * jnp.ones((model.n_contacts, 2))
    elastic = _assemble(model, _contact_blocks(model, jax.vmap(jnp.diag)(k_diag)))
    rows = jax.ops.segment_sum(jnp.abs(elastic), model.pattern.rows, num_segments=model.n_dof)
    mass = jnp.where(rows > 0, 0.5 * rows, 1.0)

    def iterate(carry):  # the residual is that of `at`, the DOFs before this step's move
        _, u, v, kappa, _, it = carry
        F, new = _forces(model, u, ContactState(kappa, state.slip), law)
        r = _internal(model, u, F) - f
        push = jnp.where(model.free, -r, 0.0)
        v = v + (push - LOCAL_DAMPING * jnp.abs(push) * jnp.sign(v)) / mass
        return u, u + v, v, jnp.maximum(kappa, new.kappa), _relative(model, r, f, u), it + 1

    def cond(carry):
        *_, res, it = carry
        return (res > tol) & (it < max_iter) & jnp.isfinite(res)

    at, _, _, kappa, res, it = jax.lax.while_loop(
        cond, iterate, (u0, u0, jnp.zeros_like(u0), state.kappa, jnp.asarray(1e30, u0.dtype), 0))
    return at, res, it, kappa


def _on_reached(reached, state: ContactState) -> ContactState:
    """``state`` with the damage ``reached`` by a relaxation where it went further (else the
    start's, so that the gradient through the earlier history is kept)."""
    return ContactState(jnp.where(reached > state.kappa, reached, state.kappa), state.slip)


def _increment(tol, max_iter, linear="direct", relax=0):
    """The Newton increment ``(model, u0, state, law, f) -> (u, residual, iterations,
    kappa)`` (:func:`_newton_with_fallback`) with an implicit (adjoint) gradient: one
    transposed solve with the converged tangent, then the vector-Jacobian product of
    ``R`` with respect to the inputs (the model too: FHEM cell stiffnesses depend on
    ``nu``). Damage a relaxation reached enters as data, not differentiated."""

    @eqx.filter_custom_vjp
    def solve(inputs):
        return _newton_with_fallback(inputs[0], tol, max_iter, *inputs[1:], linear, relax)

    @solve.def_fwd
    def fwd(perturbed, inputs):
        out = _newton_with_fallback(inputs[0], tol, max_iter, *inputs[1:], linear, relax)
        return out, (out[0], out[3])

    @solve.def_bwd
    def bwd(saved, cotangent, perturbed, inputs):
        u, reached = saved
        model, u0, state, law, f = inputs
        u_cot = cotangent[0]
        u_bar = jnp.where(model.free, u_cot, 0.0)

        def on_reached(s):
            return _on_reached(reached, s)

        values = _reduced(model, _tangent(model, u, on_reached(state), law))
        lam = linear_solve(model.pattern, values, u_bar, _tangent_method(linear), symmetric=False, transpose=True)

        def residual(m, v, s, p, g):  # u's prescribed entries are u0's
            return jnp.where(m.free, _residual(m, jnp.where(m.free, u, v), on_reached(s), p, g), 0.0)

        _, vjp = eqx.filter_vjp(residual, model, u0, state, law, f)
        m_bar, u0_bar, s_bar, law_bar, f_bar = vjp(-lam)
        # the prescribed entries of u equal those of u0: their cotangent passes straight through
        u0_bar = u0_bar + jnp.where(model.free, 0.0, u_cot)
        return m_bar, u0_bar, s_bar, law_bar, f_bar

    return solve


def _predict(model, u, state, law, f, u0, linear="direct"):
    """Tangent predictor: from the converged ``u`` of the last increment, the linearised
    response to this increment's loads ``f`` and prescribed values (those of ``u0``).
    Starting Newton there (rather than at ``u`` with only the prescribed DOFs moved)
    keeps a displacement step from landing wholly on the springs next to the moved
    DOFs, which could cut the wrong bond.

    Only the free entries come from the linearisation, and the converged increment does
    not depend on where its Newton iteration started (its adjoint gives the start's free
    entries a zero cotangent), so they carry no gradient: :func:`jax.lax.stop_gradient`
    keeps the predictor's second derivatives of the law out of a differentiated program."""
    full = _tangent(model, u, state, law)
    step = jnp.where(model.free, 0.0, u0 - u)
    r = _residual(model, u, state, law, f) + model.pattern.matvec(full, step)
    du = linear_solve(model.pattern, _reduced(model, full), jnp.where(model.free, -r, 0.0), _tangent_method(linear),
                      symmetric=False)
    return jnp.where(model.free, jax.lax.stop_gradient(u + du), u0)


def _secant(model, tol, max_iter, omega, u0, state, law, f, linear="direct"):
    """The paper's secant iteration with gradual removal (module docstring); its secant
    stiffness is symmetric, so any linear solver serves (``linear``)."""
    k_diag = jnp.stack([law.kn, law.kt], axis=1) * jnp.ones((model.n_contacts, 2))

    def iterate(carry):
        u, kappa, _, it = carry
        trial = ContactState(kappa, state.slip)
        F, new = _forces(model, u, trial, law)
        jump = jnp.einsum("cra,ca->cr", model.b, u[model.dofs])
        plastic = jnp.stack([jnp.zeros_like(state.slip), state.slip], axis=1)
        # secant stiffness of each spring, about its plastic offset
        opening = jump - plastic
        ok = jnp.abs(opening) > 1e-14
        secant = jnp.where(ok, F / jnp.where(ok, opening, 1.0), k_diag)
        secant = secant * (model.weight > 0)[:, None]
        blocks = _contact_blocks(model, jax.vmap(jnp.diag)(secant))
        # forces of the plastic offsets move to the right-hand side
        offset = jnp.einsum("cra,cr->ca", model.b, secant * plastic * model.weight[:, None])
        rhs = f + jax.ops.segment_sum(offset.reshape(-1), model.dofs.reshape(-1), num_segments=model.n_dof)
        target, _ = constrained_solve(model.pattern, _assemble(model, blocks), rhs, model.free,
                                      jnp.where(model.free, 0.0, u),
                                      linear, symmetric=linear != "direct")
        u_new = jnp.where(model.free, u + omega * (target - u), u)
        kappa = jnp.maximum(kappa, new.kappa)
        res = _relative(model, _residual(model, u_new, ContactState(kappa, state.slip), law, f), f, u_new)
        return u_new, kappa, res, it + 1

    def cond(carry):
        _, _, res, it = carry
        return (res > tol) & (it < max_iter) & jnp.isfinite(res)

    u, kappa, res, it = jax.lax.while_loop(cond, iterate, (u0, state.kappa, jnp.asarray(1e30, u0.dtype), 0))
    return u, res, it, ContactState(kappa, state.slip)


def run_increments(model: ContactModel, law: BondParams, path: LoadPath, *, solver: str = "newton",
                   tol: float = 1e-10, max_iter: int = 50, omega: float = 1.0,
                   state: ContactState | None = None, stop_after_drop: float | None = None,
                   u_start=None, peak_start=0.0, direction=None, linear: str = "direct",
                   relax: int = 0,
                   max_increment: float | None = MAX_INCREMENT) -> IncrementalResult:
    """Run ``path`` on ``model`` with the contact ``law`` (module docstring).

    **Arguments:**

    - `model`, `law`: from :func:`spfc_contact_model` or :func:`fhem_contact_model`
      (the law scaled to the model's units).
    - `path`: the :class:`LoadPath` in user units; the prescribed DOFs of the
      system follow ``path.prescribed``.
    - `solver`: ``"newton"`` (smoothed laws, differentiable) or ``"secant"`` (hard laws).
    - `tol`: relative residual per increment; `max_iter`: iterations per increment
      (Newton; the secant iteration gets ten times as many); `omega`: secant
      over-relaxation.
    - `state`: initial history in user units (default: intact, no slip).
    - `u_start`: the DOFs ``U`` (user units, shape of ``U``) to start from (default 0);
      with `state` and `peak_start` it continues an earlier run, so a long path can run
      in chunks (:mod:`jaxdem.solve.chunked`).
    - `peak_start`: the largest support load so far, for `stop_after_drop`;
      `direction`: the prescribed motion it follows, flat over the DOFs (default: from
      the path, as below; a chunk passes the whole path's).
    - `linear`: the linear solver of the secant iterations (their secant stiffness is
      symmetric positive definite): ``"direct"`` (KLU, default), ``"cholesky"`` or
      ``"amg"`` (:func:`~jaxdem.solve.linear_solve`; AMG keeps one hierarchy across the
      iterations and increments while it serves). The tangent systems (the predictor,
      Newton and its adjoint; non-symmetric with friction) use GMRES on the same
      hierarchy with ``"amg"``, KLU otherwise.
    - `relax`: where Newton and the secant iteration both fail, at most this many steps
      of dynamic relaxation (:func:`_relax`), then a Newton polish; ``0`` (default): none.
    - `max_increment`: the largest change of a free DOF from the predictor in one
      increment (mean radii or cell sides, radians) beyond which a converged increment
      counts as a collapse (module docstring); ``None``: no such check, for a
      displacement-controlled test whose loose fragments (a slab split off a free face)
      may move away while the rest carries the load, and whose collapse shows as the
      drop of `stop_after_drop`.
    - `stop_after_drop`: stop once the supports' load has fallen by this fraction below
      its largest value so far (past the peak of a displacement-controlled test, where
      the rest of the path is not needed). The load is the reaction along the direction
      of the prescribed motion (``prescribed[-1] - prescribed[0]``; a platen's force),
      or the norm of the reactions if nothing moves.

    **Returns:** an :class:`IncrementalResult` in user units. Pure and jittable.
    """
    if solver not in ("newton", "secant"):
        raise ValueError(f"solver must be 'newton' or 'secant', got {solver!r}")
    nc = model.n_contacts
    state = ContactState.fresh(nc) if state is None else state
    state = ContactState(state.kappa, state.slip / model.length_unit)
    newton = _increment(tol, max_iter, linear, relax)
    # the support load that stop_after_drop follows: along the prescribed motion
    direction = jnp.where(model.free, 0.0, (path.prescribed[-1] - path.prescribed[0]).reshape(-1)
                          if direction is None else jnp.asarray(direction).reshape(-1))
    moving = jnp.linalg.norm(direction) > 0
    direction = direction / jnp.where(moving, jnp.linalg.norm(direction), 1.0)

    def solve(u0, st, f):
        """One increment's equilibrium from the predictor ``u0``: ``(u, residual, iterations, history during)``."""
        if solver == "newton":
            u1, res, it, reached = newton((model, u0, st, law, f))
            return u1, res, jnp.asarray(it, jnp.int32), _on_reached(jax.lax.stop_gradient(reached), st)
        # springs cut during the iterations stay cut
        u1, res, it, during = jax.lax.stop_gradient(_secant(model, tol, 10 * max_iter, omega, u0, st, law, f, linear))
        if relax:  # where the secant iteration cycles, dynamic relaxation from the predictor
            def relaxation():
                u2, res2, n, kappa = jax.lax.stop_gradient(_relax(model, tol, relax, u0, st, law, f))
                return u2, res2, it + n, ContactState(kappa, st.slip)

            u1, res, it, during = jax.lax.cond(res <= tol, lambda: (u1, res, it, during), relaxation)
        return u1, res, jnp.asarray(it, jnp.int32), during

    def after_failure(u0, st, f):  # equilibrium was lost: later increments are not attempted
        return u0, jnp.asarray(jnp.inf, u0.dtype), jnp.asarray(0, jnp.int32), st

    def step(carry, x):
        u, st, ok_so_far, peak = carry
        load, presc = x
        f = load.reshape(-1) / model.force_unit + model.f_const
        u0 = _predict(model, u, st, law, f, jnp.where(model.free, u, presc.reshape(-1) / model.dof_unit), linear)
        u1, res, it, during = jax.lax.cond(ok_so_far, solve, after_failure, u0, st, f)
        # a runaway increment (held only by the residual stiffness of cut springs) leaves
        # the small-displacement theory: the assembly has collapsed
        held = (True if max_increment is None
                else jnp.max(jnp.abs(jnp.where(model.free, u1 - u0, 0.0))) <= max_increment)
        ok = ok_so_far & (res <= tol) & jnp.all(jnp.isfinite(u1)) & held
        u_out = jnp.where(ok, u1, u)
        during = jax.tree_util.tree_map(lambda a, b: jnp.where(ok, a, b), during, st)
        F, st1 = _forces(model, u_out, during, law)
        st_out = jax.tree_util.tree_map(lambda a, b: jnp.where(ok, a, b), st1, st)
        internal = _internal(model, u_out, F)
        reaction = (jnp.where(model.free, 0.0, internal) * model.force_unit).reshape(model.shape)
        out = ((u_out * model.dof_unit).reshape(model.shape), F * model.contact_unit, reaction,
               law.intact(st_out.kappa), ok, it, res)
        if stop_after_drop is None:
            return (u_out, st_out, ok, peak), out
        load = jax.lax.stop_gradient(jnp.where(moving, jnp.abs(reaction.reshape(-1) @ direction),
                                               jnp.linalg.norm(reaction)))
        peak = jnp.maximum(peak, load)
        return (u_out, st_out, ok & (load >= (1.0 - stop_after_drop) * peak), peak), out

    u_start = jnp.zeros(model.n_dof) if u_start is None else jnp.asarray(u_start).reshape(-1) / model.dof_unit
    (_, final, _, _), (U, F, reaction, intact, ok, it, res) = jax.lax.scan(
        step, (u_start, state, jnp.array(True), jnp.asarray(peak_start, u_start.dtype)), (path.load, path.prescribed))
    final = ContactState(final.kappa, final.slip * model.length_unit)
    return IncrementalResult(U, F, reaction, intact, final, ok, it, res)


@eqx.filter_jit
def run_spfc(system, law: BondParams, path: LoadPath, eigen=None, body_force=None, **options) -> IncrementalResult:
    """:func:`run_increments` of an SPFC system with the contact ``law`` in user units
    (jitted: one compilation per structure serves every parameter value)."""
    model, scaled = spfc_contact_model(system, law, eigen, body_force)
    return run_increments(model, scaled, path, **options)


@eqx.filter_jit
def run_fhem(system, params, law: BondParams, path: LoadPath, **options) -> IncrementalResult:
    """:func:`run_increments` of an FHEM assembly whose interfaces follow ``law`` (user
    units; jitted like :func:`run_spfc`)."""
    model, scaled = fhem_contact_model(system, params, law)
    return run_increments(model, scaled, path, **options)
