"""The main job end to end on the small material (two packings per ensemble, 60-disk
strength specimens, 8 mm twins): every stage runs, the elastic stage hits the
ensemble-mean E and nu, the strength stage the ensemble-mean UCS and direct tensile
strength read at their peaks, the twins' elastic prediction is linear in the platen path,
their failure records are consistent with the JAX loads, ``result.json``'s summary has
its schema, and the outputs are written."""

import json

import jax
import numpy as np
import pytest

from calibration.fitting.labdata import load_lab
from calibration.jobs.main_job import SMALL, run_main_job
from calibration.lab.material import LAB
from calibration.lab.scaled_model import Tunnel, TunnelFailure, tunnel_twin

pytestmark = pytest.mark.slow  # the slow tier (docs/development.md, "Tests")

QUANTITIES = ("E", "nu", "UCS", "tensile strength", "Brazilian peak", "crown_uy", "invert_uy", "convergence", "load",
              "first crack load", "peak load")
ROW = {"quantity", "reference", "model", "standard_error", "relative_error", "goal", "reached"}


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    out = tmp_path_factory.mktemp("granite")
    return out, run_main_job(out, LAB, material=SMALL, max_steps=10, strength_steps=8)


def test_stages_reach_their_targets(job):
    _, stages = job
    assert stages["elastic"]["result"].reached
    assert np.abs(stages["elastic"]["result"].residuals).max() < 1e-6  # in units of the 1 % uncertainty
    strength = stages["strength"]
    values = strength["result"].values
    achieved = np.asarray(strength["model"](values))
    members = [np.asarray(m) for m in strength["members"](values).values()]
    np.testing.assert_allclose(achieved, [m.mean() for m in members], rtol=1e-12)  # the fit sees ensemble means
    assert strength["result"].reached
    assert np.abs(strength["result"].residuals).max() < 0.5  # UCS and tensile strength within half their sigma


def test_the_elastic_prediction_is_linear_in_the_platen_path(job):
    """The twins' elastic path: step k of 4 reads k/4 of the last step (round-off)."""
    _, stages = job
    for twin in stages["prediction"]["twins"].values():
        readings = twin["readings"]  # (packings, steps, gauges)
        steps = readings.shape[1]
        np.testing.assert_allclose(readings, readings[:, -1:] * (np.arange(1, steps + 1) / steps)[None, :, None],
                                   rtol=1e-9, atol=1e-20)


def test_the_failure_records_hold_together(job):
    """The first crack comes before the peak, the path starts at the first crack, the
    unsettled events are counted among the events, and the JAX loads at the records'
    states are the host engine's (the adjoint's primal). The twins' bonds are the fitted
    ones scaled to the twins' disk radius (8 mm disks, 5 mm fitted: 1.6 times)."""
    _, stages = job
    failure, fitted = stages["failure"], stages["strength"]["result"].values
    assert failure["radius"] == SMALL.twins[0]
    np.testing.assert_allclose(failure["bonds"], [1.6 * fitted["tensile"], 1.6 * fitted["cohesion"]], rtol=1e-12)
    for record in failure["records"]:
        assert 0 < record["first_crack"]["load"] <= record["peak"]["load"]
        assert record["path"]["load"][0] == pytest.approx(record["first_crack"]["load"], rel=1e-12)
        np.testing.assert_allclose(record["jax_loads"], [record["first_crack"]["load"], record["peak"]["load"]],
                                   rtol=1e-10)  # measured 1e-14
        assert record["bracketed"]
        assert record["order"][0] == record["first_crack"]["zone"]
        assert 0 <= record["unsettled"]["to_peak"] <= record["unsettled"]["events"] <= record["events"]


