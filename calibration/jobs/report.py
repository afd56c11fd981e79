"""The main job's report: ``report.md`` (targets, parameters, the disc, the prediction
elastic and through failure, specimen statistics, time per stage), the rows of
``result.json``'s ``summary`` and the figures (gauges, strength curves, failure path,
crack maps, fit histories)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calibration.fitting.report import pyplot
from calibration.lab.block_stress import stress_factors
from calibration.lab.crack_initiation import DEPARTURE
from calibration.lab.scaled_model import GAUGES, ZONES, mean_curve, platen_curve
from jaxdem.solve.brittle_peak import INTACT
from jaxdem.stochastic.statistics import mean_and_spread

PREDICTION_GOAL = 0.05  # a gauge is predicted when the ensemble mean is within this of the lab
FAILURE_GOAL = 0.10  # a failure load is predicted when the ensemble mean is within this of the reference
DISC_GOALS = {"peak over first crack": 1.3, "drop after the peak": 0.5, "BTS": 0.15}
SPALLING = (0.4, 0.6)  # the sidewall's tangential stress over the UCS where granite starts to spall
CRACK_INITIATION = (0.3, 0.47)  # crack initiation over the peak in granite's uniaxial tests, read from the strains


def _pm(values, digits=4) -> str:
    """``mean +- std`` of a sample."""
    mean, std, _ = mean_and_spread(values)
    return f"{mean:.{digits}g} +- {std:.2g}"


def _row(quantity, reference, values, goal, reading=None, unit="", reference_se=None) -> dict:
    """One ``summary`` row: the ensemble mean of ``values`` against ``reference`` (``None``:
    none available; ``reference_se``: its standard error, where it is an ensemble mean
    too), ``goal`` a relative tolerance or a ``(low, high)`` window of the mean."""
    values = np.asarray(values, dtype=float)
    mean, _, se = mean_and_spread(values) if values.size > 1 else (float(values.mean()), 0.0, 0.0)
    row = {"quantity": quantity, "reference": reference, "model": float(mean), "standard_error": float(se),
           "relative_error": None, "goal": goal, "reached": None, "unit": unit}
    if reference_se is not None:
        row["reference_standard_error"] = float(reference_se)
    if reference is not None:
        row["relative_error"] = float(mean / reference - 1.0)
    if isinstance(goal, (tuple, list)):
        row["reached"] = bool(goal[0] <= mean <= goal[1])
    elif reference is not None and goal is not None:
        row["reached"] = bool(abs(row["relative_error"]) <= goal)
    if reading is not None:
        row["reading"] = reading
    return row


def disc_measures(stages) -> dict:
    """Per disc: peak and first crack (Pa), peak over first crack, the load drop after the
    peak, whether a crack crosses the centre (within a tenth of the diameter) and the
    spread of the cracks (rms distance from the loading axis over the half width), the
    first crack's distance from the centre over the half width and the peak over the first
    crack within half the half width of the centre (where a splitting crack starts; ``NaN``
    where none breaks there)."""
    out = {k: [] for k in ("peak", "first_crack", "ratio", "drop", "centre", "spread", "cracked", "first_r",
                           "central_ratio")}
    for test, record in zip(stages["disc"]["tests"], stages["disc"]["records"]):
        spl = float(test.stress_per_load)
        after = record.load[record.peak:]
        broken = np.zeros(record.crack.size, bool)
        broken[record.interface] = True  # every bond that broke during the run, past the peak too
        points = np.asarray(test.points)[broken]
        half = float(test.half_width)
        distance = np.hypot(*np.asarray(test.points)[record.interface].T) / half  # per event
        out["peak"].append(record.peak_load * spl)
        out["first_crack"].append(float(record.load[0]) * spl)
        out["ratio"].append(record.peak_load / float(record.load[0]))
        out["drop"].append(1.0 - float(after.min()) / record.peak_load if after.size > 1 else 0.0)
        out["centre"].append(bool(np.any(distance < 0.2)))
        out["spread"].append(float(np.sqrt(np.mean(points[:, 0] ** 2)) / half) if points.size else 0.0)
        out["cracked"].append(float(record.cracked.sum() / max(int(np.asarray(test.breakable).sum()), 1)))
        out["first_r"].append(float(distance[0]))
        central = np.flatnonzero(distance < 0.5)
        out["central_ratio"].append(record.peak_load / float(record.load[central[0]]) if central.size else np.nan)
    return {k: np.asarray(v) for k, v in out.items()}


def _failure_arrays(stages, tunnel) -> dict:
    """Ensemble arrays of the failure records (loads in N, nominal stresses in Pa)."""
    records = stages["failure"]["records"]
    width = tunnel.width * tunnel.thickness
    zone = {z: np.array([r["zone_load"][z] for r in records if z in r["zone_load"]]) for z in ZONES}
    return {"first": np.array([r["first_crack"]["load"] for r in records]),
            "peak": np.array([r["peak"]["load"] for r in records]), "zone": zone, "width": width,
            "order": [r["order"] for r in records]}


def summary_rows(stages, summary, material, tunnel) -> list[dict]:
    """``result.json``'s ``summary``: one row per lab target (``E``, ``nu``, ``UCS``, ``tensile
    strength``, with the test and the point it is read at), the Brazilian peak against the
    lab's BTS, the elastic gauges (last step) and the failure loads; SI (Pa, N for the
    model's slice, m)."""
    lab, u, t = summary["lab"], summary["uncertainty"], summary["thickness"]
    elastic, strengths = summary["elastic"], summary["strengths"]
    disc = disc_measures(stages)
    rows = [_row("E", lab["E"], elastic[:, 0] / t, u["E"], "periodic cells, secant stiffness", "Pa"),
            _row("nu", lab["nu"], elastic[:, 1], u["nu"], "periodic cells", ""),
            _row("UCS", lab["UCS"], strengths["UCS"] / t, u["UCS"], "rectangle between glued platens, peak", "Pa"),
            _row("tensile strength", lab["DTS"], strengths["DTS"] / t, u["DTS"],
                 "direct tension of the rectangle, peak", "Pa"),
            _row("Brazilian peak", lab["BTS"], disc["peak"] / t, DISC_GOALS["BTS"],
                 "Brazilian disc on a narrow loading arc, 2P/(pi D) at the peak", "Pa"),
            _row("crack initiation / UCS", None, [r["ratio"] for r in stages["crack initiation"]["readings"]],
                 CRACK_INITIATION, f"UCS rectangle, lateral strain {DEPARTURE:.0%} above its elastic line, over the "
                 "record's peak", "")]
    for n, check in stages["size check"]["sizes"].items():
        rows += [_row(f"UCS, {n}-disk rectangles", lab["UCS"], check["UCS"] / t, u["UCS"],
                      f"the fitted bonds on {n}-disk rectangles between glued platens, peak (not fitted)", "Pa"),
                 _row(f"tensile strength, {n}-disk rectangles", lab["DTS"], check["DTS"] / t, u["DTS"],
                      f"the fitted bonds in direct tension of {n}-disk rectangles, peak (not fitted)", "Pa")]
    finest = stages["prediction"]["twins"][material.twins[-1]]["readings"][:, -1]
    for k, g in enumerate(GAUGES):
        rows.append(_row(g, float(summary["lab_gauges"][-1, k]), finest[:, k], PREDICTION_GOAL,
                         "elastic, last load step", "N" if g == "load" else "m"))
    f = _failure_arrays(stages, tunnel)
    ref = summary["failure_reference"]

    def reference(key):  # (mean, standard error) of the lab's failure record, or (None, None)
        if ref is None or key not in ref.results:
            return None, None
        return ref.results[key], ref.results[key] * ref.uncertainty[key]

    for quantity, key, values, reading in (
            ("first crack load", "first_crack", f["first"], "platen load at the first bond break"),
            ("peak load", "peak", f["peak"], "platen load at the peak"),
            ("sidewall crack load", "sidewall", f["zone"]["sidewall"], "platen load at a sidewall's first crack")):
        if values.size:
            value, se = reference(key)
            rows.append(_row(quantity, value, values, FAILURE_GOAL, reading, "N", se))
    rows.append(_row("peak load / (UCS x width)", None, f["peak"] / (lab["UCS"] * f["width"]), (0.0, 1.0),
                     "the block's peak below the intact strength", ""))
    side = f["zone"]["sidewall"]
    if side.size:
        sidewall = stress_factors(tunnel.width, tunnel.radius, lab["nu"])[1]
        rows.append(_row("sidewall onset: tangential stress / UCS", None,
                         sidewall * side / f["width"] / lab["UCS"], SPALLING,
                         "elastic tangential stress at the sidewall at its first crack", ""))
    return rows


