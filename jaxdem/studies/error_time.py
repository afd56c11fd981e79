"""Error against run time (``jaxdem report``): three studies on exact answers
(:mod:`.cases`), each row ``{method, label, dof, compile_s, time, error}``.

- :func:`fhem_elements`: the confined gravity column, hybrid-Trefftz, VEM and BEM (the
  paper's cell) cells, rows of cells through the height: error of the settlement.
- :func:`spfc_solvers`: the affine lattice block, the three linear solvers (CHOLMOD
  Cholesky, KLU, Jacobi-CG) over block sizes: error of the interior displacements.
- :func:`smoothing_widths`: the bonded chain, hard law (secant) and smoothed laws
  (Newton) over increments per run: error of the strength against the weakest bond.

Times are of the compiled function (compile time apart: the first call minus the
median of the warm ones); CHOLMOD's factor cache is cleared before every timed call,
so every call factorises.
"""

from __future__ import annotations

import time

import jax
import numpy as np

from jaxdem.linalg.cholesky import clear_cache
from jaxdem.solve.fhem_static import solve_fhem_jit
from jaxdem.solve.incremental import run_spfc
from jaxdem.solve.static import solve_static_jit
from jaxdem.studies.cases import affine_block, bonded_chain, gravity_column


def timed(fn, repeat: int = 3, clear=clear_cache):
    """``(output, compile_s, run_s)`` of ``fn()`` (module docstring); ``clear()`` empties
    the caches before every call (default CHOLMOD's factor cache), so every call is cold."""
    clear()
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn())
    first = time.perf_counter() - t0
    runs = []
    for _ in range(repeat):
        clear()
        t0 = time.perf_counter()
        out = jax.block_until_ready(fn())
        runs.append(time.perf_counter() - t0)
    run = float(np.median(runs))
    return out, max(first - run, 0.0), run


def fhem_elements(rows=(4, 8, 16), elements=("trefftz", "vem", "bem"), repeat: int = 3) -> list[dict]:
    """Settlement error against run time of the FHEM cells on the confined column under
    its weight (:func:`~jaxdem.studies.cases.gravity_column`): one row per element and
    number of rows, the best of ``repeat`` timed solves."""
    out = []
    for element in elements:
        for r in rows:
            system, params, error = gravity_column(element, r)
            sol, compile_s, run_s = timed(lambda: solve_fhem_jit(system, params), repeat)
            out.append(dict(method=f"FHEM {element.upper()}", label=f"{r} rows", dof=2 * system.n_nodes,
                            compile_s=compile_s, time=run_s, error=abs(error(sol.displacement))))
    return out


def spfc_solvers(sizes=(10, 20, 40), methods=("cholesky", "direct", "cg"), repeat: int = 3) -> list[dict]:
    """Displacement error against run time of the SPFC linear solvers on the affine
    lattice block (:func:`~jaxdem.studies.cases.affine_block`, exact: u = eps x): one row
    per method and size, the best of ``repeat`` timed solves."""
    out = []
    for method in methods:
        for n in sizes:
            system, params, error = affine_block(n)
            sol, compile_s, run_s = timed(lambda: solve_static_jit(system, params, method), repeat)
            out.append(dict(method=f"SPFC {method}", label=f"{n}x{n}", dof=system.n_dof, compile_s=compile_s,
                            time=run_s, error=max(error(sol.displacement), 1e-17)))
    return out


def smoothing_widths(widths=(0.0, 0.01, 0.1), steps=(25, 50, 100), bonds: int = 8, repeat: int = 2) -> list[dict]:
    """Strength error against run time of the contact law's smoothing width on a bonded
    chain of ``bonds`` random strengths (:func:`~jaxdem.studies.cases.bonded_chain`, exact:
    the weakest bond): one row per width and number of increments."""
    strengths = np.random.default_rng(0).uniform(1.0, 2.0, bonds)
    out = []
    for width in widths:
        for n in steps:
            system, law, path, exact = bonded_chain(strengths, n, width)
            solver = "secant" if width == 0 else "newton"
            result, compile_s, run_s = timed(lambda: run_spfc(system, law, path, solver=solver), repeat)
            strength = result.peak_reaction(-1, 0)
            out.append(dict(method="hard law (secant)" if width == 0 else f"smoothed w = {width:g}",
                            label=f"{n} inc", dof=system.n_dof, compile_s=compile_s, time=run_s,
                            error=max(abs(strength / exact - 1.0), 1e-17)))
    return out


STUDIES = {
    "fhem_elements": ("FHEM cells: confined column under its weight, settlement error", fhem_elements),
    "spfc_solvers": ("SPFC linear solvers: affine lattice block, displacement error", spfc_solvers),
    "smoothing_widths": ("Contact-law smoothing: bonded chain, strength error against the weakest bond",
                         smoothing_widths),
}
SIZES = {  # small (default) and full arguments of each study
    "small": {"fhem_elements": dict(rows=(4, 8, 16)), "spfc_solvers": dict(sizes=(10, 20, 40)),
              "smoothing_widths": dict(widths=(0.0, 0.01, 0.1), steps=(25, 50, 100))},
    "full": {"fhem_elements": dict(rows=(4, 8, 16, 32, 64)), "spfc_solvers": dict(sizes=(10, 20, 40, 80, 160)),
             "smoothing_widths": dict(widths=(0.0, 0.001, 0.003, 0.01, 0.03, 0.1), steps=(25, 50, 100, 200, 400))},
}
