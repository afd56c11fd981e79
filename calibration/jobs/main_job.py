"""The main job, end to end: one bonded-disk material of a granite from its lab tests, then
the scaled model predicted with exactly those parameters, elastic and through failure.

``python -m calibration demo --out DIR`` reads ``calibration/examples/granite/lab.toml``:
Lac du Bonnet granite (E = 69 GPa, nu = 0.26, UCS = 200 MPa, direct tensile strength
6.9 MPa, Brazilian 9 MPa, fracture toughness) and two records of a scaled tunnel model
(:mod:`calibration.lab.scaled_model`) that the FHEM produced: the elastic gauges from E and
nu alone, and the failure record (:mod:`calibration.lab.fhem_tunnel`: random cells,
softening interfaces fitted to the UCS and the direct tensile strength, their fracture
energy from the toughness), the reference the failure stage predicts. The
material (:class:`~calibration.lab.material.Material`, :data:`GRANITE`) bonds every pair
of disks within ``reach`` mean radii, each bond spanning its gap; its specimens are cut
from shipped periodic packings. Every strength is read at a test's **peak**, on the
saw-tooth path of the hard brittle bond law (:func:`~jaxdem.solve.brittle_peak.search`:
event by event, the whole assembly re-solved after every break, friction on closed
cracks), which stops once the load has fallen 30 % below its peak:

1. ``elastic``: ``k_n, k_t`` so that the *mean* E and nu over periodic cells (one per
   packing) are the lab's;
2. ``strength``: bond ``N+, c`` (springs of stage 1, friction fixed) so that the mean UCS
   (rectangles between glued platens, at their peak) and the mean direct tensile strength
   (the same rectangles pulled apart, at their peak) are the lab's. Scaling both strengths
   scales every peak (the break sequence is unchanged), so UCS / tensile strength depends
   on ``N+ / c`` alone: a scan of ``Material.ratios`` starts
   the fit, whose Levenberg-Marquardt steps take the gradient of the ensemble means (one
   adjoint solve per peak: :class:`~calibration.lab.strength.StrengthEnsemble`);
   ``size check``: the fitted bonds' UCS and tensile strength on larger rectangles
   (``Material.checks``), which the fit does not see; ``crack initiation``: the fitted
   rectangles' UCS records with a lateral strain gauge, crack initiation read where the
   lateral strain leaves its elastic line (:mod:`calibration.lab.crack_initiation`);
3. ``disc``: the Brazilian disc at the fitted law, loaded over a narrow arc of its rim
   (:data:`DISC_ARC`, as the ISRM's curved jaws load it), its peak against the lab's BTS
   and its first crack (not a target: the lab's own BTS is a second tensile reading);
4. ``prediction``: the scaled model's twins with the stage-1 springs, gauge by gauge
   against the lab record (elastic);
5. ``failure``: the twins of the material's first twin resolution, the fitted bonds
   scaled to their disk radius, loaded through their peak
   (:class:`~calibration.lab.scaled_model.TunnelFailure`): first crack, the zones' first
   cracks, the peak; the gradients of the mean first-crack and peak loads in ``N+``, ``c``
   and ``tan phi`` and what they identify (Fisher information);
6. ``scaled_model``: the cross-check: ``k_n, k_t`` fitted to the gauges directly (mean of
   the twins), compared with stage 1's.

The fits weigh each target by its lab uncertainty and the ensemble's standard error
together. It writes ``report.md``, ``result.json`` (its ``summary``: one row per target and
per predicted quantity, SI), ``gauges.png``, ``strength.png``, ``cracks.png`` and
``history.png``, and prints the report.
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from tqdm.auto import tqdm

from calibration.fitting.labdata import LabDataError, load_lab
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
from calibration.lab.crack_initiation import lateral_gauge, lateral_strain_initiation
from calibration.lab.material import LAB, Material, specimen_statistics
from calibration.lab.scaled_model import GAUGES, Tunnel, TunnelFailure, failure_record, spfc_tunnel, tunnel_twin
from calibration.lab.strength import StrengthEnsemble, brazilian_specimen, uniaxial_specimen
from calibration.lab.virtual_lab import ensemble_padding
from jaxdem.errors import JaxdemError
from jaxdem.solve.brittle_peak import CASCADE_DROP, GO_ON, StateRule

STALL = 1e-3  # the strength fit stops when five steps gain less than this (the peaks are piecewise smooth)
STRENGTH_TOL = 1e-2  # ... or once its loss (half the sum of squared residuals, in sigmas) is below this: 0.1 sigma each
STRENGTH_STEPS = 30  # LM steps of the strength fit
GAUGE_STALL = 1e-4  # the gauge cross-check stops when five steps gain less than this (its misfit is the twins')
MAX_BREAKS = 3000  # breaks searched per strength specimen (a 250-disk UCS rectangle peaks after about 250)
DISC_DROP = CASCADE_DROP  # the disc runs until its load has fallen this far below its peak, as the other tests
# The disc's loading arc, half-angle (rad): the ISRM suggested method's curved jaws (radius 1.5 R) meet the disc over
# about 10 degrees at failure. The platens hold the rim disks within it (one or two on a 250-disk disc).
DISC_ARC = np.radians(5.0)
DISC_NU = 1.0 / 3.0  # the largest nu of a disk material with k_t >= 0 (the triangular lattice at k_t = 0)

# The main job's material: bonds to every neighbour within 1.6 mean radii (about 8 bonds per
# disk in a 250-disk rectangle, platens included; 5.6 within one radius), so that the
# bonds' cohesion sets the UCS at every specimen size (within one radius the UCS of
# specimens from 500 disks on depends on the tensile bond strength alone); 250-disk strength
# specimens, 1 000-disk periodic cells and 8 packings each, the 5 mm twins of the scaled
# model (912-disk packings) over 8 packings; the fitted bonds read again on 500- and 1 000-disk
# rectangles.
GRANITE = Material(reach=1.6, cell=1000, specimen=250, disc=250, ratios=(0.1, 0.15, 0.2), twins=(5e-3,),
                   twin_seeds=tuple(range(8)), checks=(500, 1000))
# smaller virtual tests, for the test suite and ``--small``
SMALL = Material(reach=1.6, cell=150, specimen=60, disc=60, seeds=(0, 1), ratios=(0.15,), twins=(8e-3,),
                 twin_seeds=(0, 1), checks=(120,))


def check_reachable(elastic_lab) -> None:
    """A named error, before any virtual test runs, for an elastic target that no bonded
    disk material reaches: its nu lies in ``(-1, 1/3)`` (2D, linear normal and tangential
    springs; ``1/3`` at ``k_t = 0``, ``-1`` as ``k_t / k_n`` grows without bound)."""
    nu = elastic_lab.results["nu"]
    if not -1.0 < nu < DISC_NU:
        raise LabDataError(f"test {elastic_lab.name!r}: nu = {nu:g} is outside what a bonded disk material "
                           f"reaches, -1 < nu < 1/3 (random packings reach a narrower range)")


def run_main_job(out, lab=LAB, material: Material = GRANITE, tunnel: Tunnel | None = None,
                 max_steps: int = 30, strength_steps: int = STRENGTH_STEPS) -> dict:
    """Run the stages (module docstring) and write the outputs to ``out``: at most
    ``max_steps`` LM steps per elastic and gauge fit, ``strength_steps`` per strength fit.
    A killed run restarts each fit from its checkpoint. Returns ``{stage: dict}``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tests = load_lab(lab)
    key = hashlib.sha1(repr((Path(lab).read_bytes(), material, tunnel, max_steps, strength_steps)).encode()
                       ).hexdigest()[:10]
    elastic_lab = find_test(tests, "elastic", ("E", "nu"))
    ucs_lab, dts_lab = find_test(tests, "uniaxial", ("UCS",)), find_test(tests, "tension", ("DTS",))
    bts_lab = find_test(tests, "brazilian", ("BTS",))
    gauge_lab = find_test(tests, "gauges", GAUGES)
    failure_lab = next((t for t in tests if t.type == "failure"), None)  # the failure record, where the lab has one
    check_reachable(elastic_lab)
    thickness = gauge_lab.specimen.get("thickness", 1.0)
    if tunnel is None:
        tunnel = Tunnel.of_record(gauge_lab)
    stages, origins, seconds = {}, {}, {}
    E2, nu = elastic_lab.results["E"] * thickness, elastic_lab.results["nu"]
    springs = spring_parameters(E2)
    reach, closing = material.bond_reach, material.closing_gap * material.mean_radius

    # 1. springs from E and nu: the mean over the periodic cells of every packing
    cells, origins["periodic cell"] = zip(*(material.periodic_cell(seed) for seed in material.seeds))
    stages["elastic"], elastic = fit_springs(cells, elastic_lab, thickness, out, max_steps, key)
    kn, kt = (stages["elastic"]["result"].values[k] for k in ("kn", "kt"))

    # 2. bond strengths from the UCS and the direct tensile strength, both at their peaks
    rectangles, origins["strength rectangle"] = material.strength_specimens("rectangle")
    discs, origins["Brazilian disc"] = material.strength_specimens("disc")
    t0 = time.perf_counter()
    ensembles = strength_ensembles(material, rectangles)
    seconds["strength specimens"] = time.perf_counter() - t0
    target = np.array([ucs_lab.results["UCS"], dts_lab.results["DTS"]]) * thickness
    sigma = np.array([ucs_lab.uncertainty["UCS"], dts_lab.uncertainty["DTS"]]) * target
    n_plus = float(target[1]) * 2.0 * material.mean_radius  # a bond's force over the disk's cross-section 2 r t
    stages["strength"] = fit_strengths(ensembles, (kn, kt, material.tan_phi), target, sigma, n_plus, out,
                                       strength_steps, key, material.ratios)
    bonds = stages["strength"]["result"].values
    law = (kn, kt, bonds["tensile"], bonds["cohesion"], material.tan_phi)
    stages["size check"] = size_check(material, law)
    stages["crack initiation"] = crack_initiation(material, rectangles, law)

    # 3. the Brazilian disc at the fitted law: its peak against the lab's BTS
    t0 = time.perf_counter()
    disc_tests = [brazilian_specimen(d, reach, MAX_BREAKS, closing, arc=DISC_ARC) for d in discs]
    stages["disc"] = {"name": "disc", "tests": disc_tests, "records": [t.record(*law, DISC_DROP) for t in disc_tests],
                      "arc": DISC_ARC,
                      "seconds": time.perf_counter() - t0}

    # 4. the scaled model predicted with the stage-1 springs (elastic gauges), per twin resolution and packing
    lab_gauges = np.stack([gauge_lab.curve[g] for g in GAUGES], axis=1)
    t0 = time.perf_counter()
    twins = {}
    for radius in material.twins:
        made, runs, mechanisms = [], [], []
        cuts = [tunnel_twin(tunnel, radius, seed, material.bond_gap, material.fraction) for seed in material.twin_seeds]
        padding = ensemble_padding([twin for twin, _ in cuts], reach)  # one compiled solve per size
        for seed, (twin, origin) in zip(material.twin_seeds, cuts):
            try:
                runs.append(spfc_tunnel(tunnel, twin, reach, padding)[0])
                made.append((twin, origin))
            except JaxdemError as err:  # a packing whose cut leaves a mechanism: named, left out, reported
                mechanisms.append(f"seed {seed}: {type(err).__name__}")
        twins[radius] = {"specimens": [twin for twin, _ in made], "runs": runs, "left_out": mechanisms,
                         "readings": np.stack([np.asarray(run(kn, kt)) for run in runs])}
        origins[f"twin, r = {radius * 1e3:g} mm"] = [origin for _, origin in made]
    stages["prediction"] = {"name": "prediction", "seconds": time.perf_counter() - t0,
                            "twins": {r: {"readings": t["readings"], "left_out": t["left_out"],
                                          "disks": [s.packing.n for s in t["specimens"]]} for r, t in twins.items()}}

    # 5. the twins through failure with the fitted bonds
    stages["failure"] = predict_failure(tunnel, twins, material, law)

    # 6. cross-check: springs fitted to the gauges directly (mean of the coarsest twins)
    coarse = twins[material.twins[0]]["runs"]
    sigma_g = np.array([gauge_lab.uncertainty[g] for g in GAUGES]) * np.abs(lab_gauges).max(axis=0)

    def mean_gauges(kn, kt):
        return jnp.mean(jnp.stack([run(kn, kt) for run in coarse]), axis=0)

    stages["scaled_model"] = fit_stage(
        "scaled_model", lambda p: ((mean_gauges(p["kn"], p["kt"]) - lab_gauges) / sigma_g).reshape(-1), springs,
        {f"{g} (last step)": float(lab_gauges[-1, k]) for k, g in enumerate(GAUGES)}, out, max_steps, key,
        stall=GAUGE_STALL)

    stages["specimens"] = {"strength rectangle": rectangles, "Brazilian disc": discs,
                           "twin": twins[material.twins[0]]["specimens"]}
    springs_x = [stages["scaled_model"]["result"].values[k] for k in ("kn", "kt")]
    specimens = {"periodic cell": [material_cell(material, seed) for seed in material.seeds],
                 "strength rectangle": rectangles, "Brazilian disc": discs}
    specimens.update({f"twin, r = {r * 1e3:g} mm": t["specimens"] for r, t in twins.items()})
    strength = stages["strength"]
    summary = {
        "lab_gauges": lab_gauges,
        "cross_check_gauges": np.asarray(mean_gauges(*springs_x)),
        "elastic": np.asarray(elastic(kn, kt)),
        "elastic_of_cross_check": np.asarray(elastic(*springs_x)),
        "strengths": {name: np.asarray(v) for name, v in strength["members"](bonds).items()},
        "strength_target": target,
        "lab": {"E": elastic_lab.results["E"], "nu": nu, "UCS": ucs_lab.results["UCS"],
                "DTS": dts_lab.results["DTS"], "BTS": bts_lab.results["BTS"]},
        "uncertainty": {"E": elastic_lab.uncertainty["E"], "nu": elastic_lab.uncertainty["nu"],
                        "UCS": ucs_lab.uncertainty["UCS"], "DTS": dts_lab.uncertainty["DTS"],
                        "BTS": bts_lab.uncertainty["BTS"]},
        "thickness": thickness,
        "failure_reference": failure_lab,
        "statistics": {name: [specimen_statistics(material, {name: s})[name] for s in group]
                       for name, group in specimens.items()},
        "origins": {name: list(o) for name, o in origins.items()},
        "seconds": seconds,
    }
    _write(out, stages, summary, material, tunnel, (E2, nu))
    return stages