def write_main_job_report(out: Path, stages: dict, summary: dict, material, tunnel, elastic_target) -> list[dict]:
    """``report.md`` and the figures of the main job (:mod:`calibration.jobs.main_job`);
    returns the summary rows."""
    rows = summary_rows(stages, summary, material, tunnel)
    (out / "report.md").write_text("\n".join(_markdown(stages, summary, material, tunnel, elastic_target, rows)))
    plt = pyplot()
    _gauges_figure(plt, out, stages, summary, tunnel)
    _strength_figure(plt, out, stages)
    _failure_figure(plt, out, stages, summary, tunnel)
    _crack_figure(plt, out, stages, summary, material)
    _history_figure(plt, out, stages)
    return rows


def _reference_sentence(ref) -> str:
    """What the failure loads are held against."""
    if ref is None:
        return ("The failure loads have no reference here: the lab file has no failure record of the scaled model. "
                "The closed-form checks below hold them against the lab's strengths.")
    return (f"The failure loads' reference is the lab file's {ref.name!r} record (+- its standard error): the "
            "FHEM's record of this block on random cells, its softening interfaces fitted to the lab's UCS and "
            "direct tensile strength and their fracture energy from the lab's toughness. The closed-form checks "
            "below hold the model's loads against the lab's strengths.")


