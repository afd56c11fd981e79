"""The scaled tunnel model: the FHEM lab record (elastic: linear in the platen travel,
load proportional to E, reproduced by the shipped CSV) and its SPFC twin (homogeneous in
the springs, gradients against central differences)."""

import importlib.util
from pathlib import Path

import jax
import numpy as np
import pytest

from calibration.labdata import load_lab
from calibration.scaled_model import GAUGES, Tunnel, fhem_gauges, spfc_tunnel, tunnel_twin

LAB = Path(__file__).parents[1] / "calibration" / "examples" / "granite"


def test_fhem_record_is_linear_and_its_load_scales_with_E():
    tunnel = Tunnel(steps=2)
    one, two = fhem_gauges(tunnel, 1e9, 0.26, 4), fhem_gauges(tunnel, 2e9, 0.26, 4)
    np.testing.assert_allclose(one[1], 2.0 * one[0], rtol=1e-9)  # measured 1e-15
    np.testing.assert_allclose(two[:, :3], one[:, :3], rtol=1e-9)  # displacement control: gauges free of E
    np.testing.assert_allclose(two[:, 3], 2.0 * one[:, 3], rtol=1e-9)
    assert one[-1, 0] < 0 < one[-1, 2]  # the crown settles, the sidewalls spread


def test_shipped_gauge_record_is_the_fhem_answer():
    spec = importlib.util.spec_from_file_location("make_lab", LAB / "make_lab.py")
    make_lab = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_lab)
    lab = next(t for t in load_lab(LAB / "lab.toml") if t.type == "gauges")
    shipped = np.stack([lab.curve[g] for g in GAUGES], axis=1)
    again = fhem_gauges(make_lab.TUNNEL, 69e9, 0.26, cells_per_radius=16)
    np.testing.assert_allclose(shipped, again, rtol=1e-7)  # the CSV keeps 8 digits


@pytest.fixture(scope="module")
def spfc():
    tunnel = Tunnel(width=0.2, radius=0.03, steps=2)
    return spfc_tunnel(tunnel, tunnel_twin(tunnel, mean_radius=6e-3)[0])


def test_spfc_twin_is_homogeneous_in_the_springs(spfc):
    run, packing = spfc
    base, doubled = np.asarray(run(1e10, 3e9)), np.asarray(run(2e10, 6e9))
    np.testing.assert_allclose(doubled[:, :3], base[:, :3], rtol=1e-9, atol=1e-18)
    np.testing.assert_allclose(doubled[:, 3], 2.0 * base[:, 3], rtol=1e-9)
    np.testing.assert_allclose(base[1], 2.0 * base[0], rtol=1e-9)


def test_spfc_twin_gradients_match_central_differences(spfc):
    run, _ = spfc

    def crown(kn, kt):
        return run(kn, kt)[-1, 0]

    grad = jax.grad(crown, argnums=(0, 1))(1e10, 3e9)
    for k, (x, g) in enumerate(zip((1e10, 3e9), grad)):
        h = 1e-5 * x
        plus = [1e10, 3e9]
        minus = [1e10, 3e9]
        plus[k] += h
        minus[k] -= h
        fd = (float(crown(*plus)) - float(crown(*minus))) / (2 * h)
        assert float(g) == pytest.approx(fd, rel=1e-6)  # measured
