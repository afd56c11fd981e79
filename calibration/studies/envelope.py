"""The strength envelope of a bonded material: biaxial peaks at several confinements, its
Mohr-Coulomb friction angle and cohesion, and its Hoek-Brown ``m_i``.

A rock is calibrated on more than UCS and BTS: its friction angle and Hoek-Brown ``m_i``
come from the envelope of peak axial stress ``sigma_1`` against confinement ``sigma_3``
(compression positive, stresses per unit thickness for a 2D slice). Each point here is a
biaxial test (:func:`calibration.lab.virtual_lab.biaxial_test`: glued platens, the sides
pressed by ``sigma_3`` from the first increment on) of the hard brittle law (the paper's
secant iteration on a path resolved to ``resolution`` of the peak strain), on every
specimen of an ensemble; bonds may have width (``joint``, flat joints). The fits are the
standard linear regressions:

- Mohr-Coulomb: ``sigma_1 = sigma_c + q sigma_3`` with ``q = (1 + sin phi) / (1 - sin phi)``
  and cohesion ``c = sigma_c (1 - sin phi) / (2 cos phi)``;
- Hoek-Brown, intact rock (``s = 1, a = 1/2``): ``(sigma_1 - sigma_3)^2 = sigma_c^2 +
  m_i sigma_c sigma_3``, linear in ``sigma_3`` (Hoek and Brown's own fitting method).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np

from calibration.lab.virtual_lab import biaxial_test
from jaxdem.errors import InvalidParameterError


@dataclass(frozen=True)
class Envelope:
    """Peaks of an ensemble at each confinement and the fits of the module docstring:
    ``sigma_3`` ``(k,)``, ``sigma_1`` ``(k, n_specimens)``, ``phi`` (degrees), ``cohesion``,
    ``sigma_c`` (the Mohr-Coulomb intercept), ``m_i`` and ``sigma_c_hb`` (Hoek-Brown)."""

    sigma_3: np.ndarray
    sigma_1: np.ndarray
    phi: float
    cohesion: float
    sigma_c: float
    m_i: float
    sigma_c_hb: float


def mohr_coulomb(sigma_3, sigma_1) -> tuple[float, float, float]:
    """``(phi in degrees, cohesion, sigma_c)`` of the least-squares line
    ``sigma_1 = sigma_c + q sigma_3`` (at least two confinements; ``q >= 1``)."""
    sigma_3, sigma_1 = _pairs(sigma_3, sigma_1)
    q, sigma_c = np.polyfit(sigma_3, sigma_1, 1)
    if q < 1.0:
        raise InvalidParameterError(f"the envelope's slope {q:.3g} is below 1: no friction angle (sigma_1 must "
                                    "rise at least as fast as the confinement)")
    sin = (q - 1.0) / (q + 1.0)
    phi = np.arcsin(sin)
    return float(np.degrees(phi)), float(sigma_c * (1.0 - sin) / (2.0 * np.cos(phi))), float(sigma_c)


def hoek_brown(sigma_3, sigma_1) -> tuple[float, float]:
    """``(m_i, sigma_c)`` of the intact-rock Hoek-Brown criterion from the least-squares
    line ``(sigma_1 - sigma_3)^2 = sigma_c^2 + m_i sigma_c sigma_3``."""
    sigma_3, sigma_1 = _pairs(sigma_3, sigma_1)
    slope, intercept = np.polyfit(sigma_3, (sigma_1 - sigma_3) ** 2, 1)
    if intercept <= 0.0:
        raise InvalidParameterError("the Hoek-Brown regression gives sigma_c^2 <= 0: the peaks do not fit it")
    sigma_c = np.sqrt(intercept)
    return float(slope / sigma_c), float(sigma_c)


def _pairs(sigma_3, sigma_1):
    sigma_3 = np.asarray(sigma_3, dtype=np.float64).reshape(-1)
    sigma_1 = np.asarray(sigma_1, dtype=np.float64).reshape(-1)
    if sigma_3.shape != sigma_1.shape or np.unique(sigma_3).size < 2:
        raise InvalidParameterError("an envelope needs sigma_1 at two or more confinements (paired arrays)")
    if not (np.all(np.isfinite(sigma_3)) and np.all(np.isfinite(sigma_1))):
        raise InvalidParameterError("sigma_3 and sigma_1 must be finite")
    return sigma_3, sigma_1


def envelope(specimens, confinements, law, bond_gap: float, joint=(1, 0.0), resolution: float = 0.01,
             window=(0.5, 2.0), span_gaps: bool = False) -> Envelope:
    """The :class:`Envelope` of ``specimens`` (UCS rectangles, one material) under the
    bond ``law`` ``(k_n, k_t, N+, c, tan_phi)`` (per bond) at ``confinements`` (stresses
    times thickness, 0 for the UCS), bonds of ``joint = (elements, radius multiplier)``
    across gaps up to ``bond_gap``, spanning them with ``span_gaps`` (bonds across gaps).
    Every peak is located (:meth:`~calibration.lab.virtual_lab.PlatenTest.located_peak`: within
    10, else 30, failure strains, the fine path re-centred on it); one still outside its
    fine window is named."""
    confinements = np.asarray(confinements, dtype=np.float64)
    peaks = np.zeros((confinements.size, len(specimens)))
    for a, sigma_3 in enumerate(confinements):
        make = partial(biaxial_test, confinement=float(sigma_3), width=0.0, bond_gap=bond_gap, joint=joint,
                       resolution=resolution, window=window, span_gaps=span_gaps)
        for b, specimen in enumerate(specimens):
            peaks[a, b], bracketed, _ = make(specimen).located_peak(*law)
            if not bracketed:
                raise InvalidParameterError(f"specimen {b} at confinement {sigma_3:g}: the peak left the fine window")
    mean = peaks.mean(axis=1)
    phi, cohesion, sigma_c = mohr_coulomb(confinements, mean)
    m_i, sigma_c_hb = hoek_brown(confinements, mean)
    return Envelope(confinements, peaks, phi, cohesion, sigma_c, m_i, sigma_c_hb)
