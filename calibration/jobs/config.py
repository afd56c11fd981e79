"""Fit configurations (TOML) for ``python -m calibration fit CONFIG.toml``.

::

    lab = "lab.toml"                 # lab data (calibration.fitting.labdata), relative to this file
    model = "lattice_elastic"        # the virtual lab test (MODELS)
    method = "levenberg_marquardt"   # or "lbfgs", "adam"
    max_steps = 50
    [model_options]
    cells = [4, 4]                   # periodic cell of the lattice model
    thickness = 1.0                  # m: E of the lab becomes E2 = E t (plane stress)
    [[parameter]]
    name = "kn"                      # kn, kt (N/m)
    initial = 1e10
    kind = "log"

The lab tests the model uses are matched by type (``elastic`` or ``uniaxial``
results ``E`` and ``nu``); unknown keys and missing parts are named
(:class:`~jaxdem.errors.SceneError`).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import jax.numpy as jnp

import jaxdem as jd
from calibration.fitting.labdata import load_lab
from calibration.fitting.parameters import Parameter, ParameterSet
from calibration.lab.virtual_lab import periodic_elastic_test
from jaxdem.errors import SceneError
from jaxdem.geometry.lattice import triangular_periodic_cell

KEYS = {"lab", "model", "method", "max_steps", "model_options", "parameter"}


@dataclass(frozen=True)
class FitProblem:
    """A loaded configuration: the residual function, its parameters and fit options."""

    residuals: object
    parameters: ParameterSet
    method: str
    max_steps: int
    targets: dict


def _lattice_elastic(tests, options, initial):

    chosen = [t for t in tests if t.type in ("elastic", "uniaxial") and {"E", "nu"} <= set(t.results)]
    if not chosen:
        raise SceneError("model 'lattice_elastic' needs a lab test of type elastic or uniaxial with E and nu")
    lab = chosen[0]
    nx, ny = options.get("cells", [4, 4])
    thickness = float(options.get("thickness", 1.0))
    packing, cell = triangular_periodic_cell(int(nx), int(ny))
    run = periodic_elastic_test(jd.detect_contacts(packing, cell=cell))
    target = jnp.array([lab.results["E"] * thickness, lab.results["nu"]])
    sigma = jnp.array([lab.uncertainty["E"], lab.uncertainty["nu"]]) * jnp.abs(target)

    def residuals(p):
        return (run(p["kn"], p["kt"]) - target) / sigma

    return residuals, {"E2": float(target[0]), "nu2": float(target[1])}


MODELS = {"lattice_elastic": _lattice_elastic}


def load_config(path) -> FitProblem:
    """Read ``path`` (module docstring) into a :class:`FitProblem`."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SceneError(f"{path}: cannot read the fit configuration ({exc})") from None
    unknown = set(data) - KEYS
    if unknown:
        raise SceneError(f"{path}: unknown keys {sorted(unknown)}; known: {sorted(KEYS)}")
    for key in ("lab", "model", "parameter"):
        if key not in data:
            raise SceneError(f"{path}: missing {key!r}")
    if data["model"] not in MODELS:
        raise SceneError(f"{path}: model must be one of {sorted(MODELS)}, got {data['model']!r}")
    tests = load_lab(path.parent / data["lab"])
    parameters = ParameterSet(tuple(Parameter(**p) for p in data["parameter"]))
    initial = {p.name: float(p.initial) for p in parameters.parameters}
    residuals, targets = MODELS[data["model"]](tests, data.get("model_options", {}), initial)
    return FitProblem(residuals, parameters, data.get("method", "levenberg_marquardt"),
                      int(data.get("max_steps", 100)), targets)
