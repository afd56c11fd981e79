"""Fitting, knowing no virtual test: lab files (:mod:`~calibration.fitting.labdata`),
parameters and transforms (:mod:`~calibration.fitting.parameters`), Levenberg-Marquardt,
L-BFGS and Adam with checkpoints, resume and a Gauss-Newton uncertainty report
(:mod:`~calibration.fitting.optimise`, :mod:`~calibration.fitting.report`), the
Illinois root finder of the strength ratios (:mod:`~calibration.fitting.roots`) and the
closed-form springs of the regular lattice (:mod:`~calibration.fitting.lattice`)."""

from calibration.fitting.labdata import LabDataError, LabTest, load_lab
from calibration.fitting.lattice import lattice_springs
from calibration.fitting.optimise import FitResult, fit
from calibration.fitting.parameters import Parameter, ParameterSet
from calibration.fitting.roots import RootNotFoundError, illinois_log_root

__all__ = ["FitResult", "LabDataError", "LabTest", "Parameter", "ParameterSet", "RootNotFoundError", "fit",
           "illinois_log_root", "lattice_springs", "load_lab"]
