"""The Brazilian disc loaded over a narrow arc of its rim (calibration.lab.virtual_lab.loading_arc).

The platens hold only the rim disks within the arc's half-angle of the loading axis, as
the ISRM's curved jaws load a disc, instead of every disk its flats cut. Checked: which
disks are held, the named error for a bad angle, and that on the main job's material the
narrow arc localises the failure the flats spread: fewer bonds broken at the peak, a
smaller peak over the first crack. Specimens: the shipped 120-disk discs."""

from __future__ import annotations

import numpy as np
import pytest

import jaxdem  # noqa: F401  (float64)
from calibration.jobs.main_job import DISC_ARC, GRANITE, MAX_BREAKS
from calibration.jobs.report import disc_measures
from calibration.lab.strength import brazilian_specimen
from calibration.lab.virtual_lab import loading_arc, platen_system
from jaxdem.errors import InvalidParameterError

LAW = (2.49e10, 5.01e9, 5.80e4, 3.59e5, 0.5)  # kn, kt (N/m), N+, c (N), tan phi: about the main job's bonds


def _discs():
    return GRANITE.strength_specimens("disc", 120, (0, 1))[0]


def test_the_arc_holds_the_face_disks_within_its_half_angle():
    disc = _discs()[0]
    x = disc.packing.x - 0.5 * (disc.packing.x.min(axis=0) + disc.packing.x.max(axis=0))
    faces = disc.faces()
    for arc in (1e-3, 0.2, 0.5):
        cut = loading_arc(disc.packing, faces, arc)
        for face, kept in zip(faces[:2], cut[:2]):
            angle = np.arctan2(np.abs(x[face, 0]), np.abs(x[face, 1]))
            expected = face[(angle <= arc) | (angle == angle.min())]
            np.testing.assert_array_equal(kept, expected)
            assert kept.size >= 1 and set(kept) <= set(face)
        assert all(np.array_equal(a, b) for a, b in zip(cut[2:], faces[2:]))
    assert loading_arc(disc.packing, faces, 1e-3)[1].size == 1  # a point load: the disk nearest the axis


@pytest.mark.parametrize("arc", [0.0, -0.1, 2.0, np.nan])
def test_a_bad_arc_is_named(arc):
    with pytest.raises(InvalidParameterError, match="loading arc"):
        platen_system(_discs()[0], GRANITE.bond_reach, arc=arc)


def test_the_narrow_arc_localises_the_failure_the_flats_spread():
    closing = GRANITE.closing_gap * GRANITE.mean_radius
    measures = {}
    for arc in (None, DISC_ARC):
        tests = [brazilian_specimen(d, GRANITE.bond_reach, MAX_BREAKS, closing, arc=arc) for d in _discs()]
        measures[arc] = disc_measures({"disc": {"tests": tests, "records": [t.record(*LAW, 0.3) for t in tests]}})
    flats, arc = measures[None], measures[DISC_ARC]
    assert np.all(arc["cracked"] < 0.5 * flats["cracked"])  # measured: 0.20, 0.11 against 0.42, 0.60
    assert np.all(arc["ratio"] < flats["ratio"])  # 2.3, 1.5 against 9.5, 230
    assert np.all(arc["peak"] < flats["peak"]) and np.all(arc["drop"] >= 0.5)
