"""What a scene does not contain is not computed (the linear SPFC scenes of
``jaxdem solve``): the jaxpr of the compiled solve is inspected."""

import jax
import numpy as np
from jax.extend.core import jaxprs_in_params
from test_scene_cli import LATTICE_SCENE

from jaxdem.scene import load_scene
from jaxdem.solve import solve_static

GRAVITY = '\n[gravity]\ndensity = 2600.0\ng = [0.0, -9.81]\nthickness = 0.01\n'
EIGEN = '\n[eigenforces]\nlambda_n = 1.0\nlambda_t = 0.5\n'


def _scene(tmp_path, extra="", springs=""):
    text = LATTICE_SCENE.replace("kt = 5.0e7\n", "kt = 5.0e7\n" + springs) + extra
    if springs:  # a 2-DOF scene takes no moments
        text = text.replace("moment = 0.5\n", "")
    (tmp_path / "scene.toml").write_text(text)
    return load_scene(tmp_path / "scene.toml")


def _eqns(jaxpr):
    """Every equation of ``jaxpr`` and of its sub-jaxprs."""
    for eqn in jaxpr.eqns:
        yield eqn
        for sub in jaxprs_in_params(eqn.params):
            yield from _eqns(sub)


def _primitives(jaxpr):
    found = {}
    for eqn in _eqns(jaxpr):
        found[eqn.primitive.name] = found.get(eqn.primitive.name, 0) + 1
    return found


def _traced(scene):
    closed = jax.make_jaxpr(lambda p: solve_static(scene.system, p, method="cholesky").displacement)(scene.params)
    return closed.jaxpr, _primitives(closed.jaxpr)


def test_a_linear_scene_is_one_linear_solve_without_loops(tmp_path):
    """Linear springs: no contact law, no history, no Newton loop: the compiled solve has
    no while/scan/cond and exactly one linear solve (CHOLMOD's callback)."""
    jaxpr, prims = _traced(_scene(tmp_path))
    assert not {"while", "scan", "cond"} & set(prims)
    assert prims["custom_linear_solve"] == 1


def test_gravity_and_eigenforces_are_traced_only_when_the_scene_has_them(tmp_path):
    """Without [gravity] / [eigenforces] their arrays are not even inputs of the compiled
    solve, and it has fewer operations; with them, the inputs and the work appear."""
    plain = _scene(tmp_path)
    assert plain.params.body_force is None and plain.params.eigen is None
    sizes = {}
    for name, extra in (("plain", ""), ("gravity", GRAVITY), ("eigen", EIGEN), ("both", GRAVITY + EIGEN)):
        jaxpr, _ = _traced(_scene(tmp_path, extra))
        sizes[name] = (len(jaxpr.invars), len(jaxpr.eqns))
    assert sizes["gravity"][0] == sizes["plain"][0] + 1  # the body-force vector
    assert sizes["eigen"][0] == sizes["plain"][0] + 1  # the eigenforce array
    assert sizes["plain"][1] < min(sizes["gravity"][1], sizes["eigen"][1]) <= sizes["both"][1]


def test_rotations_off_compile_two_dofs_per_body(tmp_path):
    """``rotations = false``: the system and every array of the solve have 2 DOF per
    body (the linear solve's right-hand side is 2 n_bodies long)."""
    scene = _scene(tmp_path, springs="rotations = false\n")
    assert scene.system.dpb == 2 and scene.params.load.shape == (scene.system.n_bodies, 2)
    jaxpr, _ = _traced(scene)
    solves = [e for e in _eqns(jaxpr) if e.primitive.name == "custom_linear_solve"]
    assert len(solves) == 1 and {v.aval.shape for v in solves[0].outvars} == {(2 * scene.system.n_bodies,)}
    assert np.asarray(scene.solve().displacement).shape == (scene.system.n_bodies, 2)


# --- scenes with contact laws and FHEM scenes (jaxdem run) ---------------------------------

from test_scene_runs import FHEM_PLATE, SPFC_LAW  # noqa: E402

from jaxdem.solve.fhem_static import solve_fhem_static  # noqa: E402


def _load(tmp_path, text):
    (tmp_path / "scene.toml").write_text(text)
    return load_scene(tmp_path / "scene.toml")


def _run_jaxpr(scene):
    path = scene.path()
    closed = jax.make_jaxpr(lambda law: scene.run(path).U)(scene.law)
    return closed.jaxpr, _primitives(closed.jaxpr)


def test_a_law_scene_compiles_the_increments_and_newton_loop_that_an_elastic_one_does_not(tmp_path):
    """The [law] brings a scan over increments and Newton's while loop; the elastic scene of
    the same packing and supports has neither (one linear solve, tested above)."""
    law_scene = _load(tmp_path, SPFC_LAW)
    _, prims = _run_jaxpr(law_scene)
    assert prims["scan"] >= 1 and prims["while"] >= 1
    head, _ = SPFC_LAW.split("[law]")
    elastic = _load(tmp_path, head)
    assert not elastic.incremental
    _, linear = _traced(elastic)
    assert not {"while", "scan", "cond"} & set(linear)


def test_optional_law_terms_are_traced_only_when_given(tmp_path):
    """Eq. (21)'s power law and eq. (20)'s elliptic cap enter the compiled run only when the
    [law] names ``exponent`` / ``k0``: without them no ``pow`` and fewer operations."""
    sizes = {}
    for name, extra in (("plain", ""), ("eq21", "exponent = 0.5\ndelta_ref = 1.0e-5\n"), ("eq20", "k0 = 5.0e3\n")):
        jaxpr, prims = _run_jaxpr(_load(tmp_path, SPFC_LAW.replace("width = 0.05\n", "width = 0.05\n" + extra)))
        sizes[name] = sum(prims.values())
        if name == "plain":
            assert "pow" not in prims
        if name == "eq21":
            assert "pow" in prims
    assert sizes["plain"] < min(sizes["eq21"], sizes["eq20"])


def test_fhem_scene_prunes_gravity_and_is_one_linear_solve(tmp_path):
    """A linear FHEM scene: no loops, one linear solve; without [gravity] the body force is
    not an input; with [eigenstrain] the Eshelby forces appear."""
    def traced(text):
        scene = _load(tmp_path, text)
        closed = jax.make_jaxpr(lambda p: solve_fhem_static(scene.system, p, "cholesky").displacement)(scene.params)
        return scene, closed.jaxpr, _primitives(closed.jaxpr)

    plate, jaxpr, prims = traced(FHEM_PLATE)
    assert not {"while", "scan", "cond"} & set(prims) and prims["custom_linear_solve"] == 1
    weightless = FHEM_PLATE.replace("[gravity]\ndensity = 2500.0\n", "")
    bare, bare_jaxpr, bare_prims = traced(weightless)
    assert plate.params.body_force is not None and bare.params.body_force is None
    assert len(bare_jaxpr.invars) == len(jaxpr.invars) - 1 and len(bare_jaxpr.eqns) < len(jaxpr.eqns)
    swollen, sw_jaxpr, _ = traced(weightless + "[eigenstrain]\nexx = 1.0e-4\n")
    assert swollen.params.eigenstrain is not None and len(sw_jaxpr.invars) == len(bare_jaxpr.invars) + 1
