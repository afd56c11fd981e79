"""The main job, end to end: SPFC springs and bond strengths of a granite from lab data.

``python -m calibration demo --out DIR`` reads ``calibration/examples/granite/lab.toml``:
Lac du Bonnet granite (E = 69 GPa, nu = 0.26, UCS = 200 MPa, BTS = 9 MPa) and the gauge
record of a scaled tunnel model (:mod:`calibration.scaled_model`) that the FHEM produced
from E and nu alone (``make_lab.py`` next to it regenerates it). One bonded-disk
material (:class:`Material`: random polydisperse disks of one mean radius, the same
packing procedure and bond gap everywhere) is then calibrated in three stages, each a
Levenberg-Marquardt fit with its own report:

1. ``scaled_model``: ``k_n, k_t`` so that the SPFC scaled model reads the lab's gauges;
2. ``elastic``: ``k_n, k_t`` so that a periodic cell of the material has the lab's E and
   nu (the homogenisation route; its springs are compared with stage 1's);
3. ``strength``: bond ``N+, c`` (springs of stage 2, friction fixed) so that the virtual
   uniaxial and Brazilian tests give the lab's UCS and BTS.

It writes ``report.md`` (all tables), ``result.json``, ``gauges.png`` (lab and
calibrated model per gauge), ``strength.png`` (the virtual tests at the fitted values)
and ``history.png`` (loss per stage), and prints the summary table.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path

import jax.numpy as jnp
import numpy as np

import jaxdem as jd

from .fit import fit
from .labdata import LabDataError, load_lab
from .parameters import Parameter, ParameterSet
from .scaled_model import GAUGES, Tunnel, spfc_tunnel
from .virtual_lab import brazilian_test, periodic_elastic_test, uniaxial_test

LAB = Path(__file__).parent / "examples" / "granite" / "lab.toml"
RELOCATIONS = 3  # strength fits, each on platen paths located at the previous fit's bonds
RATIO_SCAN = (0.1, 0.2, 0.35, 0.5, 0.7, 1.0, 1.5, 2.5)  # N+ / c tried for the start of the strength fit
STALL = 1e-3  # strength fits stop when five steps gain less than this: their peaks are resolved to ~1 %


@dataclass(frozen=True)
class Material:
    """The bonded-disk material: disks of ``mean_radius`` (m), uniform radii +-30 %, packed
    to jamming, bonded across gaps up to ``bond_gap`` mean radii, friction ``tan_phi``;
    ``cell``, ``specimen`` and ``disc`` are the disk counts of the virtual tests, packed
    to ``fraction`` between walls (small boxes jam lower); ``ratios``: the ``N+ / c``
    scanned for the start of the strength fit (:func:`fit_strengths`)."""

    mean_radius: float = 5e-3
    bond_gap: float = 0.15
    tan_phi: float = 0.5
    width: float = 0.05
    seed: int = 0
    cell: int = 300
    specimen: int = 120
    disc: int = 100
    fraction: float = 0.80
    ratios: tuple = RATIO_SCAN

    def periodic_cell(self):
        from jaxdem.geometry import random_periodic_cell, remove_floating

        packing, cell = random_periodic_cell(self.cell, seed=self.seed)
        packing = remove_floating(packing, self.bond_gap, 3, cell=cell)
        return jd.detect_contacts(packing, cell=cell, contact_tol=self.bond_gap)

    def strength_tests(self):
        from jaxdem.geometry import random_disc, random_specimen

        options = dict(width=self.width, bond_gap=self.bond_gap)
        specimen = random_specimen(self.specimen, bond_gap=self.bond_gap, seed=self.seed,
                                   fraction=self.fraction).scaled(self.mean_radius)
        disc = random_disc(self.disc, bond_gap=self.bond_gap, seed=self.seed, fraction=self.fraction).scaled(
            self.mean_radius)
        return uniaxial_test(specimen, **options), brazilian_test(disc, **options)


# smaller virtual tests, for the test suite and ``--small``
SMALL = Material(cell=150, specimen=40, disc=40, fraction=0.76, ratios=(0.3, 1.0))


def _find(tests, kind, keys):
    for t in tests:
        if t.type == kind and all(k in t.results or k in t.curve for k in keys):
            return t
    raise LabDataError(f"the main job needs a lab test of type {kind!r} with {', '.join(keys)}")


def _stage(name, residuals, parameters, targets, out, max_steps, key, stall=1e-14):
    """One fit, checkpointed under a name that carries ``key`` (a digest of the lab data
    and the set-up), so that a rerun resumes only the same problem."""
    start = time.perf_counter()
    Path(out).mkdir(parents=True, exist_ok=True)
    result = fit(residuals, parameters, max_steps=max_steps, checkpoint=Path(out) / f"{name}-{key}.eqx", resume=True,
                 stall=stall)
    return {"name": name, "result": result, "targets": targets, "seconds": time.perf_counter() - start}


def run_main_job(out, lab=LAB, material: Material = Material(), tunnel: Tunnel | None = None,
                 max_steps: int = 30) -> dict:
    """Run the three stages (module docstring) and write the outputs to ``out``.
    A killed run restarts each stage from its checkpoint. Returns ``{stage: dict}``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tests = load_lab(lab)
    key = hashlib.sha1(repr((Path(lab).read_bytes(), material, tunnel, max_steps)).encode()).hexdigest()[:10]
    elastic_lab = _find(tests, "elastic", ("E", "nu"))
    ucs_lab, bts_lab = _find(tests, "uniaxial", ("UCS",)), _find(tests, "brazilian", ("BTS",))
    gauge_lab = _find(tests, "gauges", GAUGES)
    thickness = gauge_lab.specimen.get("thickness", 1.0)
    if tunnel is None:
        s = gauge_lab.specimen
        tunnel = Tunnel(s["width"], s["radius"], float(np.max(gauge_lab.curve["squeeze"])),
                        len(gauge_lab.curve["squeeze"]), thickness)
    stages = {}

    # 1. springs from the scaled model's gauges
    run_gauges, tunnel_packing = spfc_tunnel(tunnel, material.mean_radius, material.seed, material.bond_gap)
    lab_gauges = np.stack([gauge_lab.curve[g] for g in GAUGES], axis=1)
    sigma = np.array([gauge_lab.uncertainty[g] for g in GAUGES]) * np.abs(lab_gauges).max(axis=0)
    E2, nu = elastic_lab.results["E"] * thickness, elastic_lab.results["nu"]
    springs = ParameterSet((Parameter("kn", 0.1 * E2, "log"), Parameter("kt", 0.01 * E2, "log")))
    stages["scaled_model"] = _stage(
        "scaled_model", lambda p: ((run_gauges(p["kn"], p["kt"]) - lab_gauges) / sigma).reshape(-1), springs,
        {f"{g} (last step)": float(lab_gauges[-1, k]) for k, g in enumerate(GAUGES)}, out, max_steps, key)

    # 2. springs from E and nu (periodic cell of the same material)
    cell = material.periodic_cell()
    elastic = periodic_elastic_test(cell)
    target = jnp.array([E2, nu])
    sigma_e = jnp.array([elastic_lab.uncertainty["E"], elastic_lab.uncertainty["nu"]]) * target
    stages["elastic"] = _stage("elastic", lambda p: (elastic(p["kn"], p["kt"]) - target) / sigma_e, springs,
                               {"E t (N/m)": E2, "nu": nu}, out, max_steps, key)
    kn, kt = (stages["elastic"]["result"].values[k] for k in ("kn", "kt"))

    # 3. bond strengths from UCS and BTS
    ucs, bts = material.strength_tests()
    strength_target = jnp.array([ucs_lab.results["UCS"], bts_lab.results["BTS"]]) * thickness
    sigma_s = jnp.array([ucs_lab.uncertainty["UCS"], bts_lab.uncertainty["BTS"]]) * strength_target
    # start: a bond whose force N+ over the disk's cross-section 2 r t matches the BTS, c = 2 N+
    n_plus = float(strength_target[1]) * 2.0 * material.mean_radius
    stages["strength"] = fit_strengths(ucs, bts, kn, kt, material.tan_phi, strength_target, sigma_s,
                                       {"tensile": n_plus, "cohesion": 2.0 * n_plus}, out, max_steps, key,
                                       material.ratios)
    results = stages["strength"]["results"]  # the virtual tests at the fitted bonds

    springs_1 = [stages["scaled_model"]["result"].values[k] for k in ("kn", "kt")]
    summary = {
        "gauges": (lab_gauges, np.asarray(run_gauges(*springs_1)), np.asarray(run_gauges(kn, kt))),
        "elastic_of_stage1": np.asarray(elastic(*springs_1)),
        "elastic": np.asarray(elastic(kn, kt)),
        "strength": np.array([float(test.strength(r)) for test, r in zip((ucs, bts), results)]),
        "strength_target": np.asarray(strength_target),
        "curves": {name: _curve(test, r) for name, test, r in zip(("uniaxial", "Brazilian"), (ucs, bts), results)},
        "disks": {"scaled model": tunnel_packing.n, "periodic cell": cell.n_disks, "UCS specimen": ucs.packing.n,
                  "Brazilian disc": bts.packing.n},
    }
    _write(out, stages, summary, material, tunnel, (E2, nu))
    return stages


