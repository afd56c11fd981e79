"""Contact and interface laws with history (paper sect. 2.2 and 3.3), smoothed and hard.

A law maps ``(jump, history, params) -> (force or traction, new history)``;
``width = 0`` is the paper's hard law, a positive width its smoothed version for
gradients (:mod:`.smooth`).
"""

from jaxdem.contact.bond import (
                   RESIDUAL,
                   BondParams,
                   ContactState,
                   bond_law,
                   bond_params,
                   bonded_with_walls,
                   failure_index,
                   gap_eigenforces,
                   intact_fraction,
                   strength_scale,
)
from jaxdem.contact.normal import cut_off, elastic_normal
from jaxdem.contact.shear import elliptic, mohr_coulomb, residual_friction
from jaxdem.contact.smooth import clamp, ramp, step

__all__ = [
    "RESIDUAL", "BondParams", "ContactState", "bond_law", "bond_params", "bonded_with_walls", "clamp", "cut_off", "elastic_normal", "elliptic",
    "failure_index", "gap_eigenforces", "intact_fraction", "mohr_coulomb", "ramp", "residual_friction", "step", "strength_scale",
]