def _value(row) -> str:
    unit, v = row["unit"], row["model"]
    scale, shown = {"Pa": (1e6, "MPa"), "N": (1e3, "kN"), "m": (1e-3, "mm")}.get(unit, (1.0, ""))
    ref = "-" if row["reference"] is None else f"{row['reference'] / scale:.4g}"
    if "reference_standard_error" in row:
        ref += f" +- {row['reference_standard_error'] / scale:.2g}"
    err = "-" if row["relative_error"] is None else f"{row['relative_error']:+.1%}"
    goal = row["goal"]
    goal = f"{goal[0]:g} to {goal[1]:g}" if isinstance(goal, (tuple, list)) else (
        "-" if goal is None or row["reference"] is None else f"within {goal:.0%}")
    reached = {None: "no reference", True: "yes", False: "no"}[row["reached"]]
    return (f"| {row['quantity']}{f' ({shown})' if shown else ''} | {row.get('reading', '')} | {ref} | "
            f"{v / scale:.4g} +- {row['standard_error'] / scale:.2g} | {err} | {goal} | {reached} |")


def _markdown(stages, summary, material, tunnel, elastic_target, rows) -> list[str]:
    """The lines of ``report.md``."""
    s_e, s_s = stages["elastic"]["result"], stages["strength"]["result"]
    K = len(material.seeds)
    lines = ["# Main job: one bonded-disk material of Lac du Bonnet granite, the scaled model predicted", "",
             f"Material: random disks of mean radius {material.mean_radius * 1e3:g} mm (uniform +-30 %), cut by disk "
             f"centres from periodic packings jammed at area fraction {material.fraction}; every pair within "
             f"{material.bond_reach:g} mean radii bonded (a broken bond across a gap wider than "
             f"{material.closing_gap:g} mean radii stays open), friction tan phi = {material.tan_phi} on the bonds' "
             "Mohr-Coulomb line and on closed cracks. Strengths of the hard brittle law read at each test's peak on "
             "the saw-tooth path (every break, the assembly re-solved after it). Ensembles of "
             f"{K} packings; values are ensemble means +- their standard error.", "",
             "## Targets and predictions", "",
             "| quantity | read at | reference | model | error | goal | reached |",
             "| --- | --- | ---: | ---: | ---: | --- | --- |"]
    lines += [_value(r) for r in rows]
    lines += ["", _reference_sentence(summary["failure_reference"]), "",
              "## Stages", "", "| stage | fitted | steps | evaluations | time (s) | outcome |",
              "| --- | --- | ---: | ---: | ---: | --- |"]
    for name, fitted in (("elastic", "k_n, k_t"), ("strength", "N+, c"), ("scaled_model", "k_n, k_t (cross-check)")):
        s = stages[name]
        lines.append(f"| {name} | {fitted} | {s['result'].steps} | {s['result'].evaluations} | {s['seconds']:.1f} | "
                     f"{s['result'].message} |")
    for name in ("size check", "crack initiation", "disc", "prediction", "failure"):
        lines.append(f"| {name} | - | - | - | {stages[name]['seconds']:.1f} | - |")
    lines += ["", "## Calibrated values", "", "| parameter | value | std (lab and ensemble) | relative |",
              "| --- | ---: | ---: | ---: |"]
    for result in (s_e, s_s):
        lines += [f"| {n} | {result.values[n]:.5g} | {result.std[n]:.3g} | {abs(result.std[n] / result.values[n]):.2%} |"
                  for n in result.names]
    lines += [f"| c / N+ | {s_s.values['cohesion'] / s_s.values['tensile']:.4g} | | |",
              f"| tan phi (fixed) | {material.tan_phi:g} | | |"]
    return (lines + _strength_section(stages, summary) + _size_check_section(stages, summary, material)
            + _disc_section(stages, summary)
            + _prediction_section(stages, summary) + _failure_section(stages, summary, tunnel)
            + _specimen_section(summary) + _cross_check_section(stages, summary, elastic_target))


