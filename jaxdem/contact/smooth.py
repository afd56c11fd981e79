"""Smoothed versions of the non-smooth functions of the contact laws.

Every function takes a width ``w`` (same units as ``x``); ``w = 0`` gives the hard
function exactly, and each smooth version converges to it as ``w -> 0`` with an
error of order ``w``:

- :func:`ramp`: ``max(x, 0)`` ~ ``w softplus(x / w)`` (error ``<= w ln 2``);
- :func:`step`: Heaviside ``x > 0`` ~ ``sigmoid(x / w)``;
- :func:`clamp`: ``clip(x, -L, L)`` ~ ``x - ramp(x - L) + ramp(-x - L)``.

``w`` may be a traced value; the hard branch is selected with ``jnp.where`` so that
the same compiled function serves every width (including 0) without NaN in the
gradient.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def _safe(w):
    return jnp.where(w > 0, w, 1.0)


def ramp(x, w):
    """Smooth ``max(x, 0)``."""
    ws = _safe(w)
    return jnp.where(w > 0, ws * jax.nn.softplus(x / ws), jnp.maximum(x, 0.0))


def step(x, w):
    """Smooth Heaviside ``x > 0`` (``1/2`` at ``x = 0`` when smoothed)."""
    ws = _safe(w)
    return jnp.where(w > 0, jax.nn.sigmoid(x / ws), (x > 0).astype(jnp.result_type(x, float)))


def clamp(x, limit, w):
    """Smooth ``clip(x, -limit, limit)`` for ``limit >= 0``."""
    return x - ramp(x - limit, w) + ramp(-x - limit, w)
