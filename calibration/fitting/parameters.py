"""Calibration parameters and their transforms to unconstrained values.

Optimisers work on unconstrained reals ``z``; each parameter maps them to its
physical range:

- ``"log"``: ``p = exp(z)`` (stiffnesses, strengths: positive, scale-free steps);
- ``"bounded"``: ``p = lo + (hi - lo) sigmoid(z)`` (friction ``tan(phi)``, ratios);
- ``"linear"``: ``p = z`` (anything unconstrained).

A :class:`ParameterSet` is the ordered list of specs; it converts between the
dict of physical values and the unconstrained vector, and names what it
rejects (:class:`~jaxdem.errors.InvalidParameterError`).
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from jaxdem.errors import InvalidParameterError

KINDS = ("log", "bounded", "linear")


@dataclass(frozen=True)
class Parameter:
    """One fitted parameter: ``name``, ``kind`` (:data:`KINDS`), ``initial`` value and,
    for ``"bounded"``, the open interval ``(lower, upper)``."""

    name: str
    initial: float
    kind: str = "log"
    lower: float | None = None
    upper: float | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InvalidParameterError(f"parameter {self.name!r}: kind must be one of {KINDS}, got {self.kind!r}")
        if not np.isfinite(self.initial):
            raise InvalidParameterError(f"parameter {self.name!r}: initial value must be finite")
        if self.kind == "log" and self.initial <= 0:
            raise InvalidParameterError(f"parameter {self.name!r} is positive (log transform); got {self.initial}")
        if self.kind == "bounded":
            if self.lower is None or self.upper is None or not self.lower < self.upper:
                raise InvalidParameterError(f"parameter {self.name!r}: bounded needs lower < upper")
            if not self.lower < self.initial < self.upper:
                raise InvalidParameterError(
                    f"parameter {self.name!r}: initial {self.initial} outside ({self.lower}, {self.upper})")

    def to_physical(self, z):
        if self.kind == "log":
            return jnp.exp(z)
        if self.kind == "bounded":
            return self.lower + (self.upper - self.lower) * jax.nn.sigmoid(z)
        return z

    def to_unconstrained(self, p):
        if self.kind == "log":
            return jnp.log(p)
        if self.kind == "bounded":
            s = (p - self.lower) / (self.upper - self.lower)
            return jnp.log(s) - jnp.log1p(-s)
        return jnp.asarray(p)


@dataclass(frozen=True)
class ParameterSet:
    """An ordered set of :class:`Parameter`."""

    parameters: tuple

    @property
    def names(self) -> tuple:
        return tuple(p.name for p in self.parameters)

    def initial(self) -> jnp.ndarray:
        """The unconstrained start vector."""
        return jnp.stack([p.to_unconstrained(jnp.asarray(p.initial, jnp.float64)) for p in self.parameters])

    def physical(self, z) -> dict:
        """``{name: value}`` for the unconstrained vector ``z`` (differentiable)."""
        return {p.name: p.to_physical(z[k]) for k, p in enumerate(self.parameters)}

    def unconstrained(self, values: dict) -> jnp.ndarray:
        return jnp.stack([p.to_unconstrained(jnp.asarray(values[p.name], jnp.float64)) for p in self.parameters])

    def jacobian(self, z) -> np.ndarray:
        """``d physical / d z`` (diagonal), to carry covariances to physical units."""
        return np.asarray(jax.jacfwd(lambda v: jnp.stack(list(self.physical(v).values())))(z))