def _strength_section(stages, summary) -> list[str]:
    strength, lab, t = stages["strength"], summary["lab"], summary["thickness"]
    info = strength["info"]["UCS"]
    ucs = summary["strengths"]["UCS"]
    first = np.asarray(info.load)[:, 0] * strength["stress_per_load"]["UCS"]
    lines = ["", "## Strengths at the fitted bonds", "", "| test | mean +- std (MPa) | CV | per packing (MPa) |",
             "| --- | ---: | ---: | --- |"]
    for name, values in summary["strengths"].items():
        mean, std, _ = mean_and_spread(values / t)
        lines.append(f"| {name} | {mean / 1e6:.4g} +- {std / 1e6:.2g} | {abs(std / mean):.1%} | "
                     f"{', '.join(f'{v / t / 1e6:.3g}' for v in values)} |")
    ratio = np.mean(ucs) / np.mean(summary["strengths"]["DTS"])
    initiation = stages["crack initiation"]["readings"]
    lines += ["", f"UCS / tensile strength: lab {lab['UCS'] / lab['DTS']:.1f}, model {ratio:.1f}. Crack initiation "
              f"in the UCS test, read as a lab reads it (where the lateral strain at mid-height leaves its elastic "
              f"line by {DEPARTURE:.0%}), over the record's peak: {_pm([r['ratio'] for r in initiation], 3)} "
              f"(granite: {CRACK_INITIATION[0]:g}-{CRACK_INITIATION[1]:g}, Martin & Chandler 1994; Nicksiar & Martin "
              f"2013); its first bond break over its peak: {_pm(first / ucs, 3)}. The scan that starts the fit (UCS / "
              "tensile strength against N+/c): "
              + ", ".join(f"{r:g}: {q:.1f}" for r, q in strength["ratio_scan"]) + ".",
              "Friction is fixed, not fitted: the envelope's friction angle needs biaxial tests at this law, "
              "which the main job does not run."]
    return lines


def _size_check_section(stages, summary, material) -> list[str]:
    """The fitted bonds' strengths on the fitted rectangles and on the larger ones."""
    t, lab, u = summary["thickness"], summary["lab"], summary["uncertainty"]
    fitted = stages["specimens"]["strength rectangle"]
    sizes = {material.specimen: {**summary["strengths"], "width_over_radius": material.width_over_radius(fitted)}}
    sizes.update(stages["size check"]["sizes"])
    lines = ["", "## The fitted bonds against the specimen size", "",
             f"The same bonds on larger rectangles of the same packing procedure ({len(material.seeds)} packings "
             "each; the fit sees the first row only). Mean +- standard error over the packings.", "",
             "| rectangle (disks) | width / mean radius | UCS (MPa) | UCS CV | tensile strength (MPa) | "
             "UCS / tensile strength |", "| ---: | ---: | ---: | ---: | ---: | ---: |"]
    for n, size in sizes.items():
        (ucs, ucs_std, ucs_se), (dts, _, dts_se) = (mean_and_spread(size[k] / t) for k in ("UCS", "DTS"))
        lines.append(f"| {n} | {size['width_over_radius']:.0f} | {ucs / 1e6:.4g} +- {ucs_se / 1e6:.2g} | "
                     f"{ucs_std / ucs:.0%} | {dts / 1e6:.3g} +- {dts_se / 1e6:.2g} | {ucs / dts:.1f} |")
    ucs = {n: mean_and_spread(size["UCS"] / t) for n, size in sizes.items()}
    upto = None  # the largest size up to which every mean UCS is within the lab's uncertainty
    for n in sorted(sizes):
        if abs(ucs[n][0] / lab["UCS"] - 1.0) > u["UCS"]:
            break
        upto = n
    if upto == max(sizes):
        verdict = "the fitted specimen stands for them."
    elif upto is None:
        verdict = "the UCS target does not hold at the fitted size."
    elif upto == material.specimen:
        verdict = "the fitted specimen does not stand for them, and the UCS target holds at the fitted size only."
    else:
        verdict = f"the UCS target holds up to {upto}-disk rectangles."
    mean, _, se = ucs[max(sizes)]
    return lines + ["", f"On the largest rectangles the UCS is {mean / lab['UCS'] - 1.0:+.0%} from the lab's "
                    f"(standard error {se / mean:.0%}; the lab's uncertainty {u['UCS']:.0%}): " + verdict]


def _disc_section(stages, summary) -> list[str]:
    d, t, lab = disc_measures(stages), summary["thickness"], summary["lab"]
    arc = np.degrees(2.0 * stages["disc"]["arc"])
    lines = ["", "## The Brazilian disc at the fitted bonds", "",
             f"The platens hold the rim disks within a loading arc of {arc:.0f} degrees (the ISRM's curved jaws meet "
             "the disc over about 10 degrees at failure); the disc runs until its load has fallen 30 % below its peak.",
             "", "| measure | mean +- std | goal | per packing |", "| --- | ---: | --- | --- |"]
    for name, values, goal, scale in (
            ("peak (MPa)", d["peak"] / t, f"lab BTS {lab['BTS'] / 1e6:.3g} within 15 %", 1e6),
            ("first crack (MPa)", d["first_crack"] / t, "-", 1e6),
            ("first crack's distance from the centre / R", d["first_r"], "-", 1.0),
            ("peak / first crack", d["ratio"], f"<= {DISC_GOALS['peak over first crack']}", 1.0),
            ("peak / first crack within R/2 of the centre", d["central_ratio"], "-", 1.0),
            ("load drop after the peak", d["drop"], f">= {DISC_GOALS['drop after the peak']:.0%}", 1.0),
            ("crack spread (rms |x| / half width)", d["spread"], "small: one diametral crack", 1.0),
            ("bonds broken at the peak", d["cracked"], "-", 1.0)):
        lines.append(f"| {name} | {_pm(values / scale, 3)} | {goal} | {', '.join(f'{v / scale:.3g}' for v in values)} |")
    lines += ["", f"A crack crosses the centre in {int(d['centre'].sum())}/{d['centre'].size} discs by the end of the "
              "run. Crack maps: `cracks.png` (disc 0 at its first crack and at its peak)."]
    return lines


