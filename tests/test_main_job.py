"""The main job end to end on the small material (two packings per ensemble), with the
granite's UCS lowered to 27 MPa, towards the small material's reach (UCS/BTS = 3.0): every
stage runs, the elastic stage hits the ensemble-mean E and nu, the strength stage fits
ensemble means of the exact brittle strengths (three LM steps here), the twins'
prediction is linear in the platen path, the outputs are written and each fit leaves a
finished checkpoint."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from calibration.__main__ import main
from calibration.jobs.main_job import SMALL, run_main_job
from calibration.lab.material import LAB, MAIN_JOB_LAW

pytestmark = pytest.mark.slow  # the slow tier (README, "Tests")


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    lab = tmp_path_factory.mktemp("lab")
    shutil.copy(LAB.parent / "tunnel_gauges.csv", lab)
    (lab / "lab.toml").write_text(LAB.read_text().replace("results = { UCS = 200 }", "results = { UCS = 27.0 }"))
    out = tmp_path_factory.mktemp("granite")
    return out, run_main_job(out, lab / "lab.toml", material=SMALL, max_steps=10, strength_steps=3)


def test_stages_reach_their_targets(job):
    _, stages = job
    assert stages["elastic"]["result"].reached
    assert np.abs(stages["elastic"]["result"].residuals).max() < 1e-6  # in units of the 1 % uncertainty
    strength = stages["strength"]
    values = strength["result"].values
    achieved = np.asarray(strength["model"](values))
    members = [np.asarray(m) for m in strength["members"](values)]
    np.testing.assert_allclose(achieved, [m.mean() for m in members], rtol=1e-12)  # the fit sees ensemble means
    history = strength["result"].history
    assert history[-1]["loss"] <= history[0]["loss"]  # three LM steps from the scan's start do not get worse
    assert stages["scaled_model"]["result"].values["kn"] > 0


def test_the_prediction_is_linear_in_the_platen_path(job):
    """The twins are linear elastic: step k of 4 reads k/4 of the last step (round-off)."""
    _, stages = job
    for twin in stages["prediction"]["twins"].values():
        readings = twin["readings"]  # (packings, steps, gauges)
        steps = readings.shape[1]
        np.testing.assert_allclose(readings, readings[:, -1:] * (np.arange(1, steps + 1) / steps)[None, :, None],
                                   rtol=1e-9, atol=1e-20)
        assert len(twin["disks"]) == len(SMALL.seeds)


def test_outputs_and_checkpoints(job):
    out, stages = job
    for name in ("report.md", "result.json", "gauges.png", "strength.png", "history.png"):
        assert (out / name).stat().st_size > 0
    saved = json.loads((out / "result.json").read_text())
    assert saved["elastic"]["values"] == pytest.approx(stages["elastic"]["result"].values, rel=1e-12)
    report = (out / "report.md").read_text()
    for section in ("UCS/BTS", "## Specimens", "## Targets", "## 3. The scaled model predicted", "Cross-check"):
        assert section in report
    assert len(list(out.glob("*.eqx"))) >= 3  # a checkpoint per stage: a killed run resumes
    assert list(out.glob("elastic-*.done"))  # a converged stage: a rerun only reports it


def test_demo_command_names_bad_lab_data(tmp_path):
    bad = tmp_path / "lab.toml"
    bad.write_text('[[test]]\nname = "e"\ntype = "elastic"\nresults = { E = nan, nu = 0.26 }\n'
                   'uncertainty = { E = 0.01, nu = 0.02 }\n')
    assert main(["demo", "--out", str(tmp_path / "out"), "--lab", str(bad)]) == 2


def test_the_benchmarks_law_is_the_shipped_main_jobs_result():
    """The benchmarks' springs and bonds (:data:`calibration.lab.material.MAIN_JOB_LAW`) are
    the shipped report's, to the five digits they are written with."""
    saved = json.loads((Path(__file__).parents[1] / "reports" / "main_job" / "result.json").read_text())
    fitted = {**saved["elastic"]["values"], **saved["strength"]["values"]}
    assert MAIN_JOB_LAW[:4] == pytest.approx([fitted[k] for k in ("kn", "kt", "tensile", "cohesion")], rel=5e-5)
