"""Studies of a calibrated material: representative sizes (:mod:`~calibration.studies.rve`),
the strength size effect (:mod:`~calibration.studies.size_effect`), the biaxial strength
envelope with its friction angle and Hoek-Brown m_i (:mod:`~calibration.studies.envelope`)
and Monte Carlo strength studies over random bond strengths
(:mod:`~calibration.studies.strength_mc`)."""