def _prediction_section(stages, summary) -> list[str]:
    lab_g, twins = summary["lab_gauges"], stages["prediction"]["twins"]
    lines = ["", "## The scaled model, elastic (stage-1 springs; last load step)", "",
             "Error of the mean +- its standard error over the packings.", "",
             "| twin | disks | " + " | ".join(GAUGES) + " |", "| --- | ---: |" + " ---: |" * len(GAUGES),
             "| lab (FHEM) | | " + " | ".join(f"{v:.5g}" for v in lab_g[-1]) + " |"]
    for radius, twin in twins.items():
        last = twin["readings"][:, -1]
        cells = []
        for k in range(len(GAUGES)):
            mean, _, se = mean_and_spread(last[:, k])
            cells.append(f"{mean:.4g} ({mean / lab_g[-1, k] - 1.0:+.1%} +- {se / abs(lab_g[-1, k]):.1%})")
        lines.append(f"| r = {radius * 1e3:g} mm ({len(twin['disks'])} packings) | {_pm(twin['disks'])} | "
                     + " | ".join(cells) + " |")
    left_out = [f"r = {r * 1e3:g} mm, {note}" for r, t in twins.items() for note in t.get("left_out", [])]
    if left_out:
        lines += ["", "Twins left out (their cut leaves a mechanism, a named error): " + "; ".join(left_out) + "."]
    return lines


