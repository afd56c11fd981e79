"""The main job names bad lab files before any virtual test runs: each case is a copy of
the shipped granite lab file with one fault, and ``python -m calibration demo --lab`` must
end with exit status 2 and a message that names the fault, and leave no checkpoint (no
stage began)."""

import shutil
from dataclasses import replace

import pytest

from calibration.__main__ import build_parser, demo_material, main
from calibration.jobs.main_job import GRANITE, SMALL
from calibration.lab.material import LAB

CASES = [
    ("BTS = 9 }", "BTS = nan }", "not a finite number"),
    ('units = { UCS = "MPa" }', 'units = { UCS = "bar" }', "unknown unit 'bar'"),
    ('curve = "tunnel_gauges.csv"', 'curve = "missing.csv"', "does not exist"),
    ('type = "tension"', 'type = "elastic"', "needs a lab test of type 'tension'"),
    ("[[test]]\nname = \"elastic\"", "[[test]\nname = \"elastic\"", "cannot read the lab file"),
    ("UCS = 200 }", "UCS = -200 }", "UCS must be positive"),
    ("nu = 0.26 }", "nu = 0.7 }", "lies outside -1 < nu < 1/2"),
    ("nu = 0.26 }", "nu = 0.4 }", "outside what a bonded disk material reaches, -1 < nu < 1/3"),
    ("KIC = 1.31 }", "KIC = -1.31 }", "KIC must be positive"),
    ('type = "failure"', 'type = "fracture"', "type must be one of"),
]


@pytest.mark.parametrize("old, new, message", CASES)
def test_a_bad_lab_file_is_named_before_any_virtual_test(tmp_path, capsys, old, new, message):
    for curve in ("tunnel_gauges.csv", "tunnel_failure.csv"):
        shutil.copy(LAB.parent / curve, tmp_path)
    text = LAB.read_text()
    assert old in text
    (tmp_path / "lab.toml").write_text(text.replace(old, new, 1))
    assert main(["--no-compile-cache", "demo", "--out", str(tmp_path / "out"), "--lab", str(tmp_path / "lab.toml"),
                 "--small"]) == 2
    assert message in capsys.readouterr().err
    assert not list((tmp_path / "out").glob("*"))  # named before the first stage


def test_twins_sets_the_failure_resolution_and_rejects_a_radius_that_is_not_positive(capsys):
    """``--twins`` (mm) replaces the material's twin radii, the first taken through failure;
    zero, a negative, NaN or infinite radius is an argument error (exit status 2) that names the option."""
    parser = build_parser()
    assert demo_material(parser.parse_args(["demo"])) == GRANITE
    assert demo_material(parser.parse_args(["demo", "--small", "--twins", "6", "8"])).twins == (6e-3, 8e-3)
    assert demo_material(parser.parse_args(["demo", "--twins", "2.5"])) == replace(GRANITE, twins=(2.5e-3,))
    assert demo_material(parser.parse_args(["demo", "--small"])) == SMALL
    for bad in ("0", "-2.5", "nan", "inf"):
        with pytest.raises(SystemExit) as exit_:
            parser.parse_args(["demo", "--twins", bad])
        assert exit_.value.code == 2 and "--twins" in capsys.readouterr().err
