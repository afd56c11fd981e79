"""Least-squares fitting of model parameters to lab data, with checkpoints and a report.

A fit minimises ``L(z) = 1/2 |r(p(z))|^2`` over the unconstrained vector ``z`` of a
:class:`~calibration.fitting.parameters.ParameterSet`; ``r`` is the vector of weighted,
scaled residuals ``(model - measured) / uncertainty`` that the caller's
``residuals(params: dict) -> array`` returns (one differentiable jaxdem run or
several). Optimisers:

- ``"levenberg_marquardt"`` (default): Gauss-Newton steps
  ``(J^T J + lambda diag(J^T J)) dz = -J^T r`` with the Jacobian by reverse mode
  (one adjoint per residual), ``lambda`` adapted on success and failure;
- ``"lbfgs"``: optax L-BFGS with its zoom line search;
- ``"adam"``: optax Adam (``learning_rate``).

Each step writes a checkpoint (``equinox`` leaf serialisation plus a JSON history,
written to a temporary file and renamed, so a killed run leaves the last
complete step); ``resume=True`` continues from it and ends where an uninterrupted
run would; a converged fit leaves a ``.done`` marker, so resuming it only reports it.
Progress is shown with ``tqdm``. Early stop on the loss, the gradient
norm or a stalled relative decrease.

The report (:class:`FitResult`): parameters with standard deviations from the
Gauss-Newton covariance ``s^2 (J^T J)^-1`` (``s^2 = 1`` when the residuals are
scaled by stated uncertainties, else the residual variance), correlations,
flat directions (eigenvectors of ``J^T J`` whose eigenvalue is below
``FLAT`` of the largest), and whether the targets were reached; a target out of
reach ends with the closest fit and names the parameters that ran to the edge
of their range.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
from tqdm.auto import tqdm

from calibration.fitting.parameters import ParameterSet
from jaxdem.errors import InvalidParameterError

FLAT = 1e-8  # eigenvalue ratio of J^T J below which a direction counts as not determined
METHODS = ("levenberg_marquardt", "lbfgs", "adam")


@dataclass
class FitResult:
    """Outcome of :func:`fit` (module docstring)."""

    names: tuple
    values: dict
    std: dict
    correlation: np.ndarray
    flat_directions: list
    loss: float
    residuals: np.ndarray
    steps: int
    evaluations: int
    converged: bool
    reached: bool
    message: str
    history: list = field(default_factory=list)

    def table(self) -> str:
        """The parameter table as Markdown."""
        rows = ["| parameter | value | std | relative std |", "| --- | ---: | ---: | ---: |"]
        for n in self.names:
            v, s = self.values[n], self.std[n]
            rows.append(f"| {n} | {v:.6g} | {s:.3g} | {abs(s / v) if v else float('nan'):.3g} |")
        return "\n".join(rows)


def _save(path: Path, tree, history):
    tmp = path.with_suffix(".tmp")
    eqx.tree_serialise_leaves(tmp, tree)
    os.replace(tmp, path)
    tmp_json = path.with_suffix(".json.tmp")
    tmp_json.write_text(json.dumps(history))
    os.replace(tmp_json, path.with_suffix(".json"))


def fit(residuals, parameters: ParameterSet, method: str = "levenberg_marquardt", max_steps: int = 100,
        tol: float = 1e-12, gtol: float = 1e-10, learning_rate: float = 0.05, checkpoint=None, resume: bool = False,
        stated_uncertainty: bool = True, reach: float = 3.0, progress: bool = True, stop_after: int | None = None,
        stall: float = 1e-14) -> FitResult:
    """Fit ``parameters`` so that ``residuals(values)`` vanishes (module docstring).

    **Arguments:**

    - `residuals`: ``dict -> (m,)`` array, differentiable with JAX.
    - `parameters`: the :class:`~calibration.fitting.parameters.ParameterSet` with start values.
    - `method`: one of :data:`METHODS`.
    - `max_steps`, `tol` (loss), `gtol` (gradient norm): stopping rules.
    - `learning_rate`: Adam only.
    - `checkpoint`: file path for checkpoints (none if ``None``); `resume`: continue from it.
    - `stated_uncertainty`: residuals are already divided by their uncertainties.
    - `reach`: the targets count as reached when the rms scaled residual is below it
      (3: consistent with the stated uncertainties).
    - `stop_after`: stop after this many steps of this call (to test resuming).
    - `stall`: stop when five steps lowered the loss by less than this fraction (raise it
      for models whose loss is only piecewise smooth, e.g. peaks of discrete paths).

    **Returns:** a :class:`FitResult`.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    evaluations = 0
    loss, loss_and_grad, r_and_jac = _compiled(residuals, parameters)
    z = parameters.initial()
    opt, update = _optimiser(loss, method, learning_rate)
    state = opt.init(z) if opt is not None else jnp.asarray(1e-3)  # LM damping
    step, history = 0, []
    path = None if checkpoint is None else Path(checkpoint)
    if path is not None and resume and path.exists():
        step, z, state = eqx.tree_deserialise_leaves(path, (0, z, state))
        step = int(step)
        history = json.loads(path.with_suffix(".json").read_text())
    finished = path is not None and resume and path.with_suffix(".done").exists()
    if path is not None and not finished:
        path.with_suffix(".done").unlink(missing_ok=True)
    if method == "levenberg_marquardt":  # LM needs residuals and Jacobian, trials the loss only
        linear = r_and_jac(z)
        value, grad = 0.5 * jnp.dot(linear[0], linear[0]), linear[1].T @ linear[0]
    else:
        value, grad = loss_and_grad(z)
    evaluations += 1
    if not (np.isfinite(float(value)) and np.all(np.isfinite(np.asarray(grad)))):
        raise InvalidParameterError(
            f"the residuals or their gradient are not finite at the start {parameters.physical(z)}: check the "
            "lab data, the start values and the model")
    bar = tqdm(total=max_steps, initial=step, disable=not progress, desc=f"fit ({method})")
    converged, done_here = finished, 0
    while step < max_steps and not finished:
        if float(value) <= tol or float(jnp.linalg.norm(grad)) <= gtol:
            converged = True
            break
        if method == "levenberg_marquardt":
            z, state, value, linear, n, improved = _lm_step(loss, r_and_jac, z, state, value, linear)
            grad = linear[1].T @ linear[0]
            evaluations += n
            if not improved:  # no damping finds a decrease: a minimum to round-off (or to the noise)
                converged = True
                break
        elif method == "lbfgs":
            updates, state = update(grad, state, z, value)
            z = optax.apply_updates(z, updates)
            value, grad = loss_and_grad(z)
            evaluations += 1 + int(optax.tree_utils.tree_get(state, "num_linesearch_steps", 0))
        else:
            updates, state = update(grad, state, z)
            z = optax.apply_updates(z, updates)
            value, grad = loss_and_grad(z)
            evaluations += 1
        step += 1
        done_here += 1
        history.append({"step": step, "loss": float(value), "grad_norm": float(jnp.linalg.norm(grad)),
                        "params": {k: float(v) for k, v in parameters.physical(z).items()}})
        bar.update(1)
        bar.set_postfix(loss=f"{float(value):.3e}")
        if path is not None:
            _save(path, (step, z, state), history)
        if stop_after is not None and done_here >= stop_after:
            break
        if len(history) > 5 and history[-6]["loss"] - history[-1]["loss"] <= stall * max(history[-6]["loss"], 1e-300):
            converged = True  # stalled: no relative progress over five steps
            break
    bar.close()
    if path is not None and converged:
        path.with_suffix(".done").touch()  # a resumed run of a converged fit only reports it
    return _report(parameters, z, r_and_jac, step, evaluations, converged, stated_uncertainty, reach, history)


