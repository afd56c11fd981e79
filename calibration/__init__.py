"""calibration: from lab data to spring parameters.

This package will hold lab-data readers, virtual lab tests and optax fitting
loops (issue 5). It starts with the one calibration that has a closed form: the
spring stiffnesses of a regular triangular lattice that reproduce given elastic
constants (:func:`lattice_springs`).
"""

from .lattice import lattice_springs

__all__ = ["lattice_springs"]
