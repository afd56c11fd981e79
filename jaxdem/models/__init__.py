"""Assembly of the discrete models: SPFC disks (section 3); FHEM follows."""

from .checks import check_params, check_supports
from .homogenize import lattice_moduli, periodic_moduli
from .kinematics import jump_operator
from .spfc import SPFCParams, SPFCSystem, spfc_params, spfc_system

__all__ = [
    "SPFCParams", "SPFCSystem", "check_params", "check_supports", "jump_operator",
    "lattice_moduli", "periodic_moduli", "spfc_params", "spfc_system",
]
