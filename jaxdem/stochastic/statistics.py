"""Statistics of Monte Carlo strength studies and the exact references they are checked against.

- :func:`weibull_fit`: maximum-likelihood Weibull modulus and scale of a strength sample,
  with asymptotic confidence intervals;
- :func:`size_effect_fit`: mean strength against specimen size, ``mean = A size^(-beta)``
  by weighted least squares in log-log, with the standard error of ``beta``;
- :func:`summary`: mean, standard deviation, coefficient of variation and the standard
  errors of the mean and of the CoV;
- exact references: the weakest-link chain (:func:`weakest_link`) and the equal-load-
  sharing fibre bundle (:func:`daniels_bundle`, Daniels 1945).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.special import digamma, gamma
from scipy.stats import norm

from jaxdem.errors import InvalidParameterError

# asymptotic variances of the Weibull MLE (Cohen 1965): var(m_hat) = 0.608 m^2 / n and
# var(log s0_hat) = 1.109 / (n m^2)
_VAR_M, _VAR_LOG_S0 = 6.0 / np.pi**2, 1.0 + 6.0 * (1.0 - np.euler_gamma) ** 2 / np.pi**2


@dataclass(frozen=True)
class WeibullFit:
    """``modulus`` and ``scale`` with ``(low, high)`` confidence intervals at ``confidence``."""

    modulus: float
    scale: float
    modulus_interval: tuple[float, float]
    scale_interval: tuple[float, float]
    confidence: float
    n: int


def _sample(values) -> np.ndarray:
    values = np.asarray(values, dtype=np.float64).ravel()
    if values.size < 2 or not np.all(np.isfinite(values)) or np.any(values <= 0):
        raise InvalidParameterError("a strength sample needs at least 2 finite, positive values")
    return values


def weibull_fit(values, confidence: float = 0.9) -> WeibullFit:
    """Maximum-likelihood fit of ``F(s) = 1 - exp(-(s / s0)^m)`` to positive ``values``.

    ``m`` solves ``sum s^m log s / sum s^m - 1/m - mean(log s) = 0`` (monotone in ``m``),
    then ``s0 = mean(s^m)^(1/m)``. The intervals are the asymptotic normal ones of
    ``log m`` and ``log s0`` (the MLE of ``m`` is biased high by about ``1.4 / n`` relative
    for small ``n``: ASTM C1239 tabulates the unbiasing factors).
    """
    s = _sample(values)
    if np.ptp(s) == 0:
        raise InvalidParameterError("all strengths are equal: the Weibull modulus is infinite")
    x = np.log(s / s.max())

    def score(m):
        w = np.exp(m * x)
        return np.sum(w * x) / np.sum(w) - 1.0 / m - x.mean()

    hi = 1.0
    while score(hi) < 0:
        hi *= 2.0
    m = brentq(score, 1e-6, hi, xtol=1e-12, rtol=1e-12)
    s0 = s.max() * np.mean(np.exp(m * x)) ** (1.0 / m)
    z = norm.ppf(0.5 + confidence / 2.0)
    dm = z * np.sqrt(_VAR_M / s.size)
    ds = z * np.sqrt(_VAR_LOG_S0 / s.size) / m
    return WeibullFit(float(m), float(s0), (float(m * np.exp(-dm)), float(m * np.exp(dm))),
                      (float(s0 * np.exp(-ds)), float(s0 * np.exp(ds))), confidence, int(s.size))


def weibull_plot_points(values):
    """``(log s, log(-log(1 - F)))`` with median ranks ``F = (i - 0.3) / (n + 0.4)``: the
    Weibull plot, on which a Weibull sample lies on a line of slope ``m``."""
    s = np.sort(_sample(values))
    F = (np.arange(1, s.size + 1) - 0.3) / (s.size + 0.4)
    return np.log(s), np.log(-np.log1p(-F))


def summary(values) -> dict:
    """``mean, std, cov, se_mean, se_cov, n`` of a sample (``ddof = 1``; ``std`` and what
    depends on it NaN for a single value; ``se_cov`` to first order, ``cov / sqrt(2 n)``
    times the kurtosis correction for normal-like samples)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    mean = float(v.mean())
    std = float(v.std(ddof=1)) if v.size > 1 else float("nan")
    cov = std / mean
    return {"mean": mean, "std": std, "cov": cov, "se_mean": std / np.sqrt(v.size),
            "se_cov": cov * np.sqrt((0.5 + cov**2) / v.size), "n": int(v.size)}