def fit_strengths(ensembles: dict, springs, target, sigma, n_plus: float, out, max_steps, key="strength",
                  ratios=(0.1,)) -> dict:
    """Fit the bond strengths ``tensile, cohesion`` (log) so that the ensemble means of the
    two strength ensembles ``ensembles`` (``{name:``
    :class:`~calibration.lab.strength.StrengthEnsemble` ``}``, compression first) give
    ``target`` within ``sigma`` (the lab's; the ensembles' standard errors are added in
    quadrature), ``springs = (kn, kt, tan_phi)`` fixed. Returns the stage dict (with
    ``model``: bonds -> the means, ``members``: bonds -> ``{name: (K,) strengths}``,
    ``info``: ``{name: PeakInfo}`` at the fitted bonds, ``ratio_scan``).

    The peaks are piecewise smooth in the bonds (a bond more or less breaks before the
    peak), so a local fit from a poor start stalls. The start comes from homogeneity:
    scaling both strengths by ``s`` scales every peak by ``s`` exactly, so the ratio of the
    two strengths depends on ``N+ / c`` alone. A scan of ``ratios`` (``N+ / c``) at the
    strength scale ``n_plus`` gives the start (:func:`_start`: the ratio interpolated to
    the target's), ``s`` then matches the second target, and Levenberg-Marquardt polishes
    both with the gradient of the means."""
    kn, kt, tan_phi = springs
    names = tuple(ensembles)

    def members(p):
        return {name: ens(kn, kt, p["tensile"], p["cohesion"], tan_phi) for name, ens in ensembles.items()}

    def strengths(p):
        return jnp.stack([jnp.mean(m) for m in members(p).values()])

    start = time.perf_counter()
    scan = [(ratio, np.asarray(strengths({"tensile": n_plus, "cohesion": n_plus / ratio}))) for ratio in ratios]
    ratio, second = _start(scan, float(target[0] / target[1]))
    scale = n_plus * float(target[1]) / second
    begin = {"tensile": scale, "cohesion": scale / ratio}
    targets = {f"{name} t (N/m)": float(v) for name, v in zip(names, target)}
    weights = with_ensemble_error(sigma, np.stack([np.asarray(m) for m in members(begin).values()], axis=1))
    bonds = ParameterSet(tuple(Parameter(k, v, "log") for k, v in begin.items()))
    scan_seconds = time.perf_counter() - start
    stage = fit_stage("strength", lambda p: (strengths(p) - target) / weights, bonds, targets, out, max_steps, key,
                      stall=STALL, tol=STRENGTH_TOL)
    fitted = stage["result"].values
    info = {name: ens.info(kn, kt, fitted["tensile"], fitted["cohesion"], tan_phi) for name, ens in ensembles.items()}
    return dict(stage, model=strengths, members=members, info=info, names=names,
                ratio_scan=[(r, float(a / b)) for r, (a, b) in scan], weights=np.asarray(weights),
                stress_per_load={name: np.asarray(e.stacked.stress_per_load) for name, e in ensembles.items()},
                points={name: np.asarray(e.stacked.points) for name, e in ensembles.items()},
                seconds=stage["seconds"] + scan_seconds)


