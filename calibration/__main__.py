"""``python -m calibration fit CONFIG.toml --out DIR [--resume]``: fit, then write the
report (``report.md``), the numbers (``result.json``) and the loss and parameter
histories (``history.png``) to ``DIR``; the checkpoint ``DIR/checkpoint.eqx`` lets a
killed run continue with ``--resume``.

``python -m calibration demo --out DIR [--lab LAB.toml] [--small]``: the main job
(:mod:`calibration.main_job`): SPFC springs and bonds of a granite from its lab data and
an FHEM scaled model; a killed run resumes each stage from its checkpoint in ``DIR``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv=None) -> int:
    """The command line (module docstring); returns the exit status."""
    parser = argparse.ArgumentParser(prog="python -m calibration", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("fit", help="fit the parameters of a configuration to its lab data")
    run.add_argument("config", type=Path)
    run.add_argument("--out", type=Path, default=Path("out/fit"))
    run.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.eqx")
    demo = sub.add_parser("demo", help="the main job: calibrate SPFC springs and bonds of a granite (minutes)")
    demo.add_argument("--out", type=Path, default=Path("out/granite"))
    demo.add_argument("--lab", type=Path, default=None, help="lab file (default: the shipped granite)")
    demo.add_argument("--small", action="store_true", help="smaller virtual tests (less accurate; as in the tests)")
    args = parser.parse_args(argv)
    if args.command == "demo":
        return _demo(args)

    from jaxdem.errors import JaxdemError

    from .config import load_config
    from .fit import fit
    from .report import write_report

    try:
        problem = load_config(args.config)
    except JaxdemError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    result = fit(problem.residuals, problem.parameters, method=problem.method, max_steps=problem.max_steps,
                 checkpoint=args.out / "checkpoint.eqx", resume=args.resume)
    write_report(result, problem, args.out)
    print(result.message)
    print(result.table())
    (args.out / "result.json").write_text(json.dumps(
        {"values": result.values, "std": result.std, "steps": result.steps, "evaluations": result.evaluations,
         "reached": result.reached, "message": result.message, "targets": problem.targets}, indent=2))
    return 0 if result.reached else 1


def _demo(args) -> int:
    from jaxdem.errors import JaxdemError

    from .main_job import LAB, SMALL, Material, run_main_job

    try:
        run_main_job(args.out, args.lab or LAB, SMALL if args.small else Material())
    except JaxdemError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print((args.out / "report.md").read_text())
    print(f"wrote {args.out}/report.md, result.json, gauges.png, strength.png, history.png")
    return 0  # done; report.md says which targets the material cannot reach


if __name__ == "__main__":
    sys.exit(main())
