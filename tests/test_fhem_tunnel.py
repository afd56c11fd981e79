"""The FHEM's failure record of the scaled block (calibration.lab.fhem_tunnel) and the
softening interfaces' fit to a UCS and a direct tensile strength
(calibration.jobs.fhem_fit.fit_fhem_softening), on coarse random cells.

Physics: before its first event the block is linear elastic, so the record's first point
lies on the elastic line of the lab's gauge record (the FHEM on a 16 cells/R honeycomb)
within the penalty's compliance and the coarse mesh; the first event comes before the
peak and the gauges follow the squeeze (the crown moves down, the opening widens); a
rectangle pulled apart fails near its interfaces' cut-off; the fixed point gives back the
strengths it is asked for."""

from __future__ import annotations

import numpy as np
import pytest

from calibration.fitting.labdata import load_lab
from calibration.jobs.fhem_fit import fit_fhem_softening, softening_strengths
from calibration.lab.fhem import InterfaceLaw, fhem_uniaxial
from calibration.lab.fhem_tunnel import fhem_failure_record
from calibration.lab.material import LAB
from calibration.lab.scaled_model import Tunnel, zone

E, NU = 69e9, 0.26
LAW = InterfaceLaw(tensile=7e6, cohesion=30e6, tan_phi=1.0, fracture_energy=25.0)


@pytest.fixture(scope="module")
def record():
    return fhem_failure_record(Tunnel(), 3, 0, E, NU, LAW, teeth=4)


def test_the_record_starts_on_the_elastic_line_and_holds_together(record):
    """Load per squeeze at the first event against the lab's elastic record: measured
    -0.12 % on this 3 cells/R mesh."""
    rec, (mesh, saw) = record
    gauges = next(t for t in load_lab(LAB) if t.type == "gauges").curve
    stiffness = gauges["load"][-1] / gauges["squeeze"][-1]
    path = rec["path"]
    assert path["load"][0] == pytest.approx(rec["first_crack"]["load"], rel=1e-5)  # the path is kept to 6 digits
    assert path["load"][0] / path["travel"][0] == pytest.approx(stiffness, rel=0.02)
    assert 0 < rec["first_crack"]["load"] <= rec["peak"]["load"]
    assert rec["first_crack"]["zone"] == zone(rec["first_crack"]["point"], Tunnel())
    assert rec["bracketed"] and rec["events"] == saw.load.size
    crown, invert, convergence = rec["peak"]["gauges"]
    assert crown < 0 and convergence > 0 and abs(invert) < abs(crown)  # the bottom platen holds the invert
    assert set(rec["order"]) <= set(rec["zone_load"]) and len(rec["cracks"]["points"]) == int(saw.cracked.sum())


@pytest.mark.slow  # 20 s: the default tier keeps the record's test
def test_the_softening_fit_gives_back_the_strengths_it_is_asked_for():
    """A 3-cell rectangle: the law's own strengths as targets, the fit started 20 % off in
    T and c, back within 2 % (measured: 3 iterations; DTS / T 0.986)."""
    rectangles = [fhem_uniaxial(3, a=0.05 / (3 * np.sqrt(3.0)), mesh="voronoi", seed=0)]
    target = softening_strengths(rectangles, E, NU, LAW, teeth=4)
    ucs, dts = float(target["UCS"].mean()), float(target["DTS"].mean())
    assert 0.9 * LAW.tensile < dts <= LAW.tensile  # pulled apart, the rectangle fails near the cut-off
    start = InterfaceLaw(0.8 * LAW.tensile, 1.2 * LAW.cohesion, LAW.tan_phi, LAW.fracture_energy)
    law, strengths, iterations = fit_fhem_softening(rectangles, E, NU, ucs, dts, start, teeth=4)
    assert strengths["UCS"].mean() == pytest.approx(ucs, rel=0.02)
    assert strengths["DTS"].mean() == pytest.approx(dts, rel=0.02)
    assert 1 < iterations <= 8