def size_check(material: Material, law) -> dict:
    """Stage 2's bonds on the larger rectangles of ``material.checks``: per size, every
    packing's UCS and direct tensile strength (N/m, saw-tooth peaks as in the fit) and the
    rectangles' width in mean radii. A fitted specimen stands for larger ones where their
    means agree within the lab's uncertainty."""
    t0 = time.perf_counter()
    sizes = {}
    for n in material.checks:
        rectangles, _ = material.strength_specimens("rectangle", n=n)
        sizes[n] = {name: np.asarray(ens(*law)) for name, ens in strength_ensembles(material, rectangles).items()}
        sizes[n]["width_over_radius"] = material.width_over_radius(rectangles)
    return {"name": "size check", "sizes": sizes, "seconds": time.perf_counter() - t0}


def crack_initiation(material: Material, rectangles, law) -> dict:
    """Stage 2's bonds in the UCS test of every fitted rectangle, recorded through its peak
    with a lateral strain gauge (:func:`~calibration.lab.crack_initiation.lateral_gauge`):
    per rectangle the crack initiation read from the lateral strain, with the record's peak
    (Pa) and its stress-lateral-strain path up to the peak
    (:func:`~calibration.lab.crack_initiation.lateral_strain_initiation`)."""
    t0 = time.perf_counter()
    readings = []
    for rectangle in rectangles:
        test, gauge = gauged_ucs_test(material, rectangle)
        readings.append(lateral_strain_initiation(test.record(*law, probes=gauge), float(test.stress_per_load)))
    return {"name": "crack initiation", "readings": readings, "seconds": time.perf_counter() - t0}


