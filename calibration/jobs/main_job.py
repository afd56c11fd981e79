"""The main job, end to end: SPFC springs and bond strengths of a granite from lab data,
then a prediction of the scaled model with them.

``python -m calibration demo --out DIR`` reads ``calibration/examples/granite/lab.toml``:
Lac du Bonnet granite (E = 69 GPa, nu = 0.26, UCS = 200 MPa, BTS = 9 MPa) and the gauge
record of a scaled tunnel model (:mod:`calibration.lab.scaled_model`) that the FHEM produced
from E and nu alone (``make_lab.py`` next to it regenerates it). One bonded-disk
material (:class:`~calibration.lab.material.Material`: one packing procedure, one bond gap,
every specimen cut from periodic packings and shipped as data) is calibrated on the lab
tests and then asked to predict the scaled model:

1. ``elastic``: ``k_n, k_t`` so that the *mean* E and nu over an ensemble of periodic
   cells (one per packing seed) are the lab's;
2. ``strength``: bond ``N+, c`` (springs of stage 1, friction fixed) so that the *mean*
   UCS and BTS over ensembles of rectangles and discs are the lab's: the exact strengths
   of the hard brittle bond law with friction on closed cracks
   (:class:`~calibration.lab.strength.StrengthEnsemble`, :mod:`jaxdem.solve.brittle_peak`:
   one compiled program per ensemble, the gradient that of the mean);
3. ``prediction``: the scaled model's twins (an ensemble per resolution) with the stage-1
   springs, gauge by gauge against the lab record, with the ensemble's spread;
4. ``scaled_model``: the cross-check: ``k_n, k_t`` fitted to the gauges directly (mean of
   the coarsest twins), compared with stage 1's.

The fits weigh each target by its lab uncertainty and the ensemble's standard error
together, so the reported parameter uncertainties include the packing scatter. It writes
``report.md`` (all tables), ``result.json``, ``gauges.png`` (lab and prediction per
gauge), ``strength.png`` (the virtual tests at the fitted values) and ``history.png``
(loss per stage), and prints the report.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from calibration.fitting.labdata import load_lab
from calibration.fitting.parameters import Parameter, ParameterSet
from calibration.jobs.report import write_main_job_report
from calibration.jobs.stages import (
    find_test,
    fit_springs,
    fit_stage,
    material_cell,
    spring_parameters,
    with_ensemble_error,
)
from calibration.lab.material import LAB, RATIO_SCAN, Material, specimen_statistics
from calibration.lab.scaled_model import GAUGES, Tunnel, spfc_tunnel, tunnel_twin
from calibration.lab.strength import StrengthEnsemble
from calibration.lab.virtual_lab import ensemble_padding
from jaxdem.errors import JaxdemError

STALL = 1e-3  # the strength fit stops when five steps gain less than this (the peaks are piecewise smooth)
STRENGTH_STEPS = 30  # LM steps of the strength fit (a step of both 8-packing ensembles: ~3 s at 1 000 disks)


# smaller virtual tests, for the test suite and ``--small``
SMALL = Material(cell=150, specimen=40, disc=40, seeds=(0, 1), ratios=(0.3, 1.0), twins=(8e-3,),
                 twin_seeds=(0, 1))


def run_main_job(out, lab=LAB, material: Material = Material(), tunnel: Tunnel | None = None,
                 max_steps: int = 30, strength_steps: int = STRENGTH_STEPS) -> dict:
    """Run the stages (module docstring) and write the outputs to ``out``: at most
    ``max_steps`` LM steps per elastic and gauge fit, ``strength_steps`` per strength fit.
    A killed run restarts each stage from its checkpoint. Returns ``{stage: dict}``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tests = load_lab(lab)
    key = hashlib.sha1(repr((Path(lab).read_bytes(), material, tunnel, max_steps, strength_steps)).encode()
                       ).hexdigest()[:10]
    elastic_lab = find_test(tests, "elastic", ("E", "nu"))
    ucs_lab, bts_lab = find_test(tests, "uniaxial", ("UCS",)), find_test(tests, "brazilian", ("BTS",))
    gauge_lab = find_test(tests, "gauges", GAUGES)
    thickness = gauge_lab.specimen.get("thickness", 1.0)
    if tunnel is None:
        s = gauge_lab.specimen
        tunnel = Tunnel(s["width"], s["radius"], float(np.max(gauge_lab.curve["squeeze"])),
                        len(gauge_lab.curve["squeeze"]), thickness)
    stages, origins = {}, {}
    E2, nu = elastic_lab.results["E"] * thickness, elastic_lab.results["nu"]
    springs = spring_parameters(E2)

    # 1. springs from E and nu: the mean over the periodic cells of every packing
    cells, origins["periodic cell"] = zip(*(material.periodic_cell(seed) for seed in material.seeds))
    stages["elastic"], elastic = fit_springs(cells, elastic_lab, thickness, out, max_steps, key)
    kn, kt = (stages["elastic"]["result"].values[k] for k in ("kn", "kt"))

    # 2. bond strengths from UCS and BTS: the means over rectangles and discs of every packing
    rectangles, origins["UCS rectangle"] = material.strength_specimens("rectangle")
    discs, origins["Brazilian disc"] = material.strength_specimens("disc")
    ucs = StrengthEnsemble(rectangles, "uniaxial", material.bond_gap)
    bts = StrengthEnsemble(discs, "brazilian", material.bond_gap)
    strength_target = jnp.array([ucs_lab.results["UCS"], bts_lab.results["BTS"]]) * thickness
    sigma_s = jnp.array([ucs_lab.uncertainty["UCS"], bts_lab.uncertainty["BTS"]]) * strength_target
    # start: a bond whose force N+ over the disk's cross-section 2 r t matches the BTS, c = 2 N+
    n_plus = float(strength_target[1]) * 2.0 * material.mean_radius
    stages["strength"] = fit_strengths(ucs, bts, kn, kt, material.tan_phi, strength_target, sigma_s,
                                       {"tensile": n_plus, "cohesion": 2.0 * n_plus}, out, strength_steps, key,
                                       material.ratios)
    bonds = stages["strength"]["result"].values

    # 3. the scaled model predicted with the stage-1 springs, per twin resolution and packing
    lab_gauges = np.stack([gauge_lab.curve[g] for g in GAUGES], axis=1)
    twins = {}
    for radius in material.twins:
        made, runs, mechanisms = [], [], []
        cuts = [tunnel_twin(tunnel, radius, seed, material.bond_gap, material.fraction) for seed in material.twin_seeds]
        padding = ensemble_padding([twin for twin, _ in cuts], material.bond_gap)  # one compiled solve per size
        for seed, (twin, origin) in zip(material.twin_seeds, cuts):
            try:
                runs.append(spfc_tunnel(tunnel, twin, material.bond_gap, padding)[0])
                made.append((twin, origin))
            except JaxdemError as err:  # a packing whose cut leaves a mechanism: named, left out, reported
                mechanisms.append(f"seed {seed}: {type(err).__name__}")
        twins[radius] = {"specimens": [twin for twin, _ in made], "runs": runs, "left_out": mechanisms,
                         "readings": np.stack([np.asarray(run(kn, kt)) for run in runs])}
        origins[f"twin, r = {radius * 1e3:g} mm"] = [origin for _, origin in made]
    stages["prediction"] = {"name": "prediction", "twins": {r: {"readings": t["readings"], "left_out": t["left_out"],
                                                                "disks": [s.packing.n for s in t["specimens"]]}
                                                            for r, t in twins.items()}}

    # 4. cross-check: springs fitted to the gauges directly (mean of the coarsest twins)
    coarse = twins[material.twins[0]]["runs"]
    sigma_g = np.array([gauge_lab.uncertainty[g] for g in GAUGES]) * np.abs(lab_gauges).max(axis=0)

    def mean_gauges(kn, kt):
        return jnp.mean(jnp.stack([run(kn, kt) for run in coarse]), axis=0)

    stages["scaled_model"] = fit_stage(
        "scaled_model", lambda p: ((mean_gauges(p["kn"], p["kt"]) - lab_gauges) / sigma_g).reshape(-1), springs,
        {f"{g} (last step)": float(lab_gauges[-1, k]) for k, g in enumerate(GAUGES)}, out, max_steps, key)

    springs_x = [stages["scaled_model"]["result"].values[k] for k in ("kn", "kt")]
    specimens = {"periodic cell": [material_cell(material, seed) for seed in material.seeds],
                 "UCS rectangle": rectangles, "Brazilian disc": discs}
    specimens.update({f"twin, r = {r * 1e3:g} mm": t["specimens"] for r, t in twins.items()})
    summary = {
        "lab_gauges": lab_gauges,
        "cross_check_gauges": np.asarray(mean_gauges(*springs_x)),
        "elastic": np.asarray(elastic(kn, kt)),
        "elastic_of_cross_check": np.asarray(elastic(*springs_x)),
        "strengths": dict(zip(("UCS", "BTS"), map(np.asarray, stages["strength"]["members"](bonds)))),
        "strength_target": np.asarray(strength_target),
        "curves": {name: _curves(info) for name, info in stages["strength"]["results"].items()},
        "statistics": {name: [specimen_statistics(material, {name: s})[name] for s in group]
                       for name, group in specimens.items()},
        "origins": {name: list(o) for name, o in origins.items()},
        "uncertainty": {"E": elastic_lab.uncertainty["E"], "nu": elastic_lab.uncertainty["nu"],
                        "UCS": ucs_lab.uncertainty["UCS"], "BTS": bts_lab.uncertainty["BTS"]},
    }
    _write(out, stages, summary, material, tunnel, (E2, nu))
    return stages


