"""jaxdem: differentiable static discrete element methods in JAX.

The two methods of Prochazka & Kugblenu, *Certain Discrete Element Methods in
Problems of Fracture Mechanics*: the static particle flow code (SPFC, section 3;
:mod:`jaxdem.models.spfc`) and the free hexagon element method (FHEM, section 2).
Layers, imports flowing one way (``docs/architecture.md``): :mod:`jaxdem.geometry`
(host-side topology) and :mod:`jaxdem.io` -> :mod:`jaxdem.elements` and
:mod:`jaxdem.contact` (cells and laws) -> :mod:`jaxdem.linalg` (sparse solves with
adjoint gradients) -> :mod:`jaxdem.models` (assembly) -> :mod:`jaxdem.solve` (static,
incremental and brittle solves) -> :mod:`jaxdem.stochastic` and :mod:`jaxdem.scene`
-> studies, runner and CLI.

Importing jaxdem turns on float64 (``jax_enable_x64``): the default precision of
every model. Not related to the dynamic-DEM project cdelv/JaxDEM.
"""

import jax

jax.config.update("jax_enable_x64", True)

from jaxdem import contact, errors, geometry, models, solve  # noqa: E402
from jaxdem.geometry import Packing, Wall, detect_contacts, platen, random_packing, triangular_packing  # noqa: E402
from jaxdem.models import SPFCParams, SPFCSystem, spfc_params, spfc_system  # noqa: E402
from jaxdem.solve import StaticSolution, lattice_moduli, periodic_moduli, solve_static  # noqa: E402  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "Packing", "SPFCParams", "SPFCSystem", "StaticSolution", "Wall", "contact", "detect_contacts", "errors",
    "geometry", "lattice_moduli", "models", "periodic_moduli", "platen", "random_packing", "solve",
    "solve_static", "spfc_params", "spfc_system", "triangular_packing",
]