def _failure_section(stages, summary, tunnel) -> list[str]:
    records, lab = stages["failure"]["records"], summary["lab"]
    f = _failure_arrays(stages, tunnel)
    w = f["width"]
    radius = stages["failure"]["radius"]
    tensile, cohesion = stages["failure"]["bonds"]
    lines = ["", "## The scaled model through failure (fitted bonds)", "",
             f"Twins of mean disk radius {radius * 1e3:g} mm (the block {tunnel.width / radius:.0f} mean radii "
             f"wide), their bonds scaled to that radius: N+ = {tensile:.5g} N, c = {cohesion:.5g} N. "
             "Nominal stress: platen load over the block's width. Place: r / R and the angle from the horizontal.",
             "", "| twin | first crack (MPa) | place | zone | " + " | ".join(f"{z} first crack (MPa)" for z in ZONES)
             + " | peak (MPa) | order | bonds broken at the peak | events | unsettled (to the peak) |",
             "| --- | ---: | --- | --- |" + " ---: |" * len(ZONES) + " ---: | --- | ---: | ---: | ---: |"]
    for k, r in enumerate(records):
        fc = r["first_crack"]
        zones = " | ".join(f"{r['zone_load'][z] / w / 1e6:.1f}" if z in r["zone_load"] else "-" for z in ZONES)
        lines.append(f"| {k} | {fc['load'] / w / 1e6:.1f} | {fc['r_over_R']:.2f}, {fc['angle']:.0f} deg | "
                     f"{fc['zone']} | {zones} | {r['peak']['load'] / w / 1e6:.1f} | {' > '.join(r['order'])} | "
                     f"{r['cracked_fraction']:.1%} | {r['events']} | "
                     f"{r['unsettled']['events']} ({r['unsettled']['to_peak']}) |")
    observed = sum(o[: len(ZONES)] == list(ZONES) for o in f["order"])
    crown = sum(r["first_crack"]["zone"] == "roof/floor" for r in records)
    side = f["zone"]["sidewall"]
    crown_k, side_k = stress_factors(tunnel.width, tunnel.radius, lab["nu"])
    lines += ["", f"Mean first crack {_pm(f['first'] / w / 1e6, 3)} MPa, peak {_pm(f['peak'] / w / 1e6, 3)} MPa "
              f"nominal. The first crack is at the roof or floor in {crown}/{len(records)} twins; the observed order "
              f"(roof/floor, then sidewalls, then remote: Carter, Lajtai & Yuan 1992) in {observed}/{len(records)}. "
              "An unsettled event is one whose crack states (friction on closed cracks) admit no consistent "
              "state: the run goes on from the last state tried, so the record past the first of them "
              "depends on the state iteration's rule.",
              "", "Closed-form checks (the elastic stress concentrations of this block between glued platens, "
              "plane stress at the lab's nu, P2 finite elements; Kirsch's infinite plate: 1 and 3):", "",
              f"- crown: the tangential tension there is {crown_k:.3f} x the nominal stress, so a "
              f"material of tensile strength {lab['DTS'] / 1e6:.3g} MPa cracks there near "
              f"{lab['DTS'] / crown_k / 1e6:.3g} MPa nominal; the model's roof/floor first crack: "
              + (f"{_pm(f['zone']['roof/floor'] / w / 1e6, 3)} MPa" if f["zone"]["roof/floor"].size else "none")
              + f", its first crack anywhere {np.mean(f['first']) / w / 1e6:.3g} MPa;",
              f"- sidewalls: the tangential stress is {side_k:.3f} x the nominal stress; granite spalls at "
              f"{SPALLING[0]}-{SPALLING[1]} UCS (Martin 1997; Martin 2005; Hoek & Martin 2014), i.e. at "
              f"{SPALLING[0] * lab['UCS'] / side_k / 1e6:.3g}-{SPALLING[1] * lab['UCS'] / side_k / 1e6:.3g} "
              "MPa nominal; the model's sidewalls first crack at "
              + (f"{_pm(side / w / 1e6, 3)} MPa ({side.size}/{len(records)} twins)" if side.size else "no load (none)")
              + ";", f"- the block's peak over the intact UCS: {np.mean(f['peak']) / w / lab['UCS']:.2f}.", ""]
    jac = stages["failure"]["jacobian"]  # (twins, 2 loads, 3 parameters)
    mean_j = jac.mean(axis=0)
    se = np.array([mean_and_spread(f["first"])[2], mean_and_spread(f["peak"])[2]])
    fisher = (mean_j / se[:, None]).T @ (mean_j / se[:, None])
    eigen, vectors = np.linalg.eigh(fisher)
    lines += ["Gradients of the ensemble-mean loads (N per unit log N+, per unit log c, per unit tan phi; one "
              "adjoint solve per twin and load at its record's state):", "",
              "| load | d/d log N+ | d/d log c | d/d tan phi |", "| --- | ---: | ---: | ---: |"]
    for name, row in zip(("first crack", "peak"), mean_j):
        lines.append(f"| {name} | " + " | ".join(f"{v:.4g}" for v in row) + " |")
    lines += ["", "Fisher information of the two mean loads (weighted by their standard errors) in (log N+, log c, "
              "tan phi): eigenvalues " + ", ".join(f"{v:.3g}" for v in eigen) + "; the least determined direction "
              + "(" + ", ".join(f"{v:+.2f}" for v in vectors[:, 0]) + "). Two loads cannot fix three parameters: "
              "the record identifies at most two combinations of them."]
    return lines


def _specimen_section(summary) -> list[str]:
    lines = ["", "## Specimens (mean +- std over the packings)", "",
             "| specimen | disks | area fraction | interior fraction | coordination | interior coordination | "
             "origin |", "| --- | ---: | ---: | ---: | ---: | ---: | --- |"]
    for name, stats in summary["statistics"].items():
        origin = summary["origins"].get(name, [])
        shipped = f"{sum(o == 'shipped' for o in origin)}/{len(origin)} shipped"
        lines.append(f"| {name} | {_pm([s['disks'] for s in stats])} | {_pm([s['fraction'] for s in stats], 3)} | "
                     f"{_pm([s['interior_fraction'] for s in stats], 3)} | {_pm([s['coordination'] for s in stats], 3)} | "
                     f"{_pm([s['interior_coordination'] for s in stats], 3)} | {shipped} |")
    lines += ["", "Coordination counts the contacts of the cut (gaps up to the packing's contact tolerance); the "
              "bonds reach further."]
    return lines


def _cross_check_section(stages, summary, elastic_target) -> list[str]:
    E2, _ = elastic_target
    s_e, s_x = stages["elastic"]["result"], stages["scaled_model"]["result"]
    e1 = summary["elastic_of_cross_check"].mean(axis=0)
    nu = elastic_target[1]
    return ["", "## Cross-check: springs fitted to the gauges directly", "", s_x.table(), "",
            f"Gauge springs / E-nu springs: k_n {s_x.values['kn'] / s_e.values['kn']:.3f}, "
            f"k_t {s_x.values['kt'] / s_e.values['kt']:.3f}. They give the periodic cells (mean) "
            f"E t = {e1[0]:.4g} N/m ({e1[0] / E2 - 1.0:+.1%}) and nu = {e1[1]:.3f} ({e1[1] / nu - 1.0:+.1%}).", ""]


