"""The main job end to end on small virtual tests, with the granite's UCS lowered into the
small material's reach (UCS/BTS = 2.8; the scan reaches 2.5-3.0): every stage runs, the
elastic stage hits E and nu, the strength stage UCS and BTS within 2 %, the outputs are
written and each stage leaves a finished checkpoint."""

import json
import shutil

import numpy as np
import pytest

from calibration.__main__ import main
from calibration.main_job import LAB, SMALL, run_main_job


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    lab = tmp_path_factory.mktemp("lab")
    shutil.copy(LAB.parent / "tunnel_gauges.csv", lab)
    (lab / "lab.toml").write_text(LAB.read_text().replace("results = { UCS = 200 }", "results = { UCS = 25.2 }"))
    out = tmp_path_factory.mktemp("granite")
    return out, run_main_job(out, lab / "lab.toml", material=SMALL, max_steps=10)


def test_stages_reach_their_targets(job):
    _, stages = job
    assert stages["elastic"]["result"].reached
    assert np.abs(stages["elastic"]["result"].residuals).max() < 1e-6  # in units of the 1 % uncertainty
    strength = stages["strength"]
    achieved = np.asarray(strength["model"](strength["result"].values))
    assert np.abs(achieved / np.array([25.2e6, 9e6]) - 1.0).max() < 0.02  # measured
    assert stages["scaled_model"]["result"].values["kn"] > 0


def test_outputs_and_checkpoints(job):
    out, stages = job
    for name in ("report.md", "result.json", "gauges.png", "strength.png", "history.png"):
        assert (out / name).stat().st_size > 0
    saved = json.loads((out / "result.json").read_text())
    assert saved["elastic"]["values"] == pytest.approx(stages["elastic"]["result"].values, rel=1e-12)
    report = (out / "report.md").read_text()
    assert "UCS/BTS" in report and "Stage 1 / stage 2 springs" in report
    assert len(list(out.glob("*.eqx"))) >= 3  # a checkpoint per stage: a killed run resumes
    assert list(out.glob("elastic-*.done"))  # a converged stage: a rerun only reports it


def test_demo_command_names_bad_lab_data(tmp_path):
    bad = tmp_path / "lab.toml"
    bad.write_text('[[test]]\nname = "e"\ntype = "elastic"\nresults = { E = nan, nu = 0.26 }\n'
                   'uncertainty = { E = 0.01, nu = 0.02 }\n')
    assert main(["demo", "--out", str(tmp_path / "out"), "--lab", str(bad)]) == 2
