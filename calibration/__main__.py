"""``python -m calibration fit CONFIG.toml --out DIR [--resume]``: fit, then write the
report (``report.md``), the numbers (``result.json``) and the loss and parameter
histories (``history.png``) to ``DIR``; the checkpoint ``DIR/checkpoint.eqx`` lets a
killed run continue with ``--resume``.

``python -m calibration demo --out DIR [--lab LAB.toml] [--small] [--twins MM ...]``: the main job
(:mod:`calibration.jobs.main_job`): one bonded-disk material of a granite from its lab tests
(E, nu, UCS and direct tensile strength at their peaks), then the scaled model predicted
with it, elastic and through failure (on twins of ``--twins`` mm mean disk radius, default 5);
a killed run resumes each fit from its checkpoint in ``DIR``.

``python -m calibration study --out DIR [--specimen tension|brazilian] [--sizes 6,10,16,24]
[--modulus M] [--n N] [--devices all] [--scheduler tcp://HOST:8786 | tls://HOST:8786
--tls-ca-file CA.pem --tls-cert CERT.pem --tls-key KEY.pem]``: the Monte Carlo
size-effect study (:mod:`calibration.studies.size_effect`), on a Dask cluster with
``--scheduler``; a killed study resumes from ``DIR/store``.

Every command keeps its compiled programs on disk (:mod:`jaxdem.io.compile_cache`) unless
``python -m calibration --no-compile-cache COMMAND ...`` is given.

``python -m calibration rve --out DIR [--small]``: the representative-size study
(:mod:`calibration.studies.rve`): E, nu, UCS and BTS of the main job's material against specimen
size, mean +- std over its packings; a killed run resumes from ``DIR/rve_store.json``."""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

from calibration.fitting.optimise import fit
from calibration.fitting.report import write_report
from calibration.jobs.config import load_config
from calibration.jobs.main_job import GRANITE, SMALL, run_main_job
from calibration.lab.material import LAB, Material
from calibration.studies.rve import CELL_SIZES, STRENGTH_SIZES, run_rve
from calibration.studies.size_effect import StudySetup, run_size_effect
from jaxdem.errors import JaxdemError
from jaxdem.io import compile_cache
from jaxdem.stochastic.dask_backend import connect, tls_files


