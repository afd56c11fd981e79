"""FHEM virtual UCS and Brazilian tests (calibration.lab.fhem) on small honeycombs.

Physics: the secant modulus of the glued rectangle (to 70 % of its peak strain) is the
cells' E (plus the penalty's compliance); peaks scale exactly with the interface strengths at a fixed c / T; the
fit gives back the lab's UCS and BTS; bad lab values and unreachable ratios are named."""

from __future__ import annotations

import numpy as np
import pytest

from calibration.jobs.fhem_fit import fit_fhem_strengths
from calibration.lab.fhem import fhem_brazilian, fhem_strength, fhem_uniaxial
from jaxdem.errors import InvalidParameterError

E, NU, TAN_PHI = 69e9, 0.26, 1.0


def test_specimens_are_cut_from_a_turned_honeycomb_with_glued_or_sliding_platens():
    """The honeycomb turned by 20 degrees and back is the one it was (to round-off); a
    specimen at 20 degrees has the flats of a disc on the axis; sliding platens prescribe
    the axial DOF of the flats only (and hold one bottom node sideways)."""
    from jaxdem.geometry.honeycomb import honeycomb_rectangle

    mesh = honeycomb_rectangle(3, 4, 1.0)
    back = mesh.turned(np.radians(20.0)).turned(np.radians(-20.0))
    np.testing.assert_allclose(back.edge_mid, mesh.edge_mid, atol=1e-13)
    np.testing.assert_allclose(np.concatenate(back.cells), np.concatenate(mesh.cells), atol=1e-13)
    glued, sliding = (fhem_brazilian(6, np.radians(20.0), platens=p) for p in ("glued", "sliding"))
    for test in (glued, sliding):
        flats = test.mesh.edge_mid[np.concatenate([test.bottom, test.top])]
        np.testing.assert_allclose(np.abs(flats[:, 1]), 0.5 * np.sqrt(3.0) * 6 * np.cos(0.35), rtol=1e-12)
    free = np.asarray(sliding.system.free).reshape(-1, 2)
    assert not free[sliding.top, 1].any() and free[sliding.top, 0].all() and (~free[sliding.bottom, 0]).sum() == 1
    assert not np.asarray(glued.system.free).reshape(-1, 2)[glued.top].any()
    with pytest.raises(InvalidParameterError, match="platens"):
        fhem_uniaxial(6, platens="rough")


@pytest.mark.slow
def test_uniaxial_modulus_is_the_cells_and_peaks_scale_with_the_strengths():
    test = fhem_uniaxial(6, np.radians(10.0))
    ucs, modulus, _ = fhem_strength(test, E, NU, 5e6, 1e7, TAN_PHI)
    # measured 1.008 at 8 cells: the penalty springs (alpha = 1e3) and the glued ends stiffen and soften by ~1 %
    assert modulus == pytest.approx(E, rel=0.03)
    twice, _, _ = fhem_strength(test, E, NU, 1e7, 2e7, TAN_PHI)
    assert twice == pytest.approx(2.0 * ucs, rel=1e-9)  # linear cells, a law homogeneous of degree one
    disc = fhem_brazilian(6, np.radians(10.0))
    bts = fhem_strength(disc, E, NU, 5e6, 2e7, TAN_PHI)[0]
    assert 1.0 < bts / 5e6 < 4.0  # tension-governed at c / T = 4 (measured 2.83 here, 1.52 at 8 cells)


@pytest.mark.slow
def test_fit_gives_back_the_lab_strengths_and_names_what_it_cannot_reach():
    """At 10 degrees this honeycomb reaches UCS/BTS of 8.67 (c/T = 2) to 9.03 (c/T = 12)
    only (measured): the fit is asked for 8.85 and must give back both strengths; 22 is out
    of its reach and named."""
    uniaxial, brazilian = [fhem_uniaxial(6, np.radians(10.0))], [fhem_brazilian(6, np.radians(10.0))]
    ucs_lab, bts_lab = 8.85 * 9e6, 9e6
    tensile, cohesion, ratio, evaluations = fit_fhem_strengths(uniaxial, brazilian, E, NU, ucs_lab, bts_lab, TAN_PHI,
                                                               bracket=(2.0, 12.0), tol=0.03)  # within the lab's 5 %
    assert ratio == pytest.approx(8.85, rel=0.03) and evaluations <= 12
    ucs = fhem_strength(uniaxial[0], E, NU, tensile, cohesion, TAN_PHI)[0]
    bts = fhem_strength(brazilian[0], E, NU, tensile, cohesion, TAN_PHI)[0]
    assert ucs == pytest.approx(ucs_lab, rel=0.03) and bts == pytest.approx(bts_lab, rel=1e-9)
    with pytest.raises(InvalidParameterError, match="lies outside"):
        fit_fhem_strengths(uniaxial, brazilian, E, NU, 200e6, 9e6, TAN_PHI, bracket=(2.0, 12.0))
    with pytest.raises(InvalidParameterError, match="lab BTS"):
        fit_fhem_strengths(uniaxial, brazilian, E, NU, 200e6, np.nan, TAN_PHI)


@pytest.mark.slow
def test_confinement_raises_the_strength_and_needs_sides():
    """A biaxial test: the rectangle's sides pressed by sigma_3, raised over ten increments
    with the platens held, then kept. On random cells with a steep Mohr-Coulomb line the
    peak axial stress rises at the slope q of a friction angle near the interfaces' (tan
    phi = 2.5: 68 deg, q = 27 for a continuum; measured 22.6 at 8 cells); a disc has no
    sides to press."""
    from jaxdem.errors import InvalidParameterError as Invalid

    test = fhem_uniaxial(6, mesh="voronoi", seed=0)
    ucs = fhem_strength(test, E, NU, 9e6, 9e6, 2.5)[0]
    confined = fhem_strength(test, E, NU, 9e6, 9e6, 2.5, confinement=0.05 * ucs)[0]
    slope = (confined - ucs) / (0.05 * ucs)
    assert 10.0 < slope < 40.0, slope
    with pytest.raises(Invalid, match="confinement"):
        fhem_strength(fhem_brazilian(6), E, NU, 5e6, 1e7, TAN_PHI, confinement=1e6)