MAX_STEP = 1.0  # largest change of an unconstrained parameter per step (a factor e for log ones)


@lru_cache(maxsize=16)
def _compiled(residuals, parameters):
    """Jitted loss, loss and gradient, and residuals with their Jacobian (reverse mode:
    one forward pass and one batched adjoint); cached so that repeated fits of the same
    problem (a resumed run, a benchmark) compile once. Each compiles on first use only."""

    def r_of(z):
        return jnp.asarray(residuals(parameters.physical(z)))

    def loss(z):
        r = r_of(z)
        return 0.5 * jnp.dot(r, r)

    def r_and_jac(z):
        r, vjp = jax.vjp(r_of, z)
        return r, jax.vmap(vjp)(jnp.eye(r.size, dtype=r.dtype))[0]

    return jax.jit(loss), jax.jit(jax.value_and_grad(loss)), jax.jit(r_and_jac)


@lru_cache(maxsize=16)
def _optimiser(loss, method, learning_rate):
    """The optax optimiser of ``method`` and its jitted update (``None`` for LM)."""
    if method == "adam":
        opt = optax.adam(learning_rate)
        return opt, jax.jit(opt.update)
    if method == "lbfgs":
        opt = optax.lbfgs()
        return opt, jax.jit(lambda g, s, v, val: opt.update(g, s, v, value=val, grad=g, value_fn=loss))
    return None, None


