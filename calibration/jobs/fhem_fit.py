"""The FHEM route to a rock's strengths: interface strengths fitted to the lab's UCS and
BTS (or direct tensile strength) on the virtual tests of :mod:`calibration.lab.fhem`.

Peaks scale exactly with ``(T, c)`` at a fixed ``c / T`` (the cells are linear and the
law homogeneous of degree one in jumps and strengths, with paths in multiples of
``T / E``), so :func:`fit_fhem_strengths` finds ``c / T`` (or :func:`fit_fhem_friction`
``tan phi``) from the lab's UCS/BTS by the Illinois method
(:func:`~calibration.fitting.roots.illinois_log_root`) and ``T`` from its BTS, on the
mean strengths over several orientations or meshes: E and nu are the lab's by
construction. With a fracture energy the peaks no longer scale with ``(T, c)`` alone (the
law has the length ``E G / T^2``): :func:`fit_fhem_softening` rescales ``T`` by the
direct tensile strength and ``c`` by the UCS until both hold.
"""

from __future__ import annotations

import numpy as np

from calibration.fitting.roots import RootNotFoundError, illinois_log_root
from calibration.lab.fhem import InterfaceLaw, mean_strength, saw_tooth_strength
from jaxdem.errors import InvalidParameterError


def _check_lab(E, ucs, bts):
    for name, v in (("UCS", ucs), ("BTS", bts), ("E", E)):
        if not (np.isfinite(v) and v > 0):
            raise InvalidParameterError(f"lab {name} must be positive and finite, got {v}")


def mean_ratio(uniaxial, brazilian, E, nu, bts, c_over_t, tan_phi, shear_breaks, alpha):
    """``(UCS / BTS, BTS / T)`` of the mean strengths at ``T`` = the lab's BTS (jumps of the
    lab's order, far above the solvers' round-off floors)."""
    u = mean_strength(uniaxial, E, nu, bts, c_over_t * bts, tan_phi, shear_breaks, alpha)
    b = mean_strength(brazilian, E, nu, bts, c_over_t * bts, tan_phi, shear_breaks, alpha)
    return u / b, b / bts


def _ratio_root(ratio, bracket, target, tol, max_iter, name, log=None):
    """``(x, UCS / BTS, BTS / T, evaluations)``: the root of ``log(UCS / BTS / target)`` in
    ``log x`` (:func:`~calibration.fitting.roots.illinois_log_root`), which
    ``ratio(x) -> (UCS / BTS, BTS / T)`` makes rise with ``x`` inside ``bracket``;
    ``log(x, ratio)`` is called after each evaluation (progress of long fits)."""
    seen = {}

    def misfit(x):
        seen[x] = ratio(x)
        if log is not None:
            log(x, seen[x][0])
        return float(np.log(seen[x][0] / target))

    x, evaluations = illinois_log_root(misfit, bracket, tolerance=tol, evaluations=max_iter + 2,
                                       what=f"{name} (UCS/BTS = {target:.3g})")
    return x, *seen[x], evaluations


def fit_fhem_strengths(uniaxial, brazilian, E, nu, ucs, bts, tan_phi, shear_breaks=False, alpha=1e3,
                       bracket=(0.3, 30.0), tol=1e-2, max_iter=20, log=None):
    """``(tensile, cohesion, ratio reached, evaluations)`` of the interfaces that give the
    lab's ``ucs`` and ``bts`` as the mean strengths of the ``uniaxial`` and ``brazilian``
    tests (sequences of :class:`~calibration.lab.fhem.FHEMTest`, e.g. several orientations): ``c / T`` by
    regula falsi in ``log(c / T)`` on ``log(UCS / BTS)`` (which rises with it) within
    ``bracket`` until the ratio is within ``tol`` (default 1 %: the peaks are resolved to
    1 % of their strain, so the ratio moves in steps of that order), then ``T`` by the
    exact scaling of the peaks. Raises :class:`InvalidParameterError` if the lab's ratio
    lies outside what the bracket reaches and
    :class:`~calibration.fitting.roots.RootNotFoundError` if it is not met in ``max_iter`` steps.
    ``log(c_over_t, ratio)``: called after each evaluation."""
    _check_lab(E, ucs, bts)

    def ratio(c_over_t):
        return mean_ratio(uniaxial, brazilian, E, nu, bts, c_over_t, tan_phi, shear_breaks, alpha)

    c_over_t, r, b, evaluations = _ratio_root(ratio, bracket, ucs / bts, tol, max_iter,
                                              f"c/T (at tan(phi) = {tan_phi})", log)
    tensile = bts / b  # b: the mean BTS per unit T at this c / T
    return tensile, c_over_t * tensile, r, evaluations


