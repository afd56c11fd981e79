"""Named errors for bad input.

Every check that rejects user input raises a subclass of :class:`JaxdemError`
(itself a ``ValueError``) whose message names the offending bodies, contacts or
parameters, so that a bad scene never turns into a silent NaN. Checks skip traced values
(:func:`is_traced`): inside ``jit``, ``grad`` or ``vmap`` no concrete check can run, and
the caller checks concrete input at the edge.
"""

import jax


class JaxdemError(ValueError):
    """Base class of all jaxdem input and assembly errors."""


class EmptyPackingError(JaxdemError):
    """The packing holds no disks."""


class InvalidGeometryError(JaxdemError):
    """Non-finite coordinates, non-positive radii or degenerate walls."""


class OverlapError(JaxdemError):
    """Two disks (or a disk and a wall) overlap beyond the stated tolerance."""


class FloatingBodyError(JaxdemError):
    """Disks without any contact: they cannot be held in static equilibrium."""


class RigidBodyModeError(JaxdemError):
    """An assembly (or a single body) keeps an unconstrained zero-energy mode."""


class InvalidParameterError(JaxdemError):
    """Negative, NaN or infinite stiffness, or otherwise out-of-range parameters."""


class SingularAssemblyError(JaxdemError):
    """The linear solve failed: singular or numerically singular stiffness."""


class SceneError(JaxdemError):
    """A scene file is malformed: unknown keys, missing parts, wrong types."""


def is_traced(*values) -> bool:
    """Whether any value is a JAX tracer (inside jit/grad/vmap, where no check can run)."""
    return any(isinstance(v, jax.core.Tracer) for v in values)