def _lm_step(loss, r_and_jac, z, lam, value, linear):
    """One accepted Levenberg-Marquardt step from ``z`` with its ``linear = (r, J)``: up to
    20 damping increases, each step clipped to ``MAX_STEP`` in the unconstrained
    parameters (a trust region), trials by their loss alone. Returns the new point, damping,
    loss, ``(r, J)`` there, the model evaluations and whether a decrease was found."""
    r, J = linear
    A, g = J.T @ J, J.T @ r
    n = 0
    for _ in range(20):
        dz = jnp.linalg.solve(A + lam * jnp.diag(jnp.diag(A) + 1e-30), -g)
        dz = dz * jnp.minimum(1.0, MAX_STEP / jnp.max(jnp.abs(dz)))
        trial = loss(z + dz)
        n += 1
        if jnp.isfinite(trial) and trial < value:
            return z + dz, jnp.maximum(lam / 10.0, 1e-12), trial, r_and_jac(z + dz), n + 1, True
        lam = lam * 4.0
        if float(jnp.max(jnp.abs(dz))) < 1e-14:
            break
    return z, lam, value, linear, n, False


def _report(parameters, z, r_and_jac, steps, evaluations, converged, stated, reach, history):
    r, J = (np.asarray(a) for a in r_and_jac(z))
    m, n = J.shape
    s2 = 1.0 if stated else float(r @ r) / max(m - n, 1)
    A = J.T @ J
    eigval, eigvec = np.linalg.eigh(A)
    flat = [dict(zip(parameters.names, np.round(eigvec[:, k], 4))) for k in range(n)
            if eigval[k] <= FLAT * max(eigval[-1], 1e-300)]
    cov_z = s2 * np.linalg.pinv(A, rcond=FLAT)
    D = parameters.jacobian(z)  # diagonal: d p / d z
    cov = D @ cov_z @ D
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    corr = cov / np.where(np.outer(std, std) > 0, np.outer(std, std), 1.0)
    values = {k: float(v) for k, v in parameters.physical(z).items()}
    rms = float(np.sqrt(np.mean(r * r)))
    reached = rms <= reach
    edge = [p.name for p, v in zip(parameters.parameters, values.values()) if _at_edge(p, v)]
    if reached:
        message = f"targets reached: rms scaled residual {rms:.3g}"
    else:
        message = (f"targets out of reach: the closest fit leaves an rms scaled residual {rms:.3g}"
                   + (f"; {', '.join(edge)} ran to the edge of its range" if edge else ""))
    return FitResult(parameters.names, values, dict(zip(parameters.names, std.tolist())), corr, flat,
                     float(0.5 * r @ r), r, steps, evaluations, converged, reached, message, history)


def _at_edge(p, value) -> bool:
    if p.kind == "log":
        return value < 1e-6 * p.initial or value > 1e6 * p.initial
    if p.kind == "bounded":
        s = (value - p.lower) / (p.upper - p.lower)
        return s < 1e-6 or s > 1 - 1e-6
    return False
