"""The scaled model's failure record from the FHEM: the reference a bonded-disk prediction
is held against.

The block of :class:`~calibration.lab.scaled_model.Tunnel` (glued platens, the bottom held,
the top moved down) on random convex cells around the opening
(:func:`jaxdem.geometry.voronoi.voronoi_mesh`, one mesh per ``seed``), Trefftz cells with
the rock's E and nu (plane stress), interfaces with a fracture energy run as an
energy-regularised saw-tooth (:func:`jaxdem.solve.sawtooth.fhem_saw_tooth`) until the load
at the end of a cascade has fallen 30 % below its peak. :func:`fhem_failure_record` reads
what a lab records of one run, in the shape of the SPFC's
:func:`~calibration.lab.scaled_model.failure_record`: the first event's load and place (an
interface reaching its strength), the load at which each zone's first interface cracks
through (:func:`~calibration.lab.scaled_model.zone`), the zones' order, the peak, the gauges
and the platen's path. Loads in N for the model's slice, lengths in m.
"""

from __future__ import annotations

import time

import numpy as np

from calibration.lab.fhem import ALPHA, InterfaceLaw
from calibration.lab.scaled_model import ZONES, Tunnel, zone
from jaxdem.contact.softening import SAW_TEETH
from jaxdem.geometry.voronoi import voronoi_mesh
from jaxdem.models.fhem import fhem_params, fhem_system
from jaxdem.solve.brittle_peak import GO_ON, StateRule
from jaxdem.solve.sawtooth import fhem_saw_tooth
from jaxdem.stochastic.statistics import mean_and_spread


def fhem_block(tunnel: Tunnel, cells_per_radius: int, seed: int):
    """``(mesh, system, top, probes)``: the block on random cells of size
    ``radius / cells_per_radius`` (``seed``), its top platen's edges and the three
    displacement gauges (crown and invert ``u_y``, convergence: right minus left sidewall
    ``u_x``) as probes on the opening's nearest nodes."""
    w = tunnel.width
    a = tunnel.radius / cells_per_radius
    outline = np.array([[0.0, 0.0], [w, 0.0], [w, w], [0.0, w]])
    mesh = voronoi_mesh(outline, a, seed=seed, holes=[(*tunnel.centre, tunnel.radius)],
                        face_names=("bottom", "right", "top", "left"))
    bottom, top = (mesh.external[mesh.face == f] for f in ("bottom", "top"))
    fixed = np.zeros((mesh.edge_cell.size, 2), bool)
    fixed[bottom] = fixed[top] = True
    system = fhem_system(mesh, "trefftz", plane="stress", fixed=fixed)
    xy = np.asarray(system.node_xy)
    hole = mesh.external[mesh.face == "hole0"]
    crown, invert, left, right = hole[np.argmin(np.linalg.norm(xy[hole, None] - tunnel.gauge_points()[None], axis=2),
                                                axis=0)]
    probes = np.zeros((3, system.n_nodes, 2))
    probes[0, crown, 1] = probes[1, invert, 1] = 1.0
    probes[2, right, 0], probes[2, left, 0] = 1.0, -1.0
    return mesh, system, top, probes


