"""A study's Dask connection over TLS: the scheduler address and the three PEM files.

A scheduler speaks plain, unauthenticated TCP unless both sides use TLS, so the
connection refuses a ``tls://`` address without certificates, certificates with a
``tcp://`` address, and an incomplete or missing set of files, each by name; with a
full set it reaches a TLS-only cluster (certificates made for the test by
``distributed``'s ``Security.temporary``) and runs a study there.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from distributed import LocalCluster
from distributed.security import Security

from calibration.__main__ import build_parser
from jaxdem.errors import JaxdemError
from jaxdem.stochastic.dask_backend import connect, tls_files
from jaxdem.stochastic.driver import run_study


@pytest.fixture(scope="module")
def pem_files(tmp_path_factory):
    """CA certificate, certificate and key of a temporary TLS set-up, written to files."""
    sec = Security.temporary()
    folder = tmp_path_factory.mktemp("tls")
    paths = {}
    for name, text in (("ca", sec.tls_ca_file), ("cert", sec.tls_client_cert), ("key", sec.tls_client_key)):
        paths[name] = folder / f"{name}.pem"
        paths[name].write_text(text)
    return sec, paths


def test_tls_files_name_what_is_missing(tmp_path, pem_files):
    _, paths = pem_files
    assert tls_files() is None
    with pytest.raises(JaxdemError, match="missing: cert, key"):
        tls_files(paths["ca"])
    with pytest.raises(JaxdemError, match="does not exist"):
        tls_files(tmp_path / "nope.pem", paths["cert"], paths["key"])


def test_plain_and_tls_addresses_are_not_mixed(pem_files):
    _, paths = pem_files
    with pytest.raises(JaxdemError, match="TLS address"):
        connect("tls://127.0.0.1:1")
    with pytest.raises(JaxdemError, match="not a tls:// address"):
        connect("tcp://127.0.0.1:1", tls=tls_files(paths["ca"], paths["cert"], paths["key"]))


def test_the_study_command_takes_the_tls_files(pem_files):
    _, paths = pem_files
    args = build_parser().parse_args(["study", "--scheduler", "tls://host:8786", "--tls-ca-file", str(paths["ca"]),
                                      "--tls-cert", str(paths["cert"]), "--tls-key", str(paths["key"])])
    assert args.scheduler.startswith("tls://") and args.tls_key == paths["key"]


def weakest_link(key):
    """Strength of a chain of 50 Weibull(m = 6) links."""
    return {"strength": jnp.min(jax.random.weibull_min(key, 1.0, 6.0, (50,)))}


def test_a_study_runs_on_a_tls_only_cluster(pem_files, tmp_path):
    sec, paths = pem_files
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tls://", security=sec,
                      dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tls://")
        client = connect(cluster.scheduler_address, tls=tls_files(paths["ca"], paths["cert"], paths["key"]))
        try:
            result = run_study(weakest_link, 16, seed=3, chunk=8, client=client, store=tmp_path / "store")
        finally:
            client.close()
    local = run_study(weakest_link, 16, seed=3, chunk=8)
    np.testing.assert_array_equal(np.asarray(result.values["strength"]), np.asarray(local.values["strength"]))
