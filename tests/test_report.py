"""``jaxdem report``: the error-vs-run-time studies and the stability matrix (small sizes)."""

import json

import numpy as np
import pytest

from jaxdem.cli import main
from jaxdem.studies.cases import affine_block, bonded_chain
from jaxdem.studies.stability import Cell, evaluate


@pytest.mark.slow
def test_report_small_has_no_failed_cell_and_its_plots(tmp_path, capsys, monkeypatch):
    """Every cell of the small stability matrix is within its tolerance or a named error
    (zero silent NaN/inf, zero crashes), with the expected rejections; the error-vs-time
    tables (here at two sizes each, to save time) have the measured orders; ``jaxdem
    plot`` redraws the Pareto plots."""
    from jaxdem.studies import error_time

    monkeypatch.setitem(error_time.SIZES, "small", {
        "fhem_elements": dict(rows=(4, 8)), "spfc_solvers": dict(sizes=(10, 20)),
        "smoothing_widths": dict(widths=(0.0, 0.1), steps=(25,))})
    assert main(["report", "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    cells = [Cell(**c) for c in report["stability"]]
    assert len(cells) >= 40 and all(c.passed for c in cells), [c for c in cells if not c.passed]
    named = {(c.study, c.case, c.dtype) for c in cells if c.outcome == "named error"}
    for key in [("FHEM penalty alpha", "alpha = 1e+10", "float64"), ("FHEM penalty alpha", "alpha = 10000", "float32"),
                ("Poisson's ratio (VEM cells)", "nu = 0.5", "float64"), ("Poisson's ratio (BEM cells)", "nu = -1", "float64"),
                ("SPFC solvers", "direct (KLU), 20 x 20", "float32"),
                ("stiffness contrast", "k_t = 0 (free rotations)", "float64"),
                ("disconnected and bad bodies", "SPFC: two bodies, one held", "float64"),
                ("disconnected and bad bodies", "FHEM: held at one node", "float64")]:
        assert key in named, key
    value = {(c.study, c.case, c.dtype): c.value for c in cells}
    # measured: 5.8e-16 (float64) and 2.5e-7 (float32) at lengths x 1e-9, stiffnesses x 1e9
    assert value[("units scaled (SPFC)", "length x 1e-09, stiffness x 1e+09", "float64")] < 1e-14
    assert value[("all bonds broken", "isotropic compression (contacts closed)", "float64")] < 1e-12
    md = (tmp_path / "report.md").read_text()
    assert "0 failed (out of tolerance 0, silent NaN/inf 0, crash 0)" in md
    rows = report["error_time"]
    solvers = {(r["method"], r["label"]): r["error"] for r in rows["spfc_solvers"]["rows"]}
    assert solvers[("SPFC cholesky", "20x20")] < 1e-13 and solvers[("SPFC cg", "20x20")] < 1e-10  # 6e-15, 9e-12
    vem = [r["error"] for r in rows["fhem_elements"]["rows"] if r["method"] == "FHEM VEM"]
    assert vem[0] > vem[-1] and vem[-1] < 1e-3  # settlement converges: 1.5e-3 -> 6.9e-4
    chain = {r["method"]: r["error"] for r in rows["smoothing_widths"]["rows"]}
    assert chain["hard law (secant)"] == pytest.approx(0.04, abs=1e-9) and chain["smoothed w = 0.1"] > 0.3
    for name in rows:
        (tmp_path / f"pareto_{name}.png").unlink()
    assert main(["plot", str(tmp_path)]) == 0
    assert all((tmp_path / f"pareto_{name}.png").exists() for name in rows)
    capsys.readouterr()


def test_the_cases_are_exact():
    """The affine lattice block solves to round-off, and the hard-law chain breaks exactly
    at its weakest bond when an increment lands on it."""
    from jaxdem.solve import solve
    from jaxdem.solve.incremental import run_spfc

    system, params, error = affine_block(6)
    assert error(solve(system, params).displacement) < 1e-14
    strengths = np.array([1.3, 1.0, 1.7])
    system, law, path, exact = bonded_chain(strengths, 30)  # increment 20 of 30 loads the chain to exactly N+
    result = run_spfc(system, law, path, solver="secant")
    assert abs(result.peak_reaction(-1, 0) / exact - 1.0) < 1e-12


def test_a_silent_nan_or_a_crash_fails_its_cell():
    assert evaluate("s", "c", "float64", 1.0, lambda: np.nan).outcome == "silent NaN/inf"
    assert evaluate("s", "c", "float64", 1.0, lambda: 2.0).outcome == "out of tolerance"
    assert evaluate("s", "c", "float64", None, lambda: 0.0).outcome == "out of tolerance"
    assert not evaluate("s", "c", "float64", 1.0, lambda: 1 / 0).passed