def gauged_ucs_test(material: Material, rectangle):
    """``(test, gauge)``: the UCS test of ``rectangle`` bonded as ``material`` bonds it
    (:func:`~calibration.lab.strength.uniaxial_specimen`, up to :data:`MAX_BREAKS` breaks)
    and its lateral strain gauge (:func:`~calibration.lab.crack_initiation.lateral_gauge`),
    the probes of its record."""
    test = uniaxial_specimen(rectangle, material.bond_reach, MAX_BREAKS, material.closing_gap * material.mean_radius)
    return test, lateral_gauge(rectangle, test.system.n_bodies)


def strength_ensembles(material: Material, rectangles, rule: StateRule = GO_ON) -> dict:
    """``{"UCS": ensemble, "DTS": ensemble}``: the saw-tooth UCS and direct tension
    (:class:`~calibration.lab.strength.StrengthEnsemble`, up to :data:`MAX_BREAKS` breaks)
    of ``rectangles`` bonded as ``material`` bonds them, going on past unsettled events
    under ``rule``."""
    closing = material.closing_gap * material.mean_radius
    return {name: StrengthEnsemble(rectangles, kind, material.bond_reach, MAX_BREAKS, closing_gap=closing, rule=rule)
            for name, kind in (("UCS", "uniaxial"), ("DTS", "tension"))}