def fit_strengths(ucs, bts, kn, kt, tan_phi, target, sigma, start, out, max_steps, key="strength",
                  ratios=RATIO_SCAN):
    """Fit the bond strengths ``tensile, cohesion`` (log) so that the ensemble means of the
    exact brittle strengths ``ucs`` and ``bts``
    (:class:`~calibration.lab.strength.StrengthEnsemble`) give ``target`` (UCS, BTS)
    within ``sigma`` (the lab's; the ensembles' standard errors are added in quadrature),
    springs ``kn, kt`` fixed. Returns the stage dict (with ``model``: bonds -> mean (UCS,
    BTS), ``members``: bonds -> both ensembles' strengths, ``results``: every member's
    :class:`~jaxdem.solve.brittle_peak.PeakInfo` at the fitted bonds, ``{"uniaxial": ...,
    "Brazilian": ...}``, and ``ratio_scan``).

    The peaks are piecewise smooth in the bonds (a bond more or less breaks before the
    peak), so a local fit from a poor start stalls. The start comes from homogeneity:
    scaling both strengths by ``s`` scales every peak by ``s`` exactly (the break
    sequence is unchanged), so UCS/BTS depends on ``N+ / c`` alone. A scan of ``ratios``
    picks the ``N+ / c`` whose mean UCS/BTS is closest to the lab's, ``s`` then matches the
    BTS, and Levenberg-Marquardt polishes both.
    """

    def members(p):
        args = (kn, kt, p["tensile"], p["cohesion"], tan_phi)
        return ucs(*args), bts(*args)

    def strengths(p):
        return jnp.stack([jnp.mean(m) for m in members(p)])

    scale = max(start.values())
    scan = [(ratio, np.asarray(strengths({"tensile": ratio * scale, "cohesion": scale}))) for ratio in ratios]
    goal = float(target[0] / target[1])
    ratio, (_, bts_there) = min(scan, key=lambda item: abs(np.log(item[1][0] / item[1][1] / goal)))
    scale *= float(target[1]) / bts_there
    start = {"tensile": ratio * scale, "cohesion": scale}
    targets = {"UCS t (N/m)": float(target[0]), "BTS t (N/m)": float(target[1])}
    weights = with_ensemble_error(sigma, np.stack([np.asarray(m) for m in members(start)], axis=1))
    bonds = ParameterSet(tuple(Parameter(k, v, "log") for k, v in start.items()))
    stage = fit_stage("strength", lambda p: (strengths(p) - target) / weights, bonds, targets, out, max_steps, key,
                   stall=STALL)
    fitted = stage["result"].values
    args = (kn, kt, fitted["tensile"], fitted["cohesion"], tan_phi)
    results = {"uniaxial": ucs.info(*args), "Brazilian": bts.info(*args)}
    scan = [(r, float(u / b)) for r, (u, b) in scan]
    return dict(stage, model=strengths, members=members, results=results, ratio_scan=scan,
                weights=np.asarray(weights))


def _curves(info) -> list:
    """``(platen displacement, load, bracketed)`` of every member: the load at each break
    of the saw-tooth search (:class:`~jaxdem.solve.brittle_peak.PeakInfo`)."""
    curves = []
    for load, travel, bracketed in zip(np.asarray(info.load), np.asarray(info.multiplier), np.asarray(info.bracketed)):
        ok = np.isfinite(load)
        curves.append((travel[ok], load[ok], bool(bracketed)))
    return curves


def _write(out, stages, summary, material, tunnel, elastic_target):
    write_main_job_report(out, stages, summary, material, tunnel, elastic_target)
    (out / "result.json").write_text(json.dumps({
        name: {"values": s["result"].values, "std": s["result"].std, "steps": s["result"].steps,
               "evaluations": s["result"].evaluations, "reached": s["result"].reached,
               "message": s["result"].message, "seconds": s["seconds"], "targets": s["targets"]}
        for name, s in stages.items() if "result" in s}, indent=2))