def mean_and_spread(values) -> tuple[float, float, float]:
    """``(mean, standard deviation, standard error)`` of a sample: :func:`summary`'s
    ``mean``, ``std`` and ``se_mean``."""
    s = summary(values)
    return s["mean"], s["std"], s["se_mean"]


@dataclass(frozen=True)
class SizeEffect:
    """``mean = amplitude * size^(-exponent)``; ``exponent_se`` its standard error."""

    exponent: float
    exponent_se: float
    amplitude: float


def size_effect_fit(sizes, means, se_means) -> SizeEffect:
    """Weighted least squares of ``log mean = log A - beta log size`` (weights from the
    standard errors of the means, ``se / mean`` in log). Weakest-link scaling of a
    ``d``-dimensional specimen predicts ``beta = d / m``."""
    sizes, means, se = (np.asarray(a, dtype=np.float64) for a in (sizes, means, se_means))
    if sizes.size < 2:
        raise InvalidParameterError("a size effect needs at least two sizes")
    X = np.stack([np.ones_like(sizes), -np.log(sizes)], axis=1)
    w = (means / np.maximum(se, 1e-300 * means)) ** 2
    cov = np.linalg.inv(X.T @ (w[:, None] * X))
    coef = cov @ X.T @ (w * np.log(means))
    dof = max(sizes.size - 2, 1)
    scale = max(1.0, float(np.sum(w * (np.log(means) - X @ coef) ** 2)) / dof) if sizes.size > 2 else 1.0
    return SizeEffect(float(coef[1]), float(np.sqrt(cov[1, 1] * scale)), float(np.exp(coef[0])))


def weakest_link(n_links: int, modulus: float, scale: float) -> dict:
    """A chain of ``n_links`` Weibull ``(m, s0)`` links: its strength, the smallest, is
    Weibull ``(m, s0 n^(-1/m))``, so ``mean = s0 n^(-1/m) Gamma(1 + 1/m)`` and the CoV
    ``sqrt(Gamma(1 + 2/m) / Gamma(1 + 1/m)^2 - 1)`` does not depend on ``n``."""
    m = modulus
    g1, g2 = gamma(1.0 + 1.0 / m), gamma(1.0 + 2.0 / m)
    mean = scale * n_links ** (-1.0 / m) * g1
    return {"mean": mean, "cov": float(np.sqrt(g2 / g1**2 - 1.0)),
            "dmean_dscale": mean / scale,
            "dmean_dmodulus": mean * (np.log(n_links) - digamma(1.0 + 1.0 / m)) / m**2}


def daniels_bundle(n_fibres: int, modulus: float, scale: float) -> dict:
    """An equal-load-sharing bundle of ``n_fibres`` Weibull fibres (Daniels 1945): the
    strength per fibre tends to ``theta (1 - F(theta))`` with ``theta = s0 m^(-1/m)``
    maximising it, i.e. ``s0 (m e)^(-1/m)``, with the standard deviation
    ``theta sqrt(F (1 - F) / n)``, ``F = 1 - exp(-1/m)``."""
    m = modulus
    theta = scale * m ** (-1.0 / m)
    F = -np.expm1(-1.0 / m)
    return {"mean": scale * (m * np.e) ** (-1.0 / m), "std": theta * np.sqrt(F * (1.0 - F) / n_fibres)}