def _start(scan, goal: float):
    """``(N+ / c, second strength there at the scan's scale)``: where the scan's ratio of the
    two strengths crosses ``goal``, interpolated linearly in the logs between the two scanned
    ratios that bracket it, else the scanned ratio closest to it."""
    ratios = np.log([r for r, _ in scan])
    misfit = np.array([np.log(a / b / goal) for _, (a, b) in scan])
    second = np.log([b for _, (_, b) in scan])
    order = np.argsort(ratios)
    ratios, misfit, second = ratios[order], misfit[order], second[order]
    for k in range(len(ratios) - 1):
        if misfit[k] * misfit[k + 1] <= 0 and misfit[k] != misfit[k + 1]:
            w = misfit[k] / (misfit[k] - misfit[k + 1])
            return float(np.exp(ratios[k] + w * (ratios[k + 1] - ratios[k]))), float(
                np.exp(second[k] + w * (second[k + 1] - second[k])))
    k = int(np.argmin(np.abs(misfit)))
    return float(np.exp(ratios[k])), float(np.exp(second[k]))


def predict_failure(tunnel: Tunnel, twins: dict, material: Material, law) -> dict:
    """Stage 5: every twin of the first resolution of ``material.twins`` loaded through its
    peak at ``law`` (:class:`~calibration.lab.scaled_model.TunnelFailure`), the bonds'
    ``N+`` and ``c`` scaled to the twins' disk radius
    (:meth:`~calibration.lab.material.Material.bonds_at`), its
    :func:`~calibration.lab.scaled_model.failure_record`, and the gradients of the mean
    first-crack and peak loads in ``log N+``, ``log c`` and ``tan phi`` (one adjoint solve per
    load and twin, at each record's state)."""
    t0 = time.perf_counter()
    radius = material.twins[0]
    kn, kt, fitted_tensile, fitted_cohesion, tan_phi = law
    tensile, cohesion = material.bonds_at(radius, fitted_tensile, fitted_cohesion)
    records, grads = [], []
    theta = jnp.array([np.log(tensile), np.log(cohesion), tan_phi])
    for twin in tqdm(twins[radius]["specimens"], desc="failure (twins)"):
        test = TunnelFailure(tunnel, twin, material.bond_reach, material.closing_gap)
        record = test.run(kn, kt, tensile, cohesion, tan_phi)
        records.append(failure_record(test, record))

        def loads(th, test=test, record=record):
            args = (kn, kt, jnp.exp(th[0]), jnp.exp(th[1]), th[2])
            return jnp.stack([test.first_crack(record, *args), test.peak(record, *args)])

        value, jac = np.asarray(loads(theta)), np.asarray(jax.jacfwd(loads)(theta))
        records[-1]["jax_loads"] = value.tolist()
        grads.append(jac)
    return {"name": "failure", "records": records, "jacobian": np.stack(grads), "radius": radius,
            "bonds": (tensile, cohesion), "seconds": time.perf_counter() - t0}


