"""Host-side builders of static topology: disk packings, walls and contact graphs.

Everything here is NumPy: it runs once per scene, before anything is compiled,
and produces fixed-shape arrays (see :class:`ContactTopology`).
"""

from jaxdem.geometry.contacts import ContactTopology, detect_contacts, ghost_capacity, padded_with_ghosts
from jaxdem.geometry.flat_joints import FlatJoints, flat_joints, slit_joints
from jaxdem.geometry.grains import grain_clusters, inner_bonds
from jaxdem.geometry.io import read_csv, read_yade, write_csv
from jaxdem.geometry.lattice import lattice_disc, triangular_packing, triangular_periodic_cell
from jaxdem.geometry.packing import Packing
from jaxdem.geometry.random_packing import (
                             random_disc,
                             random_packing,
                             random_periodic_cell,
                             random_specimen,
                             remove_floating,
                             remove_mechanisms,
                             zero_energy_modes,
)
from jaxdem.geometry.specimens import (
                             Specimen,
                             cell_specimen,
                             disc_specimen,
                             load_specimen,
                             rectangle_specimen,
                             tunnel_specimen,
)
from jaxdem.geometry.statistics import packing_statistics
from jaxdem.geometry.walls import Wall, platen

__all__ = [
    "ContactTopology", "FlatJoints", "Packing", "Specimen", "Wall", "cell_specimen", "disc_specimen", "load_specimen",
    "rectangle_specimen", "tunnel_specimen", "detect_contacts", "flat_joints", "ghost_capacity", "grain_clusters", "inner_bonds", "slit_joints", "lattice_disc", "packing_statistics",
    "padded_with_ghosts", "platen",
    "random_packing",
    "random_disc", "random_periodic_cell", "random_specimen", "read_csv", "read_yade", "remove_floating", "remove_mechanisms", "zero_energy_modes", "triangular_packing",
    "triangular_periodic_cell", "write_csv",
]
