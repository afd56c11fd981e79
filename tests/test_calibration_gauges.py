"""A scaled model with gauges: synthetic readings with known springs plus noise, recovered
inside the reported uncertainty; what displacements alone cannot determine is named."""

import numpy as np
import pytest

from calibration import Parameter, ParameterSet, fit
from calibration.lab.virtual_lab import gauge_test

KN, KT = 1.0, 0.3


@pytest.fixture(scope="module")
def model():
    run, gauges = gauge_test()
    truth = np.asarray(run(KN, KT))
    n_u = 2 * len(gauges)
    sigma = np.concatenate([np.full(n_u, 0.01 * np.sqrt(np.mean(truth[:n_u] ** 2))),
                            np.full(2, 0.01 * np.abs(truth[n_u:]).max())])  # 1 % gauges and load cell
    return run, truth, sigma, n_u


@pytest.mark.slow
def test_noisy_gauges_recover_the_springs_within_their_uncertainty(model):
    run, truth, sigma, _ = model
    start = ParameterSet((Parameter("kn", 3 * KN), Parameter("kt", KT / 3)))
    scores = []
    for seed in range(8):
        data = truth + sigma * np.random.default_rng(seed).standard_normal(truth.size)
        result = fit(lambda p: (run(p["kn"], p["kt"]) - data) / sigma, start, max_steps=40, progress=False)
        assert result.reached and result.converged
        scores += [(result.values["kn"] - KN) / result.std["kn"], (result.values["kt"] - KT) / result.std["kt"]]
    scores = np.abs(scores)
    # measured: every |error| / std below 1.7; 10 of 16 within one std (68 % expected); std 1.1 % on k_n
    assert scores.max() < 3.0 and 0.4 <= np.mean(scores < 1.0) <= 0.9


def test_displacements_alone_leave_the_stiffness_scale_undetermined(model):
    run, truth, sigma, n_u = model
    start = ParameterSet((Parameter("kn", 3 * KN), Parameter("kt", KT / 3)))
    result = fit(lambda p: (run(p["kn"], p["kt"])[:n_u] - truth[:n_u]) / sigma[:n_u], start, max_steps=40,
                 progress=False)
    # under displacement control the gauges see k_t / k_n only: scaling both is a flat direction
    assert len(result.flat_directions) == 1
    direction = result.flat_directions[0]
    assert abs(abs(direction["kn"]) - np.sqrt(0.5)) < 1e-3 and np.sign(direction["kn"]) == np.sign(direction["kt"])
