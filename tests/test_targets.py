"""The four-target fit (calibration.jobs.targets): E, nu, UCS and BTS together with bonds across gaps.

The root finder against a closed-form ratio; the fit on the shipped 60-disk specimens
(two packings): every target within its lab uncertainty, the BTS exactly the lab's (the
first crack is linear in N+), the UCS at the fitted law where homogeneity puts it, a
rerun that resumes without a single virtual test, and N+ set again on larger specimens
without the ratio stage."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from calibration.jobs.targets import SMALL_TARGETS, TargetFit, TargetSetup, run_targets, solve_ratio
from jaxdem.errors import InvalidParameterError


def _reading(rho):
    return {"UCS": [3.0 * rho**0.8, 3.2 * rho**0.8], "BTS": [1.0, 1.2], "UCS bracketed": [True, True]}


@pytest.mark.parametrize("root", [2.0, 7.0, 40.0])  # below, inside and above the bracket (5, 10)
def test_ratio_root_from_either_side_and_resumed(root):
    goal = float(np.mean(_reading(root)["UCS"]) / 1.1)
    calls, store = [], {}

    def evaluate(rho):
        calls.append(rho)
        return _reading(rho)

    rho = solve_ratio(evaluate, goal, (5.0, 10.0), 1e-4, 12, store)
    assert abs(np.log(rho / root)) * 0.8 <= 1e-4 and len(calls) <= 9 and len(store) == len(calls)
    assert solve_ratio(lambda r: pytest.fail("evaluated again"), goal, (5.0, 10.0), 1e-4, 12, store) == rho
    if root > 10.0:  # the bracket alone, two evaluations, does not reach it
        with pytest.raises(RuntimeError, match="within 2 evaluations"):
            solve_ratio(_reading, goal, (5.0, 10.0), 1e-4, 2, {})


@pytest.mark.parametrize("bad", [{"reach": 0.0}, {"bracket": (10.0, 5.0)}, {"bracket": (0.0, 5.0)},
                                 {"bracket": (5.0,)}, {"tolerance": 0.0}, {"evaluations": 1},
                                 {"bts_platens": "rough"}, {"final_disks": 0}])
def test_bad_setup_is_named(bad):
    with pytest.raises(InvalidParameterError, match=f"TargetSetup.{next(iter(bad))} "):
        TargetSetup(**bad)


@pytest.mark.slow
def test_four_targets_on_small_specimens(tmp_path, monkeypatch):
    result = run_targets(tmp_path, setup=SMALL_TARGETS)
    targets, lab = result["targets"], result["lab"]
    assert all(targets[k]["within"] for k in ("E", "nu", "UCS", "BTS")), {k: t["mean"] for k, t in targets.items()}
    assert abs(targets["BTS"]["mean"] / lab["BTS"] - 1.0) < 1e-9  # linear in N+: exact (measured 1e-15)
    ratio = targets["UCS"]["mean"] / targets["BTS"]["mean"] / (lab["UCS"] / lab["BTS"])
    assert abs(np.log(ratio)) < 0.03  # tolerance 0.02 plus the located peak's homogeneity (measured 0.4 %)
    assert result["bracketed"]["UCS"] == 2 and result["c_over_tensile"] > 1.0
    assert (tmp_path / "report.md").read_text().count("| yes |") == 4
    evaluate = TargetFit.evaluate
    monkeypatch.setattr(TargetFit, "evaluate", lambda *a, **k: pytest.fail("a resumed fit ran a virtual test"))
    again = run_targets(tmp_path, setup=SMALL_TARGETS)
    assert again["law"] == result["law"] and json.loads((tmp_path / "result.json").read_text())["law"] == result["law"]
    # N+ set on specimens of another size: the ratio stage is reused, only the fitted law's tests run there
    # (smaller ones here, the cheapest shipped: the stage does not care which way the size goes)
    monkeypatch.setattr(TargetFit, "evaluate", lambda self, *law, disc_peaks=False: evaluate(self, *law, disc_peaks=True)
                        if disc_peaks else pytest.fail("the ratio stage ran again"))
    other = run_targets(tmp_path, setup=replace(SMALL_TARGETS, final_disks=40))
    assert other["c_over_tensile"] == result["c_over_tensile"] and other["final_disks"] == 40
    assert abs(other["targets"]["BTS"]["mean"] / lab["BTS"] - 1.0) < 1e-9
    assert other["law"]["tensile"] != result["law"]["tensile"]
