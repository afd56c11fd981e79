"""jaxdem: differentiable static discrete element methods in JAX.

The two methods of Prochazka & Kugblenu, *Certain Discrete Element Methods in
Problems of Fracture Mechanics*: the static particle flow code (SPFC, section 3;
:mod:`jaxdem.models.spfc`) and the free hexagon element method (FHEM, section 2).
Layers, data flowing one way: :mod:`jaxdem.geometry` (host-side topology) ->
:mod:`jaxdem.models` (assembly) -> :mod:`jaxdem.solve` (sparse solves with
adjoint gradients) -> scenes, CLI and studies.

Importing jaxdem turns on float64 (``jax_enable_x64``): the default precision of
every model. Not related to the dynamic-DEM project cdelv/JaxDEM.
"""

import jax

jax.config.update("jax_enable_x64", True)

from . import contact, errors, geometry, models, solve  # noqa: E402
from .geometry import Packing, Wall, detect_contacts, platen, random_packing, triangular_packing  # noqa: E402
from .models import SPFCParams, SPFCSystem, lattice_moduli, periodic_moduli, spfc_params, spfc_system  # noqa: E402
from .solve import StaticSolution, solve_static  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "Packing", "SPFCParams", "SPFCSystem", "StaticSolution", "Wall", "detect_contacts", "errors",
    "geometry", "lattice_moduli", "models", "periodic_moduli", "platen", "random_packing", "solve",
    "solve_static", "spfc_params", "spfc_system", "triangular_packing",
]
