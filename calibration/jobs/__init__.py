"""Jobs: what the command line runs, from a lab file to a report.

- :mod:`~calibration.jobs.main_job`: ``python -m calibration demo``, springs and bonds of
  a granite from its lab tests, then the scaled model predicted with them;
- :mod:`~calibration.jobs.targets`: ``python -m calibration targets``, bonds across gaps
  fitted to E, nu, UCS and BTS;
- :mod:`~calibration.jobs.fhem_fit`: the FHEM's interface strengths from UCS and BTS;
- :mod:`~calibration.jobs.config`: ``python -m calibration fit CONFIG.toml``;
- :mod:`~calibration.jobs.stages`: the stages the jobs share;
- :mod:`~calibration.jobs.report`: the main job's report and figures.
"""
