"""The static particle flow code (SPFC, paper section 3) with linear springs.

Rigid disks (and rigid walls) joined at their contact points by a normal and a
tangential spring (eq. 11):

    N = k_n Delta_n + lambda_n,   Q = k_t Delta_t + lambda_t,

with the jumps ``Delta`` of :mod:`jaxdem.geometry.kinematics` (eq. 17a), tension
positive, and eigenforces ``lambda`` (eq. 10). The rotation of eq. (12)-(14) into
``x, y`` is the transposed jump operator: the generalised force on the bodies is
``B^T (N, Q)``, whose third row is the moment ``r_i Q`` of eq. (18). Static
equilibrium (eq. 19) is ``B^T (N, Q) = f_ext + reactions``, i.e.
``K U = f_ext - B^T lambda`` with ``K = sum_c B_c^T diag(k_n, k_t) B_c``.

DOFs per body: ``(u_x, u_y, phi)`` with rotations, ``(u_x, u_y)`` without (the
paper allows it; it is exact only when ``k_t = 0`` or the scene has no rotation
to transmit, ``docs/theory.md``, "Corrections to the paper"). Global DOF ``b * dpb + k``.

Units and scaling: arrays of :class:`SPFCParams` are in the user's units; the
solver works in units of ``length`` (the mean disk radius) and ``k_ref`` (the mean
active ``k_n``), so scaling stiffnesses and loads or lengths leaves the solve
unchanged to round-off (see :func:`jaxdem.solve.solve_static`).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float, Int

from jaxdem.errors import FloatingBodyError
from jaxdem.geometry.contacts import ContactTopology
from jaxdem.geometry.kinematics import jump_operator
from jaxdem.geometry.rigid import rigid_body_modes
from jaxdem.linalg.sparse import SparsePattern, build_pattern


class SPFCParams(eqx.Module):
    """Differentiable inputs of an SPFC solve (user units).

    - `kn`, `kt`: ``(nc,)`` normal and tangential spring stiffness per contact.
    - `load`: ``(n_bodies, dpb)`` point forces ``(F_x, F_y)`` and moment ``M``.
    - `prescribed`: ``(n_bodies, dpb)`` values of the prescribed DOFs (ignored on
      free DOFs).
    - `eigen`: ``(nc, 2)`` eigenforces ``(lambda_n, lambda_t)`` (eq. 10-11), or
      ``None`` (then no eigenforce term is traced).
    - `body_force`: ``(2,)`` weight per unit area ``rho g t`` applied to each disk
      as ``pi r^2 rho g t`` (volume weight of Fig. 3), or ``None``.
    """

    kn: Float[Array, " nc"]
    kt: Float[Array, " nc"]
    load: Float[Array, "nb dpb"]
    prescribed: Float[Array, "nb dpb"]
    eigen: Float[Array, "nc 2"] | None = None
    body_force: Float[Array, " 2"] | None = None


class SPFCSystem(eqx.Module):
    """Static topology of an SPFC assembly, ready for ``jit`` (see module docstring).

    Build it with :func:`spfc_system`. Arrays: ``i, j`` body indices ``(nc,)``;
    ``b`` the jump operators in scaled units (``phi`` columns divided by
    ``length``) ``(nc, 2, 2 dpb)``; ``dofs`` ``(nc, 2 dpb)``; ``mask`` ``(nc,)`` 1 on
    real contacts; ``free`` ``(n_dof,)``; ``disk_area`` ``(n_disks,)``; ``centre``
    ``(n_bodies, 2)`` reference points (disk centres, wall reference points).
    """

    i: Int[Array, " nc"]
    j: Int[Array, " nc"]
    b: Float[Array, "nc 2 m"]
    dofs: Int[Array, "nc m"]
    mask: Float[Array, " nc"]
    free: Bool[Array, " ndof"]
    pattern: SparsePattern
    disk_area: Float[Array, " nd"]
    centre: Float[Array, "nb 2"]
    length: float = eqx.field(static=True)
    n_disks: int = eqx.field(static=True)
    n_bodies: int = eqx.field(static=True)
    rotations: bool = eqx.field(static=True)

    @property
    def dpb(self) -> int:
        """DOFs per body: 3 with rotations, 2 without."""
        return 3 if self.rotations else 2

    @property
    def dtype(self):
        """Floating dtype of the system (float64 by default, float32 on request)."""
        return self.b.dtype

    @property
    def n_dof(self) -> int:
        return self.n_bodies * self.dpb

    @property
    def n_contacts(self) -> int:
        return int(self.i.shape[0])

    def dof_scale(self) -> Float[Array, " dpb"]:
        """User displacement per scaled DOF: ``(L, L, 1)``."""
        return jnp.array([self.length, self.length, 1.0][: self.dpb], dtype=self.dtype)

    def jumps(self, U: Float[Array, "nb dpb"]) -> Float[Array, "nc 2"]:
        """Contact jumps ``(Delta_n, Delta_t)`` (eq. 17a) from body DOFs (user units)."""
        scaled = (U / self.dof_scale()).reshape(-1)[self.dofs]
        return self.length * jnp.einsum("cra,ca->cr", self.b, scaled)

    def generalised_forces(self, F: Float[Array, "nc 2"]) -> Float[Array, "nb dpb"]:
        """``B^T (N, Q)`` summed per body: forces and moments the springs need (eq. 19)."""
        per_dof = jnp.einsum("cra,cr->ca", self.b, F)
        scaled = jax.ops.segment_sum(per_dof.reshape(-1), self.dofs.reshape(-1), num_segments=self.n_dof)
        force_scale = jnp.array([1.0, 1.0, self.length][: self.dpb], dtype=self.dtype)
        return scaled.reshape(self.n_bodies, self.dpb) * force_scale

    def stiffness_blocks(self, k: Float[Array, "nc 2"]) -> Float[Array, "nc m m"]:
        """Per-contact ``B^T diag(k_n, k_t) B`` in scaled units (eq. 13, 16), as the sum of
        the normal and tangential rows' outer products: XLA runs an ``einsum`` over 10^6
        contacts as that many tiny matrix products, 3x slower."""
        kb = self.b * (k * self.mask[:, None])[:, :, None]
        return sum(kb[:, r, :, None] * self.b[:, r, None, :] for r in range(self.b.shape[1]))

    def external_forces(self, params: SPFCParams) -> Float[Array, "nb dpb"]:
        """Point loads plus volume weight (only traced when the scene has gravity)."""
        f = params.load
        if params.body_force is not None:
            weight = self.disk_area[:, None] * params.body_force[None, :]
            f = f.at[: self.n_disks, :2].add(weight)
        return f

    def contact_forces(self, U, params: SPFCParams) -> Float[Array, "nc 2"]:
        """``(N, Q)`` of eq. (11), tension positive; zero on padding slots."""
        F = jnp.stack([params.kn, params.kt], axis=1) * self.jumps(U)
        if params.eigen is not None:
            F = F + params.eigen
        return F * self.mask[:, None]


def solver_units(kn, mask, length: float, dpb: int, xp=jnp):
    """The units the SPFC solvers work in (``docs/theory.md``, "Conventions"): ``(k_ref,
    force_unit)``, ``k_ref`` the mean ``k_n`` over the active contacts (``mask`` 1 or
    True) and ``force_unit`` ``(dpb,)`` the force and moment units ``k_ref L`` and
    ``k_ref L^2`` (``L = length``), in ``kn``'s dtype. ``xp``: ``jax.numpy`` inside the
    solves, ``numpy`` in the host searches."""
    k_ref = xp.sum(kn * mask) / xp.maximum(xp.sum(mask), 1.0)
    return k_ref, k_ref * length * xp.asarray([1.0, 1.0, length][:dpb], dtype=xp.result_type(kn))


def spfc_system(topology: ContactTopology, rotations: bool = True, fixed=None, dtype=jnp.float64,
                length: float | None = None) -> SPFCSystem:
    """Build the static SPFC system of a contact topology.

    **Arguments:**

    - `topology`: from :func:`jaxdem.geometry.detect_contacts`.
    - `rotations`: 3 DOF per body (``True``) or 2 (``False``).
    - `fixed`: ``(n_bodies, dpb)`` boolean mask of prescribed DOFs. Default: every
      wall DOF prescribed, every disk DOF free.
    - `dtype`: ``jnp.float64`` (default) or ``jnp.float32`` (see docs/guide/conventions.md for where
      float32 is accurate enough; the KLU backend is float64 only).
    - `length`: the solver's length unit (default: the mean disk radius); systems of
      different packings stacked for one ``vmap`` need the same one.

    **Returns:** an :class:`SPFCSystem`.

    Raises :class:`FloatingBodyError` naming the free disks that have no contact.
    """
    dpb = 3 if rotations else 2
    nb = topology.n_bodies
    if fixed is None:
        fixed = np.zeros((nb, dpb), dtype=bool)
        fixed[topology.n_disks:] = True
    fixed = np.asarray(fixed, dtype=bool)
    if fixed.shape != (nb, dpb):
        raise ValueError(f"fixed mask must have shape {(nb, dpb)}, got {fixed.shape}")
    counts = topology.coordination()
    floating = np.flatnonzero((counts[: topology.n_disks] == 0) & ~fixed[: topology.n_disks].all(axis=1))
    if floating.size:
        raise FloatingBodyError(
            f"{floating.size} disks have no contact and cannot be held in equilibrium: "
            f"{floating[:20].tolist()}{' ...' if floating.size > 20 else ''}"
        )

    length = float(np.mean(topology.radius)) if length is None else float(length)
    centre = topology.centre
    arm_i = topology.point - centre[topology.i]
    arm_j = topology.point - centre[topology.j] - topology.shift
    b = jump_operator(topology.normal, arm_i / length, arm_j / length, rotations)
    b = b * topology.mask[:, None, None]
    body_dofs = np.arange(nb * dpb).reshape(nb, dpb)
    dofs = np.concatenate([body_dofs[topology.i], body_dofs[topology.j]], axis=1)
    if jnp.dtype(dtype) not in (jnp.float32, jnp.float64):
        raise ValueError(f"dtype must be float32 or float64, got {dtype}")
    return SPFCSystem(
        i=jnp.asarray(topology.i), j=jnp.asarray(topology.j), b=jnp.asarray(b, dtype=dtype),
        dofs=jnp.asarray(dofs, dtype=jnp.int32), mask=jnp.asarray(topology.mask, dtype=dtype),
        free=jnp.asarray(~fixed.reshape(-1)),
        pattern=build_pattern(dofs, nb * dpb, rigid_body_modes((centre - centre.mean(axis=0)) / length, dpb).astype(dtype),
                              dpb),
        disk_area=jnp.asarray(np.pi * topology.radius**2, dtype=dtype), centre=jnp.asarray(centre), length=length,
        n_disks=topology.n_disks, n_bodies=nb, rotations=rotations,
    )


def spfc_params(system: SPFCSystem, kn, kt, load=None, prescribed=None, eigen=None, body_force=None) -> SPFCParams:
    """:class:`SPFCParams` with scalar shortcuts broadcast to their full shapes.

    ``kn``, ``kt`` may be scalars or ``(nc,)`` arrays; ``load`` and ``prescribed``
    default to zeros of shape ``(n_bodies, dpb)``. Everything is cast to the
    system's dtype.
    """
    nc, shape = system.n_contacts, (system.n_bodies, system.dpb)

    def cast(value, default_shape=None):
        if value is None:
            return None if default_shape is None else jnp.zeros(default_shape, dtype=system.dtype)
        return jnp.asarray(value, dtype=system.dtype)

    return SPFCParams(
        kn=jnp.broadcast_to(cast(kn), (nc,)),
        kt=jnp.broadcast_to(cast(kt), (nc,)),
        load=cast(load, shape).reshape(shape),
        prescribed=cast(prescribed, shape).reshape(shape),
        eigen=None if eigen is None else jnp.broadcast_to(cast(eigen), (nc, 2)),
        body_force=None if body_force is None else cast(body_force).reshape(2),
    )