def fit_strengths(ucs, bts, kn, kt, tan_phi, target, sigma, start, out, max_steps, key="strength",
                  ratios=RATIO_SCAN):
    """Fit the bond strengths ``tensile, cohesion`` (log) so that the virtual tests ``ucs``
    and ``bts`` (:class:`~calibration.virtual_lab.PlatenTest`) give ``target`` (UCS, BTS)
    within ``sigma``, springs ``kn, kt`` fixed. Returns the stage dict (with ``model``:
    bonds -> (UCS, BTS), ``results``: the two incremental runs at the fitted bonds,
    ``ratio_scan`` and ``relocations``).

    The peak loads are only piecewise smooth in the bonds (a bond more or less breaks
    before the peak), so a local fit from a poor start stalls. The start comes from
    homogeneity instead: scaling both strengths by ``s`` scales UCS and BTS by ``s``
    (the platen paths follow), so UCS/BTS depends on ``N+ / c`` alone. A scan of
    ``ratios`` of ``N+ / c`` (each on located paths) picks the one whose
    UCS/BTS is closest to the lab's, ``s`` then matches the BTS, and Levenberg-Marquardt
    polishes both, on paths located again at each fit's result until both peaks lie
    inside them (at most :data:`RELOCATIONS` fits).
    """

    def strengths(p):
        args = (kn, kt, p["tensile"], p["cohesion"], tan_phi)
        return jnp.stack([ucs.strength(ucs(*args)), bts.strength(bts(*args))])

    def located(bonds):
        for test in (ucs, bts):
            test.locate(kn, kt, bonds["tensile"], bonds["cohesion"], tan_phi)
        return np.asarray(strengths(bonds))

    scale = max(start.values())
    scan = [(ratio, located({"tensile": ratio * scale, "cohesion": scale})) for ratio in ratios]
    goal = float(target[0] / target[1])
    ratio, (_, bts_there) = min(scan, key=lambda item: abs(np.log(item[1][0] / item[1][1] / goal)))
    scale *= float(target[1]) / bts_there
    start = {"tensile": ratio * scale, "cohesion": scale}
    targets = {"UCS t (N/m)": float(target[0]), "BTS t (N/m)": float(target[1])}
    for attempt in range(RELOCATIONS):
        located(start)
        bonds = ParameterSet(tuple(Parameter(k, v, "log") for k, v in start.items()))
        stage = _stage(f"strength{attempt}", lambda p: (strengths(p) - target) / sigma, bonds, targets, out,
                       max_steps, key, stall=STALL)
        start = stage["result"].values
        args = (kn, kt, start["tensile"], start["cohesion"], tan_phi)
        results = (ucs(*args), bts(*args))
        if ucs.bracketed(results[0]) and bts.bracketed(results[1]):
            break
    scan = [(r, float(u / b)) for r, (u, b) in scan]
    return dict(stage, model=strengths, results=results, relocations=attempt, ratio_scan=scan)


def _curve(test, result):
    """``(platen displacement, load, bracketed)`` over the converged increments."""
    ok = np.asarray(result.converged)
    return (-np.asarray(result.U[:, test.top[0], 1])[ok], np.asarray(test.load(result))[ok],
            test.bracketed(result))


def _write(out, stages, summary, material, tunnel, elastic_target):
    from .report import write_main_job_report

    write_main_job_report(out, stages, summary, material, tunnel, elastic_target)
    (out / "result.json").write_text(json.dumps({
        name: {"values": s["result"].values, "std": s["result"].std, "steps": s["result"].steps,
               "evaluations": s["result"].evaluations, "reached": s["result"].reached,
               "message": s["result"].message, "seconds": s["seconds"], "targets": s["targets"]}
        for name, s in stages.items()}, indent=2))
