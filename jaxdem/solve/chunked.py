"""Long incremental runs in chunks: progress, checkpoints and resume.

:func:`run_in_chunks` cuts a :class:`~jaxdem.solve.incremental.LoadPath` into
chunks of ``chunk`` increments and runs each with one compiled call of ``run``
(every chunk has the same length, so it compiles once: the last is padded with
copies of the final increment, whose outputs are dropped). Each chunk starts from
the DOFs, history and peak load where the previous one ended, so the result is
the one-call run's (to round-off). After every chunk a ``tqdm`` bar advances and,
with a ``checkpoint`` path, the increments so far are saved atomically; a later
call with the same ``fingerprint`` resumes after them. Once an increment loses
equilibrium, or the ``stop_after_drop`` rule fires, the remaining increments are
not attempted: they repeat the last state with ``converged`` false, as
:func:`~jaxdem.solve.incremental.run_increments` does.
"""

from __future__ import annotations

import os
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from jaxdem.contact.bond import ContactState
from jaxdem.solve.incremental import IncrementalResult, LoadPath

FIELDS = ("U", "force", "reaction", "intact", "converged", "iterations", "residual")  # per increment


def motion(path: LoadPath) -> np.ndarray:
    """The prescribed motion of ``path``, first to last increment, flat over the DOFs."""
    P = np.asarray(path.prescribed)
    return (P[-1] - P[0]).reshape(-1)


def support_load(reaction, direction) -> np.ndarray:
    """Per increment, the support load that ``stop_after_drop`` follows: the reaction along
    the unit ``direction`` of the prescribed motion, or the norm of the reactions when
    nothing moves (host; as in :func:`~jaxdem.solve.incremental.run_increments`)."""
    R = np.asarray(reaction).reshape(len(reaction), -1)
    size = np.linalg.norm(direction)
    return np.abs(R @ (direction / size)) if size > 0 else np.linalg.norm(R, axis=1)


def _load_checkpoint(path: Path, fingerprint: str):
    if not path.exists():
        return None
    with np.load(path) as data:
        if str(data["fingerprint"]) != fingerprint:
            return None
        return {k: data[k] for k in data.files}


def _save_checkpoint(path: Path, fingerprint: str, done: dict, state: ContactState) -> None:
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, fingerprint=np.asarray(fingerprint), kappa=np.asarray(state.kappa),
             slip=np.asarray(state.slip), **{k: np.concatenate(v) for k, v in done.items()})
    os.replace(tmp, path)


def run_in_chunks(run, path: LoadPath, chunk: int, state: ContactState, stop_after_drop: float | None = None,
                  checkpoint: str | Path | None = None, fingerprint: str = "", progress: bool = True):
    """Run ``path`` in chunks (module docstring).

    **Arguments:**

    - `run`: ``run(path, state, u_start, peak_start, direction) -> IncrementalResult``
      for a chunk (a scene's ``run``); `state`: the initial history (user units).
    - `chunk`: increments per call; `stop_after_drop`: the run's rule, to stop between chunks.
    - `checkpoint`: an ``.npz`` path to save after every chunk and resume from;
      `fingerprint`: identifies the run (a checkpoint of another run is ignored).
    - `progress`: show a ``tqdm`` bar (on stderr).

    **Returns:** ``(IncrementalResult, resumed)``, host arrays, ``resumed`` the number of
    increments taken from the checkpoint.
    """
    from tqdm.auto import tqdm

    steps = int(path.load.shape[0])
    direction = motion(path)
    checkpoint = None if checkpoint is None else Path(checkpoint)
    saved = None if checkpoint is None else _load_checkpoint(checkpoint, fingerprint)
    done = {k: [] for k in FIELDS}
    if saved is not None:
        for k in FIELDS:
            done[k].append(saved[k])
        state = ContactState(jnp.asarray(saved["kappa"]), jnp.asarray(saved["slip"]))
    resumed = len(done["U"][0]) if saved is not None else 0
    pad = -steps % chunk
    padded = jax.tree_util.tree_map(lambda a: jnp.concatenate([a, jnp.repeat(a[-1:], pad, axis=0)]), path)
    def carries_on(loads, ok, peak):
        """Whether the run goes on after these increments: all converged, no stop rule fired."""
        return bool(ok.all()) and not (stop_after_drop is not None and loads[-1] < (1 - stop_after_drop) * peak)

    peak, alive = 0.0, True
    if resumed:
        ok, loads = np.concatenate(done["converged"]), support_load(np.concatenate(done["reaction"]), direction)
        peak = float(loads[ok].max(initial=0.0))
        alive = carries_on(loads, ok, peak)
    with tqdm(total=steps, initial=resumed, desc="increments", unit="inc", disable=not progress) as bar:
        start = resumed
        while start < steps and alive:
            part = jax.tree_util.tree_map(lambda a: a[start:start + chunk], padded)
            u_start = None if start == 0 else jnp.asarray(np.concatenate(done["U"])[-1])
            out = run(part, state, u_start, jnp.asarray(peak), jnp.asarray(direction))
            keep = min(chunk, steps - start)
            for k in FIELDS:
                done[k].append(np.asarray(getattr(out, k))[:keep])
            state = out.state
            ok = done["converged"][-1]
            loads = support_load(done["reaction"][-1], direction)
            peak = max(peak, float(loads[ok].max(initial=0.0)))
            alive = carries_on(loads, ok, peak)
            start += keep
            if checkpoint is not None:
                _save_checkpoint(checkpoint, fingerprint, done, state)
            bar.update(keep)
    arrays = {k: np.concatenate(v) for k, v in done.items()}
    missing = steps - len(arrays["U"])
    if missing:  # not attempted: the last state, not converged
        last = {k: arrays[k][-1:] for k in FIELDS}
        fill = dict(converged=np.zeros(1, bool), iterations=np.zeros(1, arrays["iterations"].dtype),
                    residual=np.full(1, np.inf))
        for k in FIELDS:
            arrays[k] = np.concatenate([arrays[k], np.repeat(fill.get(k, last[k]), missing, axis=0)])
    return IncrementalResult(state=ContactState(np.asarray(state.kappa), np.asarray(state.slip)), **arrays), resumed
