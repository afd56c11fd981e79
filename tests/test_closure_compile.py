"""A system closed over by a jitted function costs no constant folding.

The getting-started example's pattern, ``jax.jit(jax.value_and_grad(lambda kn: solve_static(system, ...)))``,
makes every array of ``system`` a constant of the program. Index work on constants (a
gather of the free mask by the pattern's rows) is then folded by XLA at compile time,
element by element: seconds at 10^6 DOF. ``reduce_to_free`` does that work on the host
instead, so the traced program holds no gather of constants.
"""

import re

import jax
import numpy as np

import jaxdem as jd
from jaxdem.solve import solve_static


def _lattice(n):
    packing = jd.triangular_packing(n, n, radius=1e-3)
    topo = jd.detect_contacts(packing, [jd.platen(packing, "bottom"), jd.platen(packing, "top")], contact_tol=1e-6)
    system = jd.spfc_system(topo)
    prescribed = np.zeros((system.n_bodies, 3))
    prescribed[-1, 1] = -1e-6
    return system, prescribed


def _boolean_gathers(hlo: str) -> int:
    """Gathers that produce booleans (index work on masks) in an HLO module's text."""
    return len(re.findall(r"= pred\[[^\]]*\][^=]*gather\(", hlo))


def test_the_readme_closure_traces_no_index_work_on_constants():
    system, prescribed = _lattice(12)

    def gauge(kn, s):
        return solve_static(s, jd.spfc_params(s, kn, 2.5e8, prescribed=prescribed)).displacement[:, 1].sum()

    closure = jax.jit(jax.value_and_grad(lambda kn: gauge(kn, system)))
    passed = jax.jit(jax.value_and_grad(gauge))
    assert _boolean_gathers(closure.lower(1e9).as_text(dialect="hlo")) == 0
    # the same solve with the system as an argument gathers its mask at run time: the check sees it
    assert _boolean_gathers(passed.lower(1e9, system).as_text(dialect="hlo")) > 0
    (v1, g1), (v2, g2) = closure(1e9), passed(1e9, system)
    np.testing.assert_allclose([v1, g1], [v2, g2], rtol=1e-12)