def _radius_mm(text: str) -> float:
    """A twin's mean disk radius in mm: a positive finite number."""
    value = float(text)
    if not 0.0 < value < math.inf:
        raise argparse.ArgumentTypeError(f"a twin's mean disk radius is a positive finite number of mm, not {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The ``python -m calibration`` argument parser (also read by the manual's CLI page)."""
    parser = argparse.ArgumentParser(prog="python -m calibration", description=__doc__.split("\n")[0])
    parser.add_argument("--no-compile-cache", action="store_true",
                        help="do not keep compiled programs on disk (jaxdem.io.compile_cache)")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("fit", help="fit the parameters of a configuration to its lab data")
    run.add_argument("config", type=Path)
    run.add_argument("--out", type=Path, default=Path("out/fit"))
    run.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.eqx")
    demo = sub.add_parser("demo", help="the main job: one SPFC material of a granite, the scaled model to failure")
    demo.add_argument("--out", type=Path, default=Path("out/granite"))
    demo.add_argument("--lab", type=Path, default=None, help="lab file (default: the shipped granite)")
    demo.add_argument("--small", action="store_true", help="smaller virtual tests (less accurate; as in the tests)")
    demo.add_argument("--twins", type=_radius_mm, nargs="+", default=None, metavar="MM",
                      help="mean disk radii (mm) of the scaled model's twins, the first taken through failure "
                           "(default 5; 2.5 is the material's own grain scale, a failure stage of about 72 min)")
    study = sub.add_parser("study", help="Monte Carlo strength and size effect of brittle lattice specimens")
    study.add_argument("--out", type=Path, default=Path("out/study"))
    study.add_argument("--specimen", choices=("tension", "brazilian"), default="tension")
    study.add_argument("--sizes", default="6,10,16,24", help="comma-separated sizes (strip width or disc diameter, disks)")
    study.add_argument("--modulus", type=float, default=8.0, help="Weibull modulus m of the bond strengths")
    study.add_argument("--n", type=int, default=200, help="realisations per size")
    study.add_argument("--seed", type=int, default=0)
    study.add_argument("--chunk", type=int, default=16, help="realisations per vmap batch")
    study.add_argument("--steps", type=int, default=48, help="bond breaks per realisation")
    study.add_argument("--correlation", type=float, default=None, help="correlation length of the strength field")
    study.add_argument("--devices", choices=("one", "all"), default="one",
                       help="shard the realisations over all JAX devices")
    study.add_argument("--scheduler", default=None,
                       help="run the chunks on a Dask cluster: its scheduler's address (tcp://HOST:8786, "
                       "or tls://HOST:8786 with the three --tls-* files)")
    study.add_argument("--tls-ca-file", type=Path, default=None, help="TLS: the cluster's CA certificate (PEM)")
    study.add_argument("--tls-cert", type=Path, default=None, help="TLS: this client's certificate (PEM)")
    study.add_argument("--tls-key", type=Path, default=None, help="TLS: this client's private key (PEM)")
    rve = sub.add_parser("rve", help="E, nu, UCS and BTS against specimen size over packings (representative sizes)")
    rve.add_argument("--out", type=Path, default=Path("out/rve"))
    rve.add_argument("--small", action="store_true", help="two sizes per property, two packings (as in the tests)")
    return parser


def main(argv=None) -> int:
    """The command line (module docstring); returns the exit status."""
    args = build_parser().parse_args(argv)

    compile_cache.enable(args.no_compile_cache)
    if args.command == "rve":
        return _rve(args)
    if args.command == "demo":
        return _demo(args)
    if args.command == "study":
        return _study(args)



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


def demo_material(args) -> Material:
    """The main job's material of ``demo``'s arguments: :data:`~calibration.jobs.main_job.GRANITE`
    (``SMALL`` with ``--small``), its twins' radii those of ``--twins`` (mm)."""
    material = SMALL if args.small else GRANITE
    if args.twins is None:
        return material
    return replace(material, twins=tuple(r * 1e-3 for r in args.twins))


def _demo(args) -> int:

    try:
        run_main_job(args.out, args.lab or LAB, demo_material(args))
    except JaxdemError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print((args.out / "report.md").read_text())
    print(f"wrote {args.out}/report.md, result.json, gauges.png, strength.png, failure.png, cracks.png, history.png")
    return 0  # done; report.md says which targets the material cannot reach


def _rve(args) -> int:
    if args.small:
        run_rve(args.out, Material(seeds=(0, 1)), cell_sizes=(100, 300), strength_sizes=(60, 120))
    else:
        run_rve(args.out, Material(), CELL_SIZES, STRENGTH_SIZES)
    print((args.out / "rve.md").read_text())
    print(f"wrote {args.out}/rve.md, rve.json, rve.png")
    return 0


def _study(args) -> int:

    setup = StudySetup(specimen=args.specimen, sizes=tuple(int(v) for v in args.sizes.split(",")),
                       modulus=args.modulus, n=args.n, seed=args.seed, chunk=args.chunk, steps=args.steps,
                       correlation_length=args.correlation)
    try:
        client = None
        if args.scheduler:
            client = connect(args.scheduler, tls=tls_files(args.tls_ca_file, args.tls_cert, args.tls_key))
        run_size_effect(setup, args.out, devices="all" if args.devices == "all" else None, client=client)
    except JaxdemError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print((args.out / "size_effect.md").read_text())
    print(f"wrote {args.out}/size_effect.md, size_effect.json, histogram.png, weibull.png, size_effect.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
