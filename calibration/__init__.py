"""calibration: from lab data to spring and bond parameters.

Four rooms, each importing only the ones before it (``docs/architecture.md``):

- :mod:`calibration.fitting`: lab files, parameters and their transforms, the
  optimisers with checkpoints and uncertainty reports, the root finder of the strength
  ratios, the closed-form lattice springs;
- :mod:`calibration.lab`: the virtual lab tests, pure in the law: platen tests, periodic
  elastic cells, brittle specimens, FHEM tests, the scaled tunnel model, and the
  material that cuts every specimen from shipped packings;
- :mod:`calibration.jobs`: the main job (``python -m calibration demo``), the four-target
  fit, the FHEM strength fit, the ``fit`` configuration and the main job's report;
- :mod:`calibration.studies`: the RVE study, the size effect, the strength envelope and
  Monte Carlo strength studies.

This face re-exports the fitting API.
"""

from calibration.fitting import (
    FitResult,
    LabDataError,
    LabTest,
    Parameter,
    ParameterSet,
    fit,
    lattice_springs,
    load_lab,
)

__all__ = ["FitResult", "LabDataError", "LabTest", "Parameter", "ParameterSet", "fit", "lattice_springs", "load_lab"]
