"""The AMG hierarchy of a model's system: set up on the host once, reused by every solve.

:func:`attach_amg` stores the device hierarchy (:class:`~jaxdem.linalg.amg.AMGHierarchy`)
of an SPFC or FHEM system's reduced stiffness on its pattern, for ``method="amg_jax"``;
:func:`system_matrix` gives the scaled stiffness values that the system's static solve
assembles. The algebra itself lives in :mod:`jaxdem.linalg.amg`, which knows no model.
"""

from __future__ import annotations

import equinox as eqx
import numpy as np

from jaxdem.linalg.amg import device_hierarchy
from jaxdem.models.spfc import SPFCSystem
from jaxdem.solve.fhem_static import fhem_matrix
from jaxdem.solve.static import reduce_to_free, scaled_problem


def attach_amg(system, params):
    """``system`` with the device hierarchy (:class:`~jaxdem.linalg.amg.AMGHierarchy`) of its reduced
    stiffness under ``params`` on its pattern, for ``method="amg_jax"``. SPFC and FHEM
    systems with symmetric matrices; set up on the host from concrete ``params`` once,
    reused by every solve of that system (other stiffnesses included)."""
    values = reduce_to_free(system.pattern, system_matrix(system, params), system.free)
    pattern = system.pattern
    A = pattern.to_scipy(values)
    hierarchy = device_hierarchy(A, None if pattern.near_null is None else np.asarray(pattern.near_null),
                                 pattern.block, values.dtype)
    return eqx.tree_at(lambda s: s.pattern.hierarchy, system, hierarchy, is_leaf=lambda x: x is None)


def system_matrix(system, params):
    """The scaled stiffness values of an SPFC or FHEM system on its pattern (before the
    supports are reduced out), exactly those its static solve assembles."""
    if isinstance(system, SPFCSystem):
        return scaled_problem(system, params).values
    return fhem_matrix(system, params)
