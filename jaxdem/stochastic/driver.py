"""The Monte Carlo driver: many realisations of one pure function, chunked, sharded, resumable.

A study is ``realise(key, *batched, *shared) -> dict of arrays``: a pure, jittable
function of one JAX PRNG key (a random bond field of :mod:`jaxdem.stochastic.fields` on a
fixed specimen, a weakest-link chain, a fibre bundle...), of the realisation's slice of
``batched`` pytrees (leading axis ``n``: one padded packing per realisation) and of
``shared`` arrays that every realisation reads (a specimen's flexibility matrix: passed
as arguments, not closed over, so that they are neither copied per realisation nor baked
into the compiled program).
:func:`run_study` evaluates it for ``n`` realisations:

- **keys**: realisation ``i`` always gets ``jax.random.split(key(seed), n)[i]``, so the
  numbers do not depend on the chunk size, the devices or on resuming;
- **chunks**: ``jax.vmap`` over ``chunk`` realisations at a time (memory is bounded by
  one chunk), one compilation serving every chunk, progress through ``tqdm``;
- **devices**: with ``devices`` (a list, or ``"all"``) each chunk is split evenly over
  the devices (the chunk is rounded up to a multiple of their count): every device runs
  the batched function, compiled for it, on its own slice, dispatched asynchronously so
  that all run at once, with the ``shared`` arrays copied to each; the slices' results
  form one ``jax.Array`` sharded along the realisation axis of a 1D
  :class:`jax.sharding.Mesh` (``NamedSharding``). Realisations never communicate, so
  this needs no SPMD partitioning (one program per device, not one ``shard_map``
  program: ``docs/theory.md``, "Monte Carlo"). On one host that is several GPUs, or
  CPU devices forced with ``XLA_FLAGS=--xla_force_host_platform_device_count=K``;
  ``"all"`` means this process's devices (``jax.local_devices()``);
- **processes and hosts**: ``part=(i, k)`` computes only the chunks ``i, i + k, ...``.
  ``k`` processes (on one host or, after ``jax.distributed.initialize()``, with
  ``part=(jax.process_index(), jax.process_count())`` on several) given the same
  arguments and one shared ``store`` directory compute disjoint chunks, each on its own
  devices; every one returns the chunks present when it finishes (``missing`` names the
  others), and a last call with ``part=(0, 1)`` loads the complete study without
  computing;
- **a Dask cluster**: with ``client`` (a ``distributed.Client``, a ``LocalCluster`` or a
  scheduler address) every chunk is a task on the cluster's workers, results come back
  to the store as they finish and a killed worker's chunk is redone elsewhere
  (:mod:`jaxdem.stochastic.dask_backend`). This replaces ``part=`` wherever a scheduler can run;
  ``part=`` stays for plain job arrays without one;
- **compiled once**: the batched program of a ``realise`` is compiled once per process,
  per input shapes and device (:func:`program`), and reused by every later chunk and
  every later study with the same ``realise`` and shapes. A ``realise`` that is a
  ``functools.partial`` of a module-level function with hashable arguments is
  recognised by value, any other by identity: pass specimens, stiffnesses and
  distributions in ``shared`` (arguments of the program), not in a closure (constants
  baked into it, recompiled for every new closure and folded by XLA at length);
- **store**: with ``store`` (a directory) every finished chunk is written at once
  (``chunk_000042.npz``, atomically by rename) next to a ``study.json`` manifest of
  ``n``, ``seed``, ``chunk`` and the caller's ``fingerprint`` of the study set-up. A
  killed study loses at most the chunk it was computing; a rerun with the same
  arguments loads the chunks present and computes the rest. A store written for
  different arguments is refused (:class:`StudyStoreError`).

:func:`study_mean` is the differentiable counterpart: the mean of ``realise(theta,
key)`` over given keys (``lax.map`` in chunks), whose ``jax.grad`` in ``theta`` is the
pathwise (reparameterised) derivative of the study statistic.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from jaxdem.errors import JaxdemError
from jaxdem.stochastic.dask_backend import run_chunks
from jaxdem.stochastic.programs import program, program_memory

AXIS = "realisation"


class StudyStoreError(JaxdemError):
    """A results store belongs to a different study (arguments or set-up differ)."""


def realisation_keys(seed: int, n: int):
    """The ``n`` PRNG keys of a study: realisation ``i`` gets the ``i``-th split of ``seed``."""
    return jax.random.split(jax.random.key(seed), n)


@dataclass
class StudyResult:
    """``values``: each output of ``realise`` stacked over realisations (numpy);
    ``compile_s``: compilation time (0 when every chunk came from the store); ``run_s``:
    time spent computing chunks this call (loaded chunks excluded); ``computed``:
    realisations computed this call;
    ``memory_bytes``: XLA's temporary plus output memory of one chunk (``None`` where the
    backend does not report it, or nothing was compiled); ``realisations``: the indices
    of the realisations in ``values``; ``missing``: the chunks neither stored nor
    computed by this ``part``; ``compiled``: programs compiled by this call (0 when every
    one came from :func:`program`'s cache; on a cluster, the workers' compile time is in
    ``compile_s``)."""

    values: dict
    compile_s: float
    run_s: float
    computed: int
    chunk: int
    devices: int
    memory_bytes: int | None = None
    timings: list = field(default_factory=list)
    realisations: np.ndarray | None = None
    missing: list = field(default_factory=list)
    compiled: int = 0

    @property
    def rate(self) -> float:
        """Realisations per second over the computed chunks (compile excluded)."""
        return self.computed / self.run_s if self.run_s > 0 else float("nan")


class _Store:
    def __init__(self, path, manifest: dict):
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        file = self.path / "study.json"
        if file.exists():
            found = json.loads(file.read_text())
            if found != manifest:
                differ = sorted(k for k in set(found) | set(manifest) if found.get(k) != manifest.get(k))
                raise StudyStoreError(f"{self.path} holds a different study ({', '.join(differ)} differ); "
                                      "use another directory or the same arguments")
        else:  # several parts may race here: they write the same text, atomically
            tmp = self.path / f".study.{os.getpid()}.json"
            tmp.write_text(json.dumps(manifest, indent=1))
            os.replace(tmp, file)

    def _file(self, index):
        return self.path / f"chunk_{index:06d}.npz"

    def load(self, index):
        file = self._file(index)
        if not file.exists():
            return None
        with np.load(file) as data:
            return {k: data[k] for k in data.files}

    def save(self, index, values):
        tmp = self.path / f".chunk_{index:06d}.{os.getpid()}.tmp.npz"
        np.savez(tmp, **values)
        os.replace(tmp, self._file(index))


def _devices(devices):
    if devices is None:
        return [jax.devices()[0]]
    return jax.local_devices() if devices == "all" else list(devices)


def _compile(realise, devices, width, inputs, shared):
    """One executable per device (from :func:`program`); ``(programs, seconds, memory of
    one program, programs compiled now)``."""
    rows = jax.tree.map(lambda a: a[:width], inputs)
    made = [program(realise, rows, shared, device) for device in devices]
    seconds = sum(s for _, s in made)
    return [exe for exe, _ in made], seconds, program_memory(made[0][0]), sum(s > 0 for _, s in made)


def run_study(realise, n: int, seed: int = 0, chunk: int = 32, *, store=None, fingerprint: str = "",
              devices=None, batched=(), shared=(), part=(0, 1), progress: bool = True,
              description: str = "realisations", client=None) -> StudyResult:
    """Evaluate ``realise(key)`` for ``n`` realisations (module docstring).

    **Arguments:**

    - `realise`: pure function ``(key, *batched, *shared)`` returning a dict of arrays.
    - `n`, `seed`: number of realisations and the study's seed.
    - `chunk`: realisations per ``vmap`` batch (the memory bound).
    - `store`: results directory (resumable), or ``None``.
    - `fingerprint`: a string naming the set-up (distribution, specimen...); part of the
      store's manifest, so that a store is never reused for another study.
    - `devices`: ``None`` (default device), ``"all"`` or a list of devices to shard over.
    - `batched`: pytrees with a leading axis of ``n``, sliced per realisation like the keys.
    - `shared`: arrays (pytrees) passed unbatched to every realisation (replicated on
      each device, scattered once to every worker).
    - `part`: ``(i, k)``: compute only the chunks ``i mod k`` (needs a ``store``).
    - `progress`: show a ``tqdm`` bar.
    - `client`: run the chunks on a Dask cluster (module docstring); ``devices`` must
      then be ``None`` (each worker uses its own default device).

    **Returns:** a :class:`StudyResult`.
    """
    from tqdm.auto import tqdm  # deferred: tqdm.auto looks for a notebook front end on import

    _check_study(n, chunk, store, part, client, devices, batched)
    part_index, parts_count = part
    devices = _devices(devices)
    chunk = -(-min(chunk, n) // len(devices)) * len(devices)
    width = chunk // len(devices)  # realisations per device and chunk
    shared, batched = tuple(shared), tuple(batched)
    saver = None if store is None else _Store(store, {"n": n, "seed": seed, "chunk": chunk,
                                                       "fingerprint": fingerprint})
    inputs = (realisation_keys(seed, n),) + batched  # sliced and padded together
    executables, compile_s, memory, compiled = None, 0.0, None, 0
    shared_on = [[jax.device_put(a, device) for a in shared] for device in devices]
    sharding = NamedSharding(Mesh(np.array(devices), (AXIS,)), PartitionSpec(AXIS))

    def evaluate(lo, hi):
        """Dispatch every device's slice of the chunk (asynchronously), then assemble one
        ``jax.Array`` sharded along the realisation axis."""
        rows = _slice(inputs, lo, hi, chunk)
        outs = [executable(*jax.device_put(jax.tree.map(lambda a: a[d * width:(d + 1) * width], rows), device),
                           *shared_on[d]) for d, (executable, device) in enumerate(zip(executables, devices))]
        return jax.tree.map(lambda *shards: jax.make_array_from_single_device_arrays(
            (chunk,) + shards[0].shape[1:], sharding, list(shards)), *outs)

    n_chunks = -(-n // chunk)
    found, run_s, computed, timings, missing = [], 0.0, 0, [], []

    def bounds(index):
        return index * chunk, min(n, (index + 1) * chunk)

    def done(index, values, seconds):
        nonlocal run_s, computed
        lo, hi = bounds(index)
        values = {k: np.asarray(v)[: hi - lo] for k, v in values.items()}
        timings.append(seconds)
        run_s += seconds
        computed += hi - lo
        if saver is not None:
            saver.save(index, values)
        found.append((np.arange(lo, hi), values))
        bar.update(hi - lo)

    with tqdm(total=n, desc=description, unit="real", disable=not progress) as bar:
        todo = {}
        for index in range(n_chunks):
            lo, hi = bounds(index)
            values = None if saver is None else saver.load(index)
            if values is not None:
                found.append((np.arange(lo, hi), values))
                bar.update(hi - lo)
            elif index % parts_count != part_index:
                missing.append(index)
                bar.update(hi - lo)
            elif client is not None:
                todo[index] = _slice(inputs, lo, hi, chunk)
            else:
                if executables is None:
                    executables, compile_s, memory, compiled = _compile(realise, devices, width, inputs, shared)
                t0 = time.perf_counter()
                out = jax.block_until_ready(evaluate(lo, hi))
                done(index, out, time.perf_counter() - t0)
        if todo:
            t0 = time.perf_counter()
            compile_s, compiled = run_chunks(client, realise, shared, todo, done)
            run_s = time.perf_counter() - t0 - compile_s  # chunks ran side by side: wall time
    if saver is not None and missing:  # other parts may have finished meanwhile
        late = [(i, saver.load(i)) for i in missing]
        found += [(np.arange(i * chunk, min(n, (i + 1) * chunk)), v) for i, v in late if v is not None]
        missing = [i for i, v in late if v is None]
    stacked, index = _stack(found)
    return StudyResult(stacked, compile_s, run_s, computed, chunk, len(devices), memory, timings, index, missing,
                       compiled)


def _check_study(n, chunk, store, part, client, devices, batched) -> None:
    """Named errors for arguments of :func:`run_study` that do not fit together."""
    if n < 1 or chunk < 1:
        raise ValueError(f"n and chunk must be >= 1, got n={n}, chunk={chunk}")
    if part[1] > 1 and store is None:
        raise ValueError("a study split into parts needs a store directory that the parts share")
    if client is not None and devices is not None:
        raise ValueError("a study on a Dask cluster runs on the workers' devices; leave devices=None")
    for tree in batched:
        if any(leaf.shape[:1] != (n,) for leaf in jax.tree.leaves(tree)):
            raise ValueError(f"every batched input needs a leading axis of n = {n}")


def _stack(found):
    """``(values, indices)``: the chunks ``found`` (``(indices, values)`` pairs) in the order
    of their realisations, each output stacked."""
    found = sorted(found, key=lambda item: item[0][0])
    stacked = {} if not found else {k: np.concatenate([v[k] for _, v in found]) for k in found[0][1]}
    return stacked, np.concatenate([i for i, _ in found]) if found else np.zeros(0, dtype=int)


def _slice(inputs, lo, hi, size):
    """Rows ``lo:hi`` of every batched input, the last row repeated up to ``size`` (the
    extra results are dropped)."""
    def cut(a):
        a = a[lo:hi]
        return a if hi - lo == size else jnp.concatenate([a, jnp.repeat(a[-1:], size - (hi - lo), axis=0)])

    return jax.tree.map(cut, inputs)


def study_mean(realise, theta, keys, chunk: int = 32):
    """Mean over ``keys`` of ``realise(theta, key)`` (a scalar or a pytree of arrays),
    computed by ``lax.map`` in batches of ``chunk``; differentiable in ``theta`` (the
    pathwise derivative of the mean at these common random numbers)."""
    values = jax.lax.map(lambda k: realise(theta, k), keys, batch_size=chunk)
    return jax.tree.map(lambda v: jnp.mean(v, axis=0), values)