def _gauges_figure(plt, out, stages, summary, tunnel) -> None:
    """``gauges.png``: the lab record, the prediction per twin with its band, the cross-check."""
    lab_g, twins = summary["lab_gauges"], stages["prediction"]["twins"]
    fig, axes = plt.subplots(1, len(GAUGES), figsize=(4 * len(GAUGES), 3.5))
    step = tunnel.platen_path() * 1e3
    for k, (ax, g) in enumerate(zip(axes, GAUGES)):
        ax.plot(step, lab_g[:, k], "ko", label="lab (FHEM)")
        for c, (radius, twin) in enumerate(twins.items()):
            mean, std = twin["readings"][:, :, k].mean(axis=0), twin["readings"][:, :, k].std(axis=0, ddof=1)
            ax.plot(step, mean, f"C{c}-", label=f"predicted, r = {radius * 1e3:g} mm")
            ax.fill_between(step, mean - std, mean + std, color=f"C{c}", alpha=0.2)
        ax.plot(step, summary["cross_check_gauges"][:, k], "k:", label="gauge fit (cross-check)")
        ax.set_xlabel("platen displacement (mm)")
        ax.set_title(f"{g} ({'N' if g == 'load' else 'm'})")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "gauges.png", dpi=110)
    plt.close(fig)


def _mean_curve(ax, curves, colour, label, scale_x, scale_y):
    """Faint per-packing curves, the mean on a common travel grid with its std band, the
    mean first crack and peak marked."""
    grid, mean, std = mean_curve(curves)
    for x, y in curves:
        ax.plot(x * scale_x, y * scale_y, color=colour, lw=0.5, alpha=0.25)
    ax.plot(grid * scale_x, mean * scale_y, color=colour, lw=2, label=f"{label}: mean of {len(curves)}")
    ax.fill_between(grid * scale_x, (mean - std) * scale_y, (mean + std) * scale_y, color=colour, alpha=0.2)
    first = np.array([[x[1], y[1]] for x, y in curves])
    peak = np.array([[x[np.argmax(y)], y.max()] for x, y in curves])
    ax.plot(*(first.mean(axis=0) * [scale_x, scale_y]), "v", color=colour, mec="k", label="first crack (mean)")
    ax.plot(*(peak.mean(axis=0) * [scale_x, scale_y]), "*", color=colour, mec="k", ms=11, label="peak (mean)")
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)


