"""Random bond-strength fields for Monte Carlo strength studies.

Every field is drawn by *reparameterised* sampling: standard normal variates ``z``
(from a JAX PRNG key, optionally spatially correlated) are mapped through the
distribution's quantile function,

    s = F^{-1}(Phi(z); theta),

so that ``s`` is a differentiable function of the distribution parameters ``theta``
at fixed ``z``: ``jax.grad`` of a study statistic (the mean strength of a specimen)
with respect to the Weibull modulus and scale, or the lognormal median and spread,
is the pathwise derivative (:mod:`jaxdem.stochastic.driver`).

- :class:`Weibull` ``(m, s0)``: ``F(s) = 1 - exp(-(s/s0)^m)``; ``m = inf`` is the
  deterministic limit ``s = s0`` exactly.
- :class:`LogNormal` ``(median, sigma)``: ``log s ~ N(log median, sigma^2)``.
- :class:`CorrelatedNormal`: a stationary Gaussian field with exponential correlation
  ``rho(d) = exp(-d / l)`` at given points (contact points), sampled through the
  Cholesky factor of its correlation matrix (exact; memory ``n^2``). With it the
  marginals stay exactly Weibull or lognormal (a Gaussian copula).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax.scipy.special import gammaln, log_ndtr, ndtr
from jaxtyping import Array, Float

from jaxdem.errors import InvalidParameterError, is_traced

MAX_CORRELATED_POINTS = 12_000  # the Cholesky factor of a larger field would need > 1 GB


class Weibull(eqx.Module):
    """Two-parameter Weibull distribution, modulus ``m`` and scale ``s0``."""

    modulus: Float[Array, ""] | float
    scale: Float[Array, ""] | float

    def __check_init__(self):
        _check_positive(modulus=self.modulus, scale=self.scale)

    def from_normal(self, z):
        """``s0 (-log(1 - Phi(z)))^(1/m)``, with ``-log(1 - Phi(z))`` as
        ``-log1p(-Phi(z))`` in the lower tail (the weak bonds of a weakest link) and
        ``-log Phi(-z)`` in the upper one: no cancellation in either."""
        hazard = jnp.where(z < 0, -jnp.log1p(-ndtr(jnp.minimum(z, 0.0))), -log_ndtr(-jnp.maximum(z, 0.0)))
        return self.scale * hazard ** (1.0 / self.modulus)

    def mean(self):
        """``s0 Gamma(1 + 1/m)``."""
        return self.scale * jnp.exp(gammaln(1.0 + 1.0 / self.modulus))

    def cov(self):
        """Coefficient of variation ``sqrt(Gamma(1 + 2/m) / Gamma(1 + 1/m)^2 - 1)``."""
        m = self.modulus
        return jnp.sqrt(jnp.expm1(gammaln(1.0 + 2.0 / m) - 2.0 * gammaln(1.0 + 1.0 / m)))


class LogNormal(eqx.Module):
    """Lognormal distribution: ``log s`` normal with mean ``log median`` and std ``sigma``."""

    median: Float[Array, ""] | float
    sigma: Float[Array, ""] | float

    def __check_init__(self):
        _check_positive(median=self.median)
        if not is_traced(self.sigma) and not float(self.sigma) >= 0.0:
            raise InvalidParameterError(f"lognormal sigma must be >= 0, got {self.sigma}")

    def from_normal(self, z):
        return self.median * jnp.exp(self.sigma * z)

    def mean(self):
        return self.median * jnp.exp(0.5 * self.sigma**2)

    def cov(self):
        return jnp.sqrt(jnp.expm1(self.sigma**2))


class CorrelatedNormal(eqx.Module):
    """Standard normal field at ``points`` ``(n, 2)`` with correlation ``exp(-d / length)``.

    ``sample(key)`` is ``L xi`` with ``L`` the Cholesky factor of the correlation matrix
    and ``xi`` i.i.d. standard normal: exact for any set of distinct points, ``O(n^2)``
    memory (limit :data:`MAX_CORRELATED_POINTS`). Points outside ``mask`` (padding slots)
    get independent values. Built on the host for a fixed specimen (once), or inside a
    traced function for a packing per realisation.
    """

    factor: Float[Array, "n n"]

    def __init__(self, points, length: float, mask=None):
        n = points.shape[0]
        if not is_traced(length) and not float(length) > 0.0:
            raise InvalidParameterError(f"correlation length must be > 0, got {length}")
        if n > MAX_CORRELATED_POINTS:
            raise InvalidParameterError(
                f"a correlated field at {n} points needs a {n}^2 Cholesky factor; "
                f"the limit is {MAX_CORRELATED_POINTS} points")
        points = jnp.asarray(points)
        d = jnp.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
        rho = jnp.exp(-d / length)
        if mask is not None:
            mask = jnp.asarray(mask, dtype=bool)
            rho = jnp.where(mask[:, None] & mask[None, :], rho, jnp.eye(n, dtype=rho.dtype))
        # distinct points keep exp(-d/l) positive definite; the jitter covers round-off
        self.factor = jnp.linalg.cholesky(rho + 1e-10 * jnp.eye(n, dtype=rho.dtype))

    def sample(self, key):
        return self.factor @ jax.random.normal(key, (self.factor.shape[0],), dtype=self.factor.dtype)


def normal_field(key, n: int, correlated: CorrelatedNormal | None = None, dtype=jnp.float64):
    """``(n,)`` standard normal variates: i.i.d., or the ``correlated`` field's."""
    if correlated is None:
        return jax.random.normal(key, (n,), dtype=dtype)
    if correlated.factor.shape[0] != n:
        raise ValueError(f"the correlated field has {correlated.factor.shape[0]} points, not {n}")
    return correlated.sample(key)


def sample(key, distribution, n: int, correlated: CorrelatedNormal | None = None):
    """``(n,)`` values of ``distribution`` (:class:`Weibull`, :class:`LogNormal`) from
    ``key``, i.i.d. or with the ``correlated`` field's spatial correlation."""
    return distribution.from_normal(normal_field(key, n, correlated))


def _check_positive(**values):
    for name, value in values.items():
        if not is_traced(value) and not float(value) > 0.0:
            raise InvalidParameterError(f"{name} must be > 0, got {value}")
