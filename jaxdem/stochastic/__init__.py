"""Monte Carlo strength studies.

- :mod:`jaxdem.stochastic.fields`: Weibull and lognormal bond-strength fields, i.i.d. or
  spatially correlated, reparameterised for pathwise gradients;
- :mod:`jaxdem.stochastic.driver`: :func:`~jaxdem.stochastic.driver.run_study`, chunked,
  sharded over devices, resumable, and the differentiable
  :func:`~jaxdem.stochastic.driver.study_mean`;
- :mod:`jaxdem.stochastic.dask_backend`: the same study's chunks as tasks on a Dask cluster;
- :mod:`jaxdem.stochastic.programs`: the compiled-program cache both drivers share;
- :mod:`jaxdem.stochastic.statistics`: sample summaries, Weibull and size-effect fits.
"""

from jaxdem.stochastic.driver import StudyResult, StudyStoreError, realisation_keys, run_study, study_mean
from jaxdem.stochastic.fields import CorrelatedNormal, LogNormal, Weibull, sample
from jaxdem.stochastic.statistics import mean_and_spread, size_effect_fit, summary, weibull_fit

__all__ = ["CorrelatedNormal", "LogNormal", "StudyResult", "StudyStoreError", "Weibull", "mean_and_spread",
           "realisation_keys", "run_study", "sample", "size_effect_fit", "study_mean", "summary", "weibull_fit"]