def fit_fhem_friction(uniaxial, brazilian, E, nu, ucs, bts, c_over_t, shear_breaks=False, alpha=1e3,
                      bracket=(0.5, 5.0), tol=1e-2, max_iter=20, log=None):
    """``(tensile, cohesion, tan_phi, ratio reached, evaluations)``: as
    :func:`fit_fhem_strengths`, but ``tan phi`` is found (regula falsi in ``log tan phi``
    within ``bracket``) at a fixed ``c_over_t``. Where ``c / tan phi < T`` the Mohr-Coulomb
    line caps the interfaces' tension below the cut-off, both strengths scale with ``c``
    and UCS/BTS rises with the friction alone. ``log(tan_phi, ratio)``: called after each
    evaluation."""
    _check_lab(E, ucs, bts)

    def ratio(tan_phi):
        return mean_ratio(uniaxial, brazilian, E, nu, bts, c_over_t, tan_phi, shear_breaks, alpha)

    tan_phi, r, b, evaluations = _ratio_root(ratio, bracket, ucs / bts, tol, max_iter, f"tan(phi) (at c/T = {c_over_t})",
                                             log)
    tensile = bts / b
    return tensile, c_over_t * tensile, tan_phi, r, evaluations


def softening_strengths(rectangles, E, nu, law: InterfaceLaw, teeth: int) -> dict:
    """Per rectangle (:func:`~calibration.lab.fhem.fhem_uniaxial`, glued platens): the UCS,
    the stress at its first event and the direct tensile strength (Pa), each read at its
    test's peak on the saw-tooth path."""
    out = {"UCS": [], "UCS first event": [], "DTS": []}
    for test in rectangles:
        ucs, first, _ = saw_tooth_strength(test, E, nu, law, teeth=teeth)
        out["UCS"].append(ucs)
        out["UCS first event"].append(first)
        out["DTS"].append(saw_tooth_strength(test, E, nu, law, teeth=teeth, pull=True)[0])
    return {k: np.asarray(v) for k, v in out.items()}


def fit_fhem_softening(rectangles, E, nu, ucs, dts, start: InterfaceLaw, teeth: int, tol: float = 0.02,
                       max_iter: int = 8, log=None):
    """``(law, strengths, iterations)``: the softening interfaces (friction and fracture
    energy of ``start`` kept) whose mean UCS and mean direct tensile strength over the
    ``rectangles`` (one per mesh) are the lab's ``ucs`` and ``dts`` within ``tol``. In
    uniform tension the first interface to reach its cut-off starts the crack that fails
    the rectangle, so the direct tensile strength follows ``T``; at a fixed friction the UCS
    follows ``c`` (Mohr-Coulomb cells: ``2 c cos phi / (1 - sin phi)``). Each iteration scales
    ``T`` and ``c`` by the lab's strength over the model's. The mean peaks jump between
    close laws (single meshes' cascades), so this fixed point replaces a gradient.
    ``log(iteration, law, strengths)`` is called after each evaluation. Raises
    :class:`~calibration.fitting.roots.RootNotFoundError` if ``max_iter`` iterations do not
    meet ``tol``."""
    _check_lab(E, ucs, dts)
    law = start
    for iteration in range(1, max_iter + 1):
        strengths = softening_strengths(rectangles, E, nu, law, teeth)
        u, t = float(strengths["UCS"].mean()), float(strengths["DTS"].mean())
        if log is not None:
            log(iteration, law, strengths)
        if abs(u / ucs - 1.0) <= tol and abs(t / dts - 1.0) <= tol:
            return law, strengths, iteration
        law = InterfaceLaw(law.tensile * dts / t, law.cohesion * ucs / u, law.tan_phi, law.fracture_energy)
    raise RootNotFoundError(f"the FHEM interfaces did not reach UCS {ucs:.4g} and direct tensile strength {dts:.4g} "
                            f"within {tol:.0%} in {max_iter} iterations (last: {u:.4g}, {t:.4g})")
