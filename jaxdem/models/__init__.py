"""Assembly of the discrete models: SPFC disks (section 3) and FHEM cells (section 2).

A model turns a topology (:mod:`jaxdem.geometry`) and element stiffnesses
(:mod:`jaxdem.elements`) into a system with a fixed sparse pattern
(:mod:`jaxdem.linalg.sparse`): jumps, contact forces, generalised forces and stiffness
blocks. Solving it is the next layer's job (:mod:`jaxdem.solve`).
"""

from jaxdem.geometry.kinematics import jump_operator
from jaxdem.models.checks import check_params, check_supports
from jaxdem.models.spfc import SPFCParams, SPFCSystem, spfc_params, spfc_system

__all__ = ["SPFCParams", "SPFCSystem", "check_params", "check_supports", "jump_operator", "spfc_params", "spfc_system"]
