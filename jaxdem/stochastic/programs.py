"""The compiled-program cache of the Monte Carlo drivers.

A study's batched program ``jit(vmap(realise))`` is compiled once per process for each
``realise``, input shapes and device, and reused by every later chunk and study
(:func:`program`). Both the in-process driver (:mod:`jaxdem.stochastic.driver`) and the
Dask backend's workers (:mod:`jaxdem.stochastic.dask_backend`) take their programs here.
"""

from __future__ import annotations

import functools
import time
from collections import OrderedDict

import jax
import numpy as np
from jax.sharding import SingleDeviceSharding

PROGRAM_CACHE_SIZE = 16

_programs: OrderedDict[tuple, object] = OrderedDict()


def _token(realise):
    """What identifies ``realise`` in the program cache: a ``functools.partial`` by its
    function and (hashable) arguments, anything else by identity."""
    if isinstance(realise, functools.partial):
        token = ("partial", realise.func, realise.args, tuple(sorted(realise.keywords.items())))
        try:
            hash(token)
            return token
        except TypeError:
            pass
    return realise


def _signature(tree):
    leaves, structure = jax.tree.flatten(tree)
    return str(structure), tuple((np.shape(a), str(getattr(a, "dtype", type(a)))) for a in leaves)


def program(realise, rows, shared, device):
    """``(executable, compile seconds)`` of ``jit(vmap(realise))`` for ``rows`` (keys and
    batched inputs of one chunk, leading axis the chunk) and ``shared`` on ``device``:
    compiled on the first call for these shapes in this process, then taken from the
    cache (0 seconds)."""
    key = (_token(realise), _signature(rows), _signature(shared), device)
    hit = _programs.get(key)
    if hit is not None:
        _programs.move_to_end(key)
        return hit, 0.0
    start = time.perf_counter()
    on = SingleDeviceSharding(device)
    mapped = jax.jit(jax.vmap(realise, in_axes=(0,) * len(rows) + (None,) * len(shared)))
    args = jax.tree.map(lambda a: jax.ShapeDtypeStruct(a.shape, a.dtype, sharding=on), rows)
    exe = mapped.lower(*args, *[jax.device_put(a, device) for a in shared]).compile()
    _programs[key] = exe
    while len(_programs) > PROGRAM_CACHE_SIZE:
        _programs.popitem(last=False)
    return exe, time.perf_counter() - start


def program_memory(compiled) -> int | None:
    """XLA's temporary plus output bytes of a compiled program; ``None`` where the backend
    does not report them."""
    try:
        stats = compiled.memory_analysis()
    except (NotImplementedError, AttributeError, RuntimeError):
        return None
    if stats is None:
        return None
    return int(stats.temp_size_in_bytes + stats.output_size_in_bytes)
