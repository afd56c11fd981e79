"""calibration: from lab data to spring parameters (issue 5, in progress).

- :mod:`.labdata`: lab files (TOML metadata, CSV curves), validated, in SI units;
- :mod:`.parameters`: fitted parameters and their transforms (log, bounded);
- :mod:`.virtual_lab`: differentiable virtual lab tests built on jaxdem;
- :mod:`.fit`: Levenberg-Marquardt, L-BFGS and Adam (optax) with checkpoints,
  resume and a Gauss-Newton uncertainty report; :mod:`.report` writes it;
- :mod:`.config` and ``python -m calibration fit CONFIG.toml``;
- :func:`lattice_springs`: the closed-form springs of the regular lattice.
"""

from .fit import FitResult, fit
from .labdata import LabDataError, LabTest, load_lab
from .lattice import lattice_springs
from .parameters import Parameter, ParameterSet

__all__ = ["FitResult", "LabDataError", "LabTest", "Parameter", "ParameterSet", "fit", "lattice_springs", "load_lab"]
