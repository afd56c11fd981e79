"""Monte Carlo studies on a Dask cluster: a LocalCluster of 2 worker processes on this machine.

The numbers equal a single-process study's bit for bit (same keys, same chunk shapes,
same CPU); a worker killed mid-study is survived, and the chunks finished before the
kill are neither lost nor recomputed.
"""

import os
import signal
import threading
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from distributed import Client, LocalCluster

from jaxdem.stochastic import programs
from jaxdem.stochastic.driver import run_study


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as c:
        yield c


def weakest_link(key, strengths_scale):
    """Strength of a chain of 400 Weibull(m = 6) links, and the mean link."""
    s = strengths_scale * jax.random.weibull_min(key, 1.0, 6.0, (400,))
    return {"strength": jnp.min(s), "mean": jnp.mean(s)}


def slow_chain(key):
    """A realisation that takes a while (about 0.1 s): 300 products of a 120 x 120 matrix."""
    x = jax.random.normal(key, (120, 120))
    x = jax.lax.fori_loop(0, 300, lambda i, x: jnp.tanh(x @ x.T / 120.0), x)
    return {"value": jnp.sum(x)}


def test_dask_study_equals_the_single_process_study_bit_for_bit(client, tmp_path):
    shared = (jnp.asarray(2.5),)
    local = run_study(weakest_link, 40, seed=3, chunk=8, shared=shared, progress=False)
    spread = run_study(weakest_link, 40, seed=3, chunk=8, shared=shared, progress=False, client=client,
                       store=tmp_path / "store")
    for k in local.values:
        assert np.array_equal(spread.values[k], local.values[k])
    assert np.array_equal(spread.realisations, np.arange(40)) and spread.computed == 40
    assert len(list((tmp_path / "store").glob("chunk_*.npz"))) == 5
    # the workers that ran it keep its program: a second study of the same shapes compiles nothing
    again = run_study(weakest_link, 40, seed=4, chunk=8, shared=shared, progress=False, client=client)
    assert again.compiled == 0 and again.compile_s == 0.0


@pytest.mark.slow
def test_a_killed_worker_loses_at_most_its_chunk(client, tmp_path):
    store = tmp_path / "store"
    n, chunk = 24, 2
    reference = run_study(slow_chain, n, seed=1, chunk=chunk, progress=False)
    pids = list(client.run(os.getpid).values())
    seen = {}

    def kill_one_when_chunks_are_done():
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            files = sorted(store.glob("chunk_*.npz"))
            if len(files) >= 3:
                seen.update({f.name: f.stat().st_mtime_ns for f in files})
                os.kill(pids[0], signal.SIGKILL)
                return
            time.sleep(0.02)

    killer = threading.Thread(target=kill_one_when_chunks_are_done)
    killer.start()
    result = run_study(slow_chain, n, seed=1, chunk=chunk, store=store, progress=False, client=client)
    killer.join()
    assert seen, "the study finished before a worker could be killed"
    assert np.array_equal(result.values["value"], reference.values["value"])
    # the chunks stored before the kill were not computed again
    assert all((store / name).stat().st_mtime_ns == mtime for name, mtime in seen.items())


def test_devices_and_a_client_are_refused_together(client):
    with pytest.raises(ValueError, match="workers' devices"):
        run_study(weakest_link, 4, shared=(jnp.asarray(1.0),), client=client, devices="all", progress=False)


def test_a_partial_of_a_module_function_is_compiled_once_per_shape():
    import functools

    programs._programs.clear()
    first = run_study(functools.partial(weakest_link), 16, chunk=8, shared=(jnp.asarray(1.0),), progress=False)
    second = run_study(functools.partial(weakest_link), 16, seed=5, chunk=8, shared=(jnp.asarray(2.0),),
                       progress=False)
    assert first.compiled == 1 and second.compiled == 0
    other_shape = run_study(functools.partial(weakest_link), 16, chunk=4, shared=(jnp.asarray(2.0),), progress=False)
    assert other_shape.compiled == 1
