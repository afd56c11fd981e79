"""Monte Carlo strength studies of brittle bonded specimens (random bond strengths).

:func:`strength_realisation` turns a :class:`~calibration.lab.strength.BrittleSpecimen`
into the ``realise(key)`` of :func:`jaxdem.stochastic.driver.run_study`: a random tensile
strength (and cohesion) per bond from :mod:`jaxdem.stochastic.fields`, i.i.d. or
spatially correlated, and the measures of one test
(:meth:`~calibration.lab.strength.BrittleSpecimen.measures`). With random packings per
realisation, :func:`ensemble_realisation` maps realisation ``i`` to packing ``i`` of a
stacked :func:`~calibration.lab.strength.specimen_ensemble` and a fresh strength field, all
in one compiled function (the packing is a batched input of ``run_study``).
:mod:`calibration.studies.size_effect` runs one study per specimen size and fits the
size exponent.
"""

from __future__ import annotations

import functools

import jax
import numpy as np

from calibration.lab.strength import BrittleSpecimen
from jaxdem.stochastic.fields import CorrelatedNormal, sample


def _field(key, value, n, correlated):
    """``value`` per bond: a number as it is, a distribution sampled from ``key``."""
    return value if not hasattr(value, "from_normal") else sample(key, value, n, correlated)


def _strengths(key, specimen, tensile, cohesion, correlated):
    k_t, k_c = jax.random.split(key)
    n = specimen.n_bonds
    return _field(k_t, tensile, n, correlated), _field(k_c, cohesion, n, correlated)

SOLVERS = ("auto", "dense", "low_rank", "refactor")

DENSE_DOF_LIMIT = 11_000  # "auto" shares a dense flexibility matrix up to this size (~1 GB)


def strength_realisation(specimen: BrittleSpecimen, kn, kt, tensile, cohesion, tan_phi,
                         correlation_length: float | None = None, solver: str = "auto"):
    """``(realise, shared)`` for :func:`jaxdem.stochastic.driver.run_study`: ``realise(key,
    *shared)`` returns the measures of the module docstring (:func:`strength_measures`;
    ``shared`` holds the specimen, the stiffnesses, the distributions, the correlation and,
    with ``"dense"``, the flexibility matrix).

    ``tensile`` and ``cohesion`` are numbers or distributions
    (:class:`~jaxdem.stochastic.fields.Weibull`, :class:`~jaxdem.stochastic.fields.LogNormal`),
    sampled independently per bond from two subkeys of the realisation's key, with the
    exponential spatial correlation of ``correlation_length`` (packing units) if given.
    ``solver``: ``"dense"`` computes the specimen's flexibility matrix once here and
    shares it with every realisation (``n_dof^2`` floats: twice the speed of sparse
    back-substitutions at 2 000 disks); with ``"low_rank"`` every break costs two sparse
    back-substitutions; ``"refactor"`` refactorises the damaged assembly at every break
    (the reference); ``"auto"``: ``"dense"`` up to :data:`DENSE_DOF_LIMIT` DOFs, else
    ``"low_rank"``.
    """
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; use one of {SOLVERS}")
    if solver == "auto":
        solver = "dense" if specimen.system.n_dof <= DENSE_DOF_LIMIT else "low_rank"
    correlated = None if correlation_length is None else CorrelatedNormal(
        np.asarray(specimen.points), correlation_length)

    realise = functools.partial(strength_measures, "refactor" if solver == "refactor" else "low_rank")
    shared = (specimen, kn, kt, tensile, cohesion, tan_phi, correlated)
    return realise, shared + ((specimen.flexibility(kn, kt),) if solver == "dense" else ())


def strength_measures(update, key, specimen, kn, kt, tensile, cohesion, tan_phi, correlated, *flexibility):
    """The measures of one realisation: strengths sampled from ``key``, ``specimen`` run
    by SLA with ``update``. Everything but ``update`` is an argument of the compiled
    program, so one compilation serves every specimen, stiffness and distribution of
    the same shapes (:func:`jaxdem.stochastic.programs.program`)."""
    t, c = _strengths(key, specimen, tensile, cohesion, correlated)
    return specimen.measures(specimen.run(kn, kt, t, c, tan_phi, *flexibility, update=update))


def ensemble_realisation(kn, kt, tensile, cohesion, tan_phi, correlation_length: float | None = None):
    """``(realise, shared)`` for :func:`jaxdem.stochastic.driver.run_study` with the stacked
    :func:`~calibration.lab.strength.specimen_ensemble` as its batched input, ``realise(key, specimen, *shared)``:
    realisation ``i`` loads packing ``i`` with a fresh strength field (arguments as
    :func:`strength_realisation`; a correlated field is factorised per realisation, at
    its packing's contact points). Each realisation factorises its own assembly (no
    shared flexibility)."""
    return functools.partial(ensemble_measures, correlation_length), (kn, kt, tensile, cohesion, tan_phi)


def ensemble_measures(correlation_length, key, specimen, kn, kt, tensile, cohesion, tan_phi):
    """The measures of realisation ``key`` on its own packing ``specimen``."""
    correlated = None if correlation_length is None else CorrelatedNormal(
        specimen.points, correlation_length, specimen.system.mask > 0)
    t, c = _strengths(key, specimen, tensile, cohesion, correlated)
    return specimen.measures(specimen.run(kn, kt, t, c, tan_phi))