def _write(out, stages, summary, material, tunnel, elastic_target):
    rows = write_main_job_report(out, stages, summary, material, tunnel, elastic_target)
    fits = {name: {"values": s["result"].values, "std": s["result"].std, "steps": s["result"].steps,
                   "evaluations": s["result"].evaluations, "reached": s["result"].reached,
                   "message": s["result"].message, "seconds": s["seconds"], "targets": s["targets"]}
            for name, s in stages.items() if "result" in s}
    failure = [{k: v for k, v in r.items() if k not in ("path", "cracks")} for r in stages["failure"]["records"]]
    (out / "result.json").write_text(json.dumps({
        "summary": rows, "fits": fits,
        "law": {**stages["elastic"]["result"].values, **stages["strength"]["result"].values,
                "tan_phi": material.tan_phi, "reach": material.bond_reach, "closing_gap": material.closing_gap},
        "crack_initiation": [{k: r[k] for k in ("stress", "ratio", "event", "first_crack_ratio", "peak")}
                             for r in stages["crack initiation"]["readings"]],
        "failure": failure,
        "failure_twins": {"radius": stages["failure"]["radius"], "tensile": stages["failure"]["bonds"][0],
                          "cohesion": stages["failure"]["bonds"][1]},
        "paths": [r["path"] for r in stages["failure"]["records"]],
    }, indent=1))