def fhem_failure_record(tunnel: Tunnel, cells_per_radius: int, seed: int, E: float, nu: float, law: InterfaceLaw,
                        teeth: int = SAW_TEETH, rule: StateRule = GO_ON) -> tuple[dict, tuple]:
    """``(record, (mesh, saw_tooth_record))`` of one mesh through failure (module docstring).
    ``record``: ``first_crack`` (load, point, ``r_over_R``, angle in degrees from the
    horizontal, zone, mode 0 tensile / 1 shear), ``zone_load`` (each zone's first interface
    cracked through) and ``order``, ``peak`` (load, platen travel, gauges), ``path`` (travel,
    load and gauges at every event the platen moved to reach), ``cracks`` (the points of the
    interfaces cracked through at the peak), event counts and the run time."""
    t0 = time.perf_counter()
    mesh, system, top, probes = fhem_block(tunnel, cells_per_radius, seed)
    a = tunnel.radius / cells_per_radius
    prescribed = np.zeros((system.n_nodes, 2))
    prescribed[top, 1] = -tunnel.squeeze
    weights = np.zeros((system.n_nodes, 2))
    weights[top, 1] = -tunnel.thickness
    t1 = time.perf_counter()
    r = fhem_saw_tooth(system, fhem_params(system, E, nu, alpha=ALPHA), law.params(system.spring_dofs.shape[0], E, a),
                       prescribed, weights, probes=probes, teeth=teeth, rule=rule)
    t2 = time.perf_counter()
    mid = mesh.edge_mid[mesh.interfaces[:, 0]]
    zone_load, order = zones_cracked_through(mid, r, tunnel, teeth, r.peak + 1)
    first = mid[r.interface[0]]
    xy = first - tunnel.centre
    on = np.flatnonzero(r.on_path)
    rounded = lambda v: np.vectorize(lambda x: float(f"{x:.6g}"))(np.asarray(v)).tolist()  # noqa: E731
    record = {
        "cells_per_radius": cells_per_radius, "seed": seed, "cells": int(mesh.n_cells),
        "interfaces": int(system.spring_dofs.shape[0]),
        "first_crack": {"load": float(r.load[0]), "point": first.tolist(),
                        "r_over_R": float(np.hypot(*xy) / tunnel.radius),
                        "angle": float(np.degrees(np.arctan2(xy[1], xy[0]))), "zone": zone(first, tunnel),
                        "mode": int(r.mode[0])},
        "zone_load": zone_load, "order": order,
        "peak": {"load": r.peak_load, "travel": float(r.multiplier[r.peak] * tunnel.squeeze),
                 "gauges": r.gauges[r.peak].tolist()},
        "path": {"travel": rounded(r.multiplier[on] * tunnel.squeeze), "load": rounded(r.load[on]),
                 "gauges": rounded(r.gauges[on])},  # to 6 digits, far below the spread over meshes
        "cracks": {"points": rounded(mid[np.flatnonzero(r.cracked)])},
        "bracketed": bool(r.bracketed), "events": int(r.load.size),
        "unsettled": {"events": int(r.unsettled.sum()), "to_peak": int(r.unsettled[: r.peak + 1].sum())},
        "seconds": {"mesh": round(t1 - t0, 1), "run": round(t2 - t1, 1)},
    }
    return record, (mesh, r)


def zones_cracked_through(mid, r, tunnel: Tunnel, teeth: int, events: int | None = None) -> tuple[dict, list]:
    """``(zone_load, order)``: the load at which the first interface of each zone
    (:func:`~calibration.lab.scaled_model.zone` of its midpoint in ``mid``) cracks through
    (its last tooth) among the first ``events`` events of the saw-tooth record ``r`` (all:
    ``None``), and the zones in that order."""
    zone_load, order = {}, []
    for e in np.flatnonzero(r.tooth[:events] == teeth - 1):
        z = zone(mid[r.interface[e]], tunnel)
        if z not in zone_load:
            zone_load[z] = float(r.load[e])
            order.append(z)
    return zone_load, order


def spread(v) -> dict:
    """``mean``, ``sd``, ``se`` (standard error) and the ``values`` of a sample
    (:func:`~jaxdem.stochastic.statistics.mean_and_spread`)."""
    mean, sd, se = mean_and_spread(np.asarray(v, dtype=float))
    return {"mean": float(mean), "sd": float(sd), "se": float(se), "values": np.asarray(v, dtype=float).tolist()}


def failure_summary(records) -> list[dict]:
    """Per refinement of the ``records`` (:func:`fhem_failure_record`): the spread of the
    first-crack, peak and zone loads (:func:`spread`), the zones of the first cracks and how
    many meshes follow the observed order (:data:`~calibration.lab.scaled_model.ZONES`)."""
    out = []
    for cpr in sorted({r["cells_per_radius"] for r in records}):
        sel = [r for r in records if r["cells_per_radius"] == cpr]
        row = {"cells_per_radius": cpr, "meshes": len(sel),
               "first_crack": spread([r["first_crack"]["load"] for r in sel]),
               "peak": spread([r["peak"]["load"] for r in sel]),
               "first_crack_zone": {z: sum(r["first_crack"]["zone"] == z for r in sel) for z in ZONES},
               "observed_order": sum(r["order"] == list(ZONES) for r in sel),
               "seconds": float(np.mean([r["seconds"]["run"] for r in sel]))}
        for z in ZONES:
            loads = [r["zone_load"][z] for r in sel if z in r["zone_load"]]
            row[f"{z} cracked through"] = {"meshes": len(loads), **(spread(loads) if loads else {})}
        out.append(row)
    return out