def test_result_summary_schema_in_si(job):
    out, _ = job
    saved = json.loads((out / "result.json").read_text())
    rows = {row["quantity"]: row for row in saved["summary"]}
    for q in QUANTITIES:
        assert ROW <= set(rows[q]), q
    for q in ("UCS", "tensile strength", "Brazilian peak", "UCS, 120-disk rectangles",
              "tensile strength, 120-disk rectangles"):
        assert "reading" in rows[q]
    assert rows["UCS, 120-disk rectangles"]["reference"] == rows["UCS"]["reference"]
    assert rows["UCS, 120-disk rectangles"]["model"] != rows["UCS"]["model"]  # other specimens, not the fitted ones
    assert rows["E"]["reference"] == pytest.approx(69e9)
    assert rows["UCS"]["reference"] == pytest.approx(200e6)
    assert rows["tensile strength"]["reference"] == pytest.approx(6.9e6)
    assert rows["E"]["reached"] and rows["nu"]["reached"]
    assert abs(rows["crown_uy"]["reference"]) < 1e-3  # metres
    failure = next(t for t in load_lab(LAB) if t.type == "failure")  # the reference of the failure loads
    for q, key in (("first crack load", "first_crack"), ("peak load", "peak")):
        assert rows[q]["reference"] == pytest.approx(failure.results[key], rel=1e-12)
        assert rows[q]["reference_standard_error"] == pytest.approx(
            failure.results[key] * failure.uncertainty[key], rel=1e-12)
        assert rows[q]["reached"] == (abs(rows[q]["relative_error"]) <= rows[q]["goal"])
    assert rows["crack initiation / UCS"]["goal"] == [0.3, 0.47] and "lateral strain" in rows[
        "crack initiation / UCS"]["reading"]
    for reading in saved["crack_initiation"]:  # between the first break and the record's peak
        assert 0.0 < reading["first_crack_ratio"] <= reading["ratio"] <= 1.0
        assert reading["stress"] == pytest.approx(reading["ratio"] * reading["peak"], rel=1e-12)
    for name in ("report.md", "result.json", "gauges.png", "strength.png", "failure.png", "cracks.png", "history.png"):
        assert (out / name).stat().st_size > 0
    assert list(out.glob("strength-*.done"))  # a converged fit: a rerun only reports it


def test_failure_gradients_match_central_differences():
    """d(first crack, peak)/d(log N+, log c, tan phi) of a small twin from the adjoint at the
    record's state against central differences of whole saw-tooth runs whose break
    sequence and crack states stay the record's (steps 1e-6 in log N+ and log c, 1e-3 in
    tan phi). Measured, relative to the largest derivative of each load: 8e-10 (the host
    engine's loads agree with the JAX solve of their state to 1e-15). tan phi enters only
    through the friction of the two cracks slipping at the peak: d peak / d tan phi is
    3e-5 of d peak / d log N+ (measured 362.25 against central differences of 362.25 at a
    step of 1e-3, 360 at 1e-4, and round-off, 2e-10 of the load, at 1e-6)."""
    tunnel = Tunnel(0.3, 0.05, 1e-4, 4, 1.0)
    twin, _ = tunnel_twin(tunnel, 8e-3, 0, 0.15, 0.82)
    test = TunnelFailure(tunnel, twin, 1.0, 0.05)
    kn, kt, theta = 5.1e10, 1.0e10, np.array([np.log(9e4), np.log(6e5), 0.5])

    def law(th):
        return kn, kt, jax.numpy.exp(th[0]), jax.numpy.exp(th[1]), th[2]

    record = test.run(*map(float, law(theta)))

    def loads(th):
        return jax.numpy.stack([test.first_crack(record, *law(th)), test.peak(record, *law(th))])

    adjoint = np.asarray(jax.jacfwd(loads)(theta))
    central = np.zeros_like(adjoint)
    for k, h in enumerate((1e-6, 1e-6, 1e-3)):
        runs = [test.run(*map(float, law(theta + s * h * np.eye(3)[k]))) for s in (1.0, -1.0)]
        for run in runs:  # the difference quotient of one state
            assert run.peak == record.peak and np.array_equal(run.crack, record.crack)
        central[:, k] = [(runs[0].load[0] - runs[1].load[0]) / (2 * h),
                         (runs[0].peak_load - runs[1].peak_load) / (2 * h)]
    error = np.abs(adjoint - central) / np.abs(adjoint).max(axis=1, keepdims=True)
    assert error.max() < 1e-7
    assert abs(adjoint[1, 2] - central[1, 2]) < 1e-3 * abs(adjoint[1, 2])  # the friction's share is seen, not zero
