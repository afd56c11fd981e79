"""Monte Carlo chunks as tasks on a Dask distributed cluster (the ``client`` of
:func:`jaxdem.stochastic.driver.run_study`).

Why Dask: realisations never communicate, so a study is a bag of independent chunk
tasks, which is what ``dask.distributed`` schedules best: one ``Client`` reaches a
``LocalCluster`` on this machine or a scheduler on a real cluster (``dask-jobqueue``
for SLURM/PBS, Kubernetes, SSH) without a line of change here; it re-runs the tasks of
a worker that dies; its workers are plain Python processes, so JAX, pyamg and CHOLMOD
run there as they do here. (Ray would serve too, but it adds an object store and a
runtime the rest of the stack does not need.)

How a study runs on it:

- the ``shared`` arrays are scattered once to every worker (broadcast), not shipped
  with each task;
- each chunk is one task: the chunk's keys (as raw key data) and batched rows, the
  ``realise`` function (cloudpickled) and the shared futures. A worker compiles
  ``jit(vmap(realise))`` for the chunk's shapes once (:func:`jaxdem.stochastic.programs.program`,
  a per-process cache) and reuses it for every later chunk and study of those shapes;
- results come back as NumPy dicts as tasks finish; the caller writes each one to the
  study's store at once, so a killed worker loses only the chunk it was computing,
  which the scheduler gives to another worker; a killed *client* resumes from the
  store like any study.

Realisation ``i`` gets the same key as in a single-process study and every chunk has
the same shape, so the numbers equal a single-process study's bit for bit on the same
CPU type (tested on a 2-worker ``LocalCluster``).
"""

from __future__ import annotations

import time
from pathlib import Path

import jax
import numpy as np

from jaxdem.errors import JaxdemError
from jaxdem.stochastic.programs import program


def tls_files(ca_file=None, cert=None, key=None):
    """A ``distributed.Security`` for a ``tls://`` scheduler from the three PEM files
    (the cluster's CA certificate, this client's certificate and its private key), or
    ``None`` when none is given. Some but not all of them is a :class:`~jaxdem.errors.JaxdemError`,
    and so is a file that does not exist."""
    files = {"ca_file": ca_file, "cert": cert, "key": key}
    given = {k: v for k, v in files.items() if v is not None}
    if not given:
        return None
    if len(given) < 3:
        missing = ", ".join(k for k in files if k not in given)
        raise JaxdemError(f"a TLS connection needs the CA file, the certificate and the key; missing: {missing}")
    for name, path in given.items():
        if not Path(path).is_file():
            raise JaxdemError(f"TLS {name} {path} does not exist")
    from distributed.security import Security

    return Security(tls_ca_file=str(ca_file), tls_client_cert=str(cert), tls_client_key=str(key),
                    require_encryption=True)


def connect(client, tls=None):
    """A ``distributed.Client`` from a client, a scheduler address (``"tcp://host:8786"``,
    or ``"tls://host:8786"`` with ``tls`` a ``distributed.Security``, see :func:`tls_files`)
    or a ``LocalCluster``. A ``tls://`` address without ``tls``, or ``tls`` with a plain
    ``tcp://`` address, is a :class:`~jaxdem.errors.JaxdemError`: a scheduler speaks plain,
    unauthenticated TCP unless both sides use TLS."""
    from distributed import Client

    if isinstance(client, Client):
        return client
    if isinstance(client, str):
        if client.startswith("tls://") and tls is None:
            raise JaxdemError(f"{client} is a TLS address: give the CA file, certificate and key")
        if tls is not None and not client.startswith("tls://"):
            raise JaxdemError(f"TLS files given but {client} is not a tls:// address")
    return Client(client, security=tls) if tls is not None else Client(client)


def run_chunk(realise, key_data, batched, *shared):
    """Worker side: the chunk's outputs as NumPy arrays and this worker's compile time
    for it (0 when the program was already compiled in this process)."""
    keys = jax.random.wrap_key_data(key_data)
    exe, compile_s = program(realise, (keys,) + tuple(batched), shared, jax.devices()[0])
    out = exe(keys, *batched, *shared)
    return {k: np.asarray(v) for k, v in out.items()}, compile_s


def run_chunks(client, realise, shared, todo, on_done):
    """Submit the chunks ``todo`` (``index -> rows``, rows as :func:`~jaxdem.stochastic.driver._slice`
    gives them) and call ``on_done(index, values, seconds)`` as each finishes; returns the
    largest compile time a worker reported and how many tasks compiled."""
    from distributed import as_completed

    client = connect(client)
    shared_np = [jax.tree.map(np.asarray, a) for a in shared]
    shared_futures = client.scatter(shared_np, broadcast=True, hash=False) if shared_np else []
    futures, started = {}, {}
    for index, rows in todo.items():
        key_data = np.asarray(jax.random.key_data(rows[0]))
        batched = jax.tree.map(np.asarray, tuple(rows[1:]))
        future = client.submit(run_chunk, realise, key_data, batched, *shared_futures, pure=False)
        futures[future] = index
        started[index] = time.perf_counter()
    compile_s, compiled = 0.0, 0
    for future in as_completed(futures):
        index = futures[future]
        values, seconds = future.result()
        compile_s, compiled = max(compile_s, seconds), compiled + (seconds > 0)
        on_done(index, values, time.perf_counter() - started[index])
    return compile_s, compiled
