"""Regenerate ``tunnel_gauges.csv``: the gauge record of the scaled tunnel model
(``calibration.lab.scaled_model``) computed by the FHEM (hybrid-Trefftz cells, 16 per opening radius,
plane stress) from the granite's E and nu in ``lab.toml``. Run from the repository root:
``python calibration/examples/granite/make_lab.py``."""

import tomllib
from pathlib import Path

import numpy as np

from calibration.fitting.labdata import UNITS
from calibration.lab.scaled_model import GAUGES, Tunnel, fhem_gauges

HERE = Path(__file__).parent
TUNNEL = Tunnel(width=0.3, radius=0.05, squeeze=1e-4, steps=4, thickness=1.0)


def main():
    tests = tomllib.loads((HERE / "lab.toml").read_text())["test"]  # not load_lab: the curve is what we make
    elastic = next(t for t in tests if t["type"] == "elastic")
    E = elastic["results"]["E"] * UNITS[elastic["units"]["E"]]
    readings = fhem_gauges(TUNNEL, E, elastic["results"]["nu"], cells_per_radius=16)
    rows = ["squeeze," + ",".join(GAUGES)]
    scale = np.array([1e3, 1e3, 1e3, 1e-3])  # m -> mm, N -> kN
    for squeeze, values in zip(TUNNEL.platen_path(), readings):
        rows.append(f"{squeeze * 1e3:.6g}," + ",".join(f"{v:.8g}" for v in values * scale))
    (HERE / "tunnel_gauges.csv").write_text("\n".join(rows) + "\n")


if __name__ == "__main__":
    main()
