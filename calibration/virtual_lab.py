"""Virtual lab tests: pure, differentiable jaxdem runs that return what a lab measures.

- :func:`lattice_elastic_test`: the homogenised 2D moduli ``(E2, nu2)`` of a periodic
  SPFC cell (``jaxdem.periodic_moduli``) as a function of ``(k_n, k_t)``: the
  elastic test of a bonded-particle material;
- :func:`uniaxial_test`: initial modulus and peak stress (UCS) of a lattice block
  compressed between platens, one incremental run with smoothed bonds;
- :func:`brazilian_test`: the first-crack tensile strength of a flattened lattice disc.

Wall contacts carry compression and friction only; bonds break in tension or shear
(residual friction after). All are pure functions of the spring and bond parameters
(model units: disk radius 1).
"""

from __future__ import annotations

import jax.numpy as jnp

import jaxdem as jd


def lattice_elastic_test(topology):
    """``(k_n, k_t) -> (E2, nu2)`` of the periodic ``topology`` (plane stress, unit thickness)."""

    def run(kn, kt):
        E, nu, _ = jd.periodic_moduli(topology, kn, kt)
        return jnp.stack([E, nu])

    return run


def _platen_run(packing, steps, squeeze, width):
    """``(run, topology)``: ``run(kn, kt, tensile, cohesion, tan_phi) -> IncrementalResult``
    of ``packing`` between a fixed bottom and a top platen moved down by ``squeeze`` in
    ``steps`` increments; bonds break in tension or shear, platens only press and rub."""
    from jaxdem.contact import bonded_with_walls
    from jaxdem.solve.incremental import LoadPath, run_spfc

    topology = jd.detect_contacts(packing, [jd.platen(packing, "bottom"), jd.platen(packing, "top")])
    system = jd.spfc_system(topology)
    presc = jnp.zeros((steps, system.n_bodies, system.dpb)).at[:, -1, 1].set(-jnp.linspace(0.0, squeeze, steps))
    path = LoadPath(jnp.zeros_like(presc), presc)

    def run(kn, kt, tensile, cohesion, tan_phi):
        law = bonded_with_walls(topology, tensile, cohesion, kn=kn, kt=kt, tan_phi=tan_phi, width=width,
                                shear_breaks=True)
        return run_spfc(system, law, path)

    return run, topology


def uniaxial_test(nx: int = 10, ny: int = 12, steps: int = 40, strain: float = 0.02, width: float = 0.01):
    """Uniaxial compression of a triangular-lattice block (radius 1) between platens.
    Returns ``run(kn, kt, tensile, cohesion, tan_phi) -> (E2, UCS, result)``: the initial
    modulus (force per length), the peak stress and the incremental result."""
    packing = jd.triangular_packing(nx, ny)
    height = float(packing.x[:, 1].max() - packing.x[:, 1].min() + 2.0)
    span = float(packing.x[:, 0].max() - packing.x[:, 0].min() + 2.0)
    platen, _ = _platen_run(packing, steps, strain * height, width)

    def run(kn, kt, tensile, cohesion, tan_phi):
        result = platen(kn, kt, tensile, cohesion, tan_phi)
        stress = -result.reaction[:, -1, 1] / span
        return stress[1] / (strain / (steps - 1)), jnp.max(stress), result

    return run


def brazilian_test(across: int = 11, width: float = 0.01):
    """The flattened lattice Brazilian disc (:func:`jaxdem.geometry.lattice_disc`) between platens.

    Returns ``run(kn, kt, tensile, cohesion, tan_phi) -> BTS``, the tensile strength
    ``2 P / (pi D)`` at the first tensile crack. Up to the first crack the response is
    linear, so the platen load that brings the most stretched bond to its tensile
    strength is ``P_1 / max(N_1 / N+)`` from one small elastic increment: exact and
    smooth in the parameters (shear failures near the platens do not count). The peak
    load over a longer path is no strength measure here: a lattice of shear-plastic bonds
    keeps taking load after the first crack (``tests/test_fracture.py``).
    """
    platen, topology = _platen_run(jd.geometry.lattice_disc(across), 2, 1e-4 * across, width)
    bonded = ~topology.is_wall_contact
    diameter = 2.0 * across

    def run(kn, kt, tensile, cohesion, tan_phi):
        result = platen(kn, kt, tensile, cohesion, tan_phi)
        stretch = jnp.max(jnp.where(jnp.asarray(bonded), result.force[1, :, 0], -jnp.inf)) / tensile
        return 2.0 * (-result.reaction[1, -1, 1]) / (stretch * jnp.pi * diameter)

    return run


def gauge_test(nx: int = 8, ny: int = 6, gauges=None, squeeze: float = 1e-3):
    """A scaled model with displacement gauges: a lattice block (radius 1) on a fixed floor,
    pressed by a platen moved down by ``squeeze`` and sheared sideways by ``squeeze / 2``
    (so that both springs matter). Returns ``(run, gauges)``: ``run(kn, kt)`` gives the
    ``(u_x, u_y)`` of the gauge disks, flattened, then the platen's load cell
    ``(F_x, F_y)``, from one linear static solve. Under displacement control the
    displacements alone depend on ``k_t / k_n`` only: the load cell fixes the scale."""
    import numpy as np

    from jaxdem.solve.static import solve_static

    packing = jd.triangular_packing(nx, ny)
    topology = jd.detect_contacts(packing, [jd.platen(packing, "bottom"), jd.platen(packing, "top")])
    system = jd.spfc_system(topology)
    if gauges is None:  # disks along the middle row and one column
        y, x = packing.x[:, 1], packing.x[:, 0]
        mid = np.flatnonzero(np.abs(y - np.median(y)) < 0.5)
        gauges = np.concatenate([mid[:: max(1, mid.size // 4)], np.argsort(np.abs(x - np.median(x)))[:3]])
    gauges = np.unique(np.asarray(gauges))
    prescribed = np.zeros((system.n_bodies, system.dpb))
    prescribed[-1, :2] = [0.5 * squeeze, -squeeze]

    def run(kn, kt):
        solution = solve_static(system, jd.spfc_params(system, kn, kt, prescribed=prescribed))
        return jnp.concatenate([solution.displacement[gauges, :2].reshape(-1), solution.reaction[-1, :2]])

    return run, gauges
