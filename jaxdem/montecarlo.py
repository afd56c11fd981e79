"""The Monte Carlo driver: many realisations of one pure function, chunked, sharded, resumable.

A study is ``realise(key, *batched, *shared) -> dict of arrays``: a pure, jittable
function of one JAX PRNG key (a random bond field of :mod:`jaxdem.random_fields` on a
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
  this needs no SPMD partitioning; a single ``shard_map`` program over the CPU devices
  stalled on 2 cores once its linear algebra grew past a few hundred disks (measured with
  JAX 0.10), while separate programs run at full speed. On one host that is several GPUs, or
  CPU devices forced with ``XLA_FLAGS=--xla_force_host_platform_device_count=K``.
  Multi-host: call ``jax.distributed.initialize()`` on every process first; then
  ``jax.devices()`` spans the hosts, every process runs :func:`run_study` with the same
  arguments, the chunk results are gathered to every process
  (``multihost_utils.process_allgather``) and only process 0 writes the store;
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
from jax.sharding import Mesh, NamedSharding, PartitionSpec, SingleDeviceSharding

from .errors import JaxdemError

AXIS = "realisation"


class StudyStoreError(JaxdemError):
    """A results store belongs to a different study (arguments or set-up differ)."""


def realisation_keys(seed: int, n: int):
    """The ``n`` PRNG keys of a study: realisation ``i`` gets the ``i``-th split of ``seed``."""
    return jax.random.split(jax.random.key(seed), n)


@dataclass
class StudyResult:
    """``values``: each output of ``realise`` stacked over realisations (numpy);
    ``compile_s``: compilation time; ``run_s``: time spent computing chunks this call
    (loaded chunks excluded); ``computed``: realisations computed this call;
    ``memory_bytes``: XLA's temporary plus output memory of one chunk (``None`` where the
    backend does not report it)."""

    values: dict
    compile_s: float
    run_s: float
    computed: int
    chunk: int
    devices: int
    memory_bytes: int | None = None
    timings: list = field(default_factory=list)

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
        elif _writer():
            file.write_text(json.dumps(manifest, indent=1))

    def _file(self, index):
        return self.path / f"chunk_{index:06d}.npz"

    def load(self, index):
        file = self._file(index)
        if not file.exists():
            return None
        with np.load(file) as data:
            return {k: data[k] for k in data.files}

    def save(self, index, values):
        if not _writer():
            return
        tmp = self.path / f".chunk_{index:06d}.tmp.npz"
        np.savez(tmp, **values)
        os.replace(tmp, self._file(index))


def _writer() -> bool:
    return jax.process_index() == 0


def _gather(values):
    if jax.process_count() == 1:
        return jax.tree.map(np.asarray, values)
    from jax.experimental import multihost_utils

    return jax.tree.map(np.asarray, multihost_utils.process_allgather(values, tiled=True))


def _devices(devices):
    if devices is None:
        return None
    devices = jax.devices() if devices == "all" else list(devices)
    return devices if len(devices) > 1 else None


def run_study(realise, n: int, seed: int = 0, chunk: int = 32, store=None, fingerprint: str = "",
              devices=None, batched=(), shared=(), progress: bool = True,
              description: str = "realisations") -> StudyResult:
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
    - `shared`: arrays passed unbatched to every realisation (replicated on each device).
    - `progress`: show a ``tqdm`` bar.

    **Returns:** a :class:`StudyResult`.
    """
    from tqdm.auto import tqdm

    if n < 1 or chunk < 1:
        raise ValueError(f"n and chunk must be >= 1, got n={n}, chunk={chunk}")
    devices = _devices(devices)
    n_dev = 1 if devices is None else len(devices)
    chunk = -(-min(chunk, n) // n_dev) * n_dev
    shared, batched = tuple(shared), tuple(batched)
    for tree in batched:
        if any(leaf.shape[:1] != (n,) for leaf in jax.tree.leaves(tree)):
            raise ValueError(f"every batched input needs a leading axis of n = {n}")
    inputs = (realisation_keys(seed, n),) + batched  # sliced and padded together
    mapped = jax.jit(jax.vmap(realise, in_axes=(0,) * len(inputs) + (None,) * len(shared)))
    devices = devices or [jax.devices()[0]]
    width = chunk // len(devices)  # realisations per device and chunk
    start = time.perf_counter()
    programs = []  # one executable per device, its inputs committed there
    for device in devices:
        on = SingleDeviceSharding(device)
        args = jax.tree.map(lambda a: jax.ShapeDtypeStruct((width,) + a.shape[1:], a.dtype, sharding=on), inputs)
        programs.append(mapped.lower(*args, *[jax.device_put(a, device) for a in shared]).compile())
    compile_s = time.perf_counter() - start
    memory = _memory(programs[0])
    shared_on = [[jax.device_put(a, device) for a in shared] for device in devices]
    mesh = Mesh(np.array(devices), (AXIS,))

    def evaluate(lo, hi):
        """Dispatch every device's slice of the chunk (asynchronously), then assemble one
        ``jax.Array`` sharded along the realisation axis."""
        rows = _slice(inputs, lo, hi, chunk)
        outs = [program(*jax.device_put(jax.tree.map(lambda a: a[d * width:(d + 1) * width], rows), device),
                        *shared_on[d]) for d, (program, device) in enumerate(zip(programs, devices))]
        return jax.tree.map(lambda *shards: jax.make_array_from_single_device_arrays(
            (chunk,) + shards[0].shape[1:], NamedSharding(mesh, PartitionSpec(AXIS)), list(shards)), *outs)

    saver = None if store is None else _Store(store, {"n": n, "seed": seed, "chunk": chunk,
                                                       "fingerprint": fingerprint})
    n_chunks = -(-n // chunk)
    parts, run_s, computed, timings = [], 0.0, 0, []
    with tqdm(total=n, desc=description, unit="real", disable=not progress) as bar:
        for index in range(n_chunks):
            lo, hi = index * chunk, min(n, (index + 1) * chunk)
            values = None if saver is None else saver.load(index)
            if values is None:
                t0 = time.perf_counter()
                out = evaluate(lo, hi)
                values = {k: v[: hi - lo] for k, v in _gather(jax.block_until_ready(out)).items()}
                timings.append(time.perf_counter() - t0)
                run_s += timings[-1]
                computed += hi - lo
                if saver is not None:
                    saver.save(index, values)
            parts.append(values)
            bar.update(hi - lo)
    stacked = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return StudyResult(stacked, compile_s, run_s, computed, chunk, n_dev, memory, timings)


def _slice(inputs, lo, hi, size):
    """Rows ``lo:hi`` of every batched input, the last row repeated up to ``size`` (the
    extra results are dropped)."""
    def cut(a):
        a = a[lo:hi]
        return a if hi - lo == size else jnp.concatenate([a, jnp.repeat(a[-1:], size - (hi - lo), axis=0)])

    return jax.tree.map(cut, inputs)


def _memory(compiled) -> int | None:
    try:
        stats = compiled.memory_analysis()
    except (NotImplementedError, AttributeError, RuntimeError):
        return None
    if stats is None:
        return None
    return int(stats.temp_size_in_bytes + stats.output_size_in_bytes)


def study_mean(realise, theta, keys, chunk: int = 32):
    """Mean over ``keys`` of ``realise(theta, key)`` (a scalar or a pytree of arrays),
    computed by ``lax.map`` in batches of ``chunk``; differentiable in ``theta`` (the
    pathwise derivative of the mean at these common random numbers)."""
    values = jax.lax.map(lambda k: realise(theta, k), keys, batch_size=chunk)
    return jax.tree.map(lambda v: jnp.mean(v, axis=0), values)