def _strength_figure(plt, out, stages) -> None:
    """``strength.png``: each strength test's platen stress against its travel (from zero),
    the mean with its band, the first crack and the peak marked, per packing faint; the UCS
    records' stress against their lateral strain, crack initiation marked."""
    strength, disc = stages["strength"], stages["disc"]
    fig, axes = plt.subplots(1, 4, figsize=(17, 3.8))
    for ax, name, title in zip(axes, ("UCS", "DTS"), ("uniaxial compression", "direct tension")):
        info, spl = strength["info"][name], strength["stress_per_load"][name]
        curves = [platen_curve(m, load * s)
                  for m, load, s in zip(np.asarray(info.multiplier), np.asarray(info.load), spl)]
        _mean_curve(ax, curves, "C0" if name == "UCS" else "C1", title, 1e3, 1e-6)
        ax.set_title(f"{title} at the fitted bonds")
    curves = [platen_curve(r.multiplier, r.load * float(t.stress_per_load)) for t, r in zip(disc["tests"],
                                                                                            disc["records"])]
    _mean_curve(axes[2], curves, "C2", "Brazilian disc", 1e3, 1e-6)
    axes[2].set_title("Brazilian disc: 2P/(pi D)")
    for ax in axes[:3]:
        ax.set_xlabel("platen travel (mm)")
    for k, r in enumerate(stages["crack initiation"]["readings"]):  # from the first break (log scale)
        axes[3].plot(r["path"]["lateral"], r["path"]["stress"] / 1e6, color="C0", alpha=0.35, lw=0.8)
        axes[3].plot(r["path"]["lateral"][r["point"]], r["stress"] / 1e6, "o", color="C3", ms=4,
                     label=f"crack initiation ({DEPARTURE:.0%} off the elastic line)" if k == 0 else None)
    axes[3].set_xscale("log")
    axes[3].set_title("UCS: stress against lateral strain")
    axes[3].set_xlabel("lateral strain at mid-height")
    for ax in axes:
        ax.set_ylabel("stress (MPa)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "strength.png", dpi=110)
    plt.close(fig)


def _failure_figure(plt, out, stages, summary, tunnel) -> None:
    """``failure.png``: the scaled model's load and gauges against the platen travel through
    failure, per twin faint, the mean with its band, first crack and peak marked; the
    reference's mean load curve with its band, where the lab has one."""
    records = stages["failure"]["records"]
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.8))
    w = tunnel.width * tunnel.thickness
    curves = [platen_curve(r["path"]["travel"], np.asarray(r["path"]["load"]) / w) for r in records]
    _mean_curve(axes[0], curves, "C3", "SPFC twins", 1e3, 1e-6)
    ref = summary["failure_reference"]
    if ref is not None and "load" in ref.curve:
        x, mean = ref.curve["squeeze"] * 1e3, ref.curve["load"] / w * 1e-6
        band = ref.curve.get("load_sd", 0.0 * mean) / w * 1e-6
        axes[0].plot(x, mean, color="k", lw=2, label=f"reference ({ref.name}): mean")
        axes[0].fill_between(x, mean - band, mean + band, color="k", alpha=0.15)
        for key, style in (("first_crack", ":"), ("peak", "--")):
            if key in ref.results:
                axes[0].axhline(ref.results[key] / w * 1e-6, color="k", ls=style, lw=0.8,
                                label=f"reference {key.replace('_', ' ')} (mean)")
    axes[0].set_ylabel("nominal stress (MPa)")
    for k, (ax, g) in enumerate(zip(axes[1:], GAUGES[:3])):
        for r in records:
            gauges = np.asarray(r["path"]["gauges"])
            ax.plot(np.asarray(r["path"]["travel"]) * 1e3, gauges[:, k] * 1e3, color="C3", lw=0.6, alpha=0.4)
        ax.set_ylabel(f"{g} (mm)")
    for ax in axes:
        ax.set_xlabel("platen travel (mm)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "failure.png", dpi=110)
    plt.close(fig)


def _draw(ax, packing, points, mode, title, offset=(0.0, 0.0)):
    from matplotlib.collections import EllipseCollection

    x, r = np.asarray(packing.x), np.asarray(packing.r)
    ax.add_collection(EllipseCollection(2 * r, 2 * r, 0.0, units="x", offsets=x, offset_transform=ax.transData,
                                        facecolors="none", edgecolors="0.75", linewidths=0.3))
    points = np.asarray(points).reshape(-1, 2) + np.asarray(offset)
    mode = np.asarray(mode)
    for m, colour, name in ((0, "C3", "tension"), (1, "C0", "shear"), (-1, "k", "broken")):
        sel = points[mode == m] if mode.size else points[:0]
        if len(sel) or m >= 0:
            ax.plot(sel[:, 0], sel[:, 1], ".", color=colour, ms=4, label=f"{name} ({len(sel)})")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_title(title, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.legend(fontsize=6, loc="upper right")


def _crack_figure(plt, out, stages, summary, material) -> None:
    """``cracks.png``: broken bonds (red tension, blue shear, black where the mode is not
    recorded) on the disks: the UCS rectangle at its peak, disc 0 at its first crack and at its peak, twin 0 at its first
    crack and at its peak."""
    fig, axes = plt.subplots(1, 5, figsize=(20, 4.6))
    strength = stages["strength"]
    rect = strength["info"]["UCS"]
    crack = np.asarray(rect.crack)[0]
    rectangles = stages["specimens"]["strength rectangle"]
    packing = rectangles[0].packing
    axis_x = 0.5 * (packing.x[:, 0].min() + packing.x[:, 0].max())
    points = np.asarray(strength["points"]["UCS"][0])
    broken = crack != INTACT
    _draw(axes[0], packing, points[broken], np.full(int(broken.sum()), -1), "UCS rectangle 0 at its peak",
          (axis_x, 0.0))
    test, record = stages["disc"]["tests"][0], stages["disc"]["records"][0]
    disc_packing = stages["specimens"]["Brazilian disc"][0].packing
    d_axis = 0.5 * (disc_packing.x[:, 0].min() + disc_packing.x[:, 0].max())
    dpts = np.asarray(test.points)
    first = int(record.interface[0])
    _draw(axes[1], disc_packing, dpts[first], [int(record.mode[0])], "disc 0 at its first crack", (d_axis, 0.0))
    before = record.interface[: record.peak]
    _draw(axes[2], disc_packing, dpts[before], record.mode[: record.peak], "disc 0 at its peak", (d_axis, 0.0))
    twin = stages["failure"]["records"][0]
    tw_packing = stages["specimens"]["twin"][0].packing
    _draw(axes[3], tw_packing, twin["first_crack"]["point"], [twin["first_crack"]["mode"]], "twin 0 at its first crack")
    _draw(axes[4], tw_packing, twin["cracks"]["points"], twin["cracks"]["mode"], "twin 0 at its peak")
    fig.tight_layout()
    fig.savefig(out / "cracks.png", dpi=120)
    plt.close(fig)


def _history_figure(plt, out, stages) -> None:
    """``history.png``: the loss of every stage's fit against its steps."""
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for name, stage in stages.items():
        history = stage["result"].history if "result" in stage else []
        if history:
            ax.semilogy([h["step"] for h in history], [max(h["loss"], 1e-300) for h in history], "o-", label=name)
    ax.set_xlabel("Levenberg-Marquardt step")
    ax.set_ylabel("loss")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "history.png", dpi=110)
    plt.close(fig)
