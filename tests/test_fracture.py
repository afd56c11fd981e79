"""Where cracks start: notched beams in three-point bending and Brazilian discs, both
models, hard laws (the paper's secant iteration), small sizes."""

import numpy as np
import pytest
from fracture_cases import fhem_brazilian, fhem_notched_beam, first_broken, spfc_brazilian, spfc_notched_beam

from jaxdem.solve.incremental import run_fhem, run_spfc


@pytest.mark.slow
def test_spfc_notched_beam_cracks_at_the_notch_tip():
    system, law, path, points, (mid, tip), state = spfc_notched_beam()
    r = run_spfc(system, law, path, solver="secant", state=state)
    first, step = first_broken(r)
    assert step > 0 and first.size >= 1
    # measured: one bond at (24.0, 5.2), the notch tip being at (23.5, 5.2)
    assert np.all(np.abs(points[first, 0] - mid) <= 1.0) and np.all(np.abs(points[first, 1] - tip) <= 1.0)


def test_spfc_brazilian_disc_splits_along_the_loaded_diameter():
    strengths = []
    for across in (11, 15):
        system, law, path, points, diameter = spfc_brazilian(across, steps=60, squeeze=8e-3 * across)
        r = run_spfc(system, law, path, solver="secant")
        first, step = first_broken(r)
        radius = diameter / 2
        assert np.asarray(r.converged).all() and step > 0
        # measured: |x| <= 0.23 R, |y| <= 0.47 R: the centre of the loaded diameter, not the platens
        assert np.abs(points[first, 0]).max() < 0.3 * radius and np.abs(points[first, 1]).max() < 0.5 * radius
        load = -float(np.asarray(r.reaction)[step - 1, -1, 1])
        strengths.append(2 * load / (np.pi * diameter) / (1e-3 / 2.0))  # sigma_t at first crack / (N+ / 2r)
    # measured: 1.387 and 1.393 (1.241 at 7 disks across, 1.410 at 19): converged to ~1 %
    assert strengths[0] == pytest.approx(1.39, abs=0.02) and strengths[1] == pytest.approx(strengths[0], rel=0.02)


@pytest.mark.slow
def test_fhem_notched_beam_cracks_at_the_notch_tip():
    system, params, law, path, points, (mid, tip), state = fhem_notched_beam()
    r = run_fhem(system, params, law, path, solver="secant", state=state)
    first, step = first_broken(r)
    assert step > 0 and first.size >= 1
    # measured: the interface at (13.0, 3.0), next to the notch tip at (13.9, 3.0)
    assert np.all(np.abs(points[first, 0] - mid) <= 1.0) and np.all(np.abs(points[first, 1] - tip) <= 1.0)


def test_fhem_brazilian_disc_splits_along_the_loaded_diameter():
    system, params, law, path, points = fhem_brazilian(8, steps=40, squeeze=2e-2)
    r = run_fhem(system, params, law, path, solver="secant")
    first, step = first_broken(r)
    assert step > 0 and first.size >= 1
    # measured: 10 interfaces with |x| <= 0.11, |y| <= 0.56 of the radius
    assert np.abs(points[first, 0]).max() < 0.2 and np.abs(points[first, 1]).max() < 0.6
