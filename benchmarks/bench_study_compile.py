"""Benchmark: compilation of Monte Carlo studies, and XLA's constant-folding alarms.

Runs, each in a fresh process with stderr captured:

1. the manual's Python study (docs/guide/montecarlo.md) (the 2 139-disk Brazilian lattice disc, dense flexibility)
   with ``n = 16``: two ``run_study`` calls of the same shapes (another seed), then a
   third with other Weibull parameters;
2. the manual's study command ``python -m calibration study`` (tension strips 6-24 wide)
   with ``--n 32``, with the persistent compilation cache off, then twice with it on
   (cold, warm).

Reported per run: wall time, compile seconds and programs compiled per ``run_study``
call, and the count of ``slow_operation_alarm`` / ``Constant folding`` lines on stderr.
``--repo DIR`` runs the same against another checkout (the version before, for the
before/after table). Writes ``results/study_compile[_TAG].json``.
Run: ``python benchmarks/bench_study_compile.py [--repo DIR --tag before]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).parent

PYTHON_STUDY = """
import json, time
import jaxdem as jd
from jaxdem.stochastic.driver import run_study
from jaxdem.stochastic.fields import Weibull
from calibration.lab.strength import brazilian_specimen
from calibration.studies.strength_mc import strength_realisation

spec = brazilian_specimen(jd.geometry.lattice_disc(50), steps=64)
rows = []
for seed, m in ((0, 8.0), (1, 8.0), (0, 5.0)):
    realise, shared = strength_realisation(spec, kn=1.0, kt=0.25, tensile=Weibull(m, 1.0), cohesion=Weibull(m, 2.0),
                                           tan_phi=0.5)
    t0 = time.perf_counter()
    r = run_study(realise, n=16, seed=seed, chunk=8, shared=shared, progress=False)
    rows.append({"seed": seed, "modulus": m, "wall_s": time.perf_counter() - t0, "compile_s": r.compile_s,
                 "compiled": getattr(r, "compiled", None), "rate": r.rate})
print("ROWS" + json.dumps(rows))
"""


def alarms(text):
    return sum(("slow_operation_alarm" in line) or ("Constant folding" in line) for line in text.splitlines())


def run(command, cwd, env):
    t0 = time.perf_counter()
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(done.stderr[-3000:])
    return done, time.perf_counter() - t0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repo", type=Path, default=HERE.parent)
    parser.add_argument("--tag", default="")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    env = dict(os.environ, PYTHONPATH=str(args.repo))
    result = {"repo": str(args.repo)}
    done, wall = run([sys.executable, "-c", PYTHON_STUDY], args.repo, env)
    rows = json.loads(done.stdout.split("ROWS")[-1])
    result["python_study"] = {"wall_s": wall, "alarms": alarms(done.stderr), "calls": rows}
    print("python study:", json.dumps(result["python_study"], indent=1), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "xla"
        cli = []
        for label, extra, cache_env in (("no cache", ["--no-compile-cache"], {}),
                                        ("cache cold", [], {"JAXDEM_COMPILE_CACHE": str(cache)}),
                                        ("cache warm", [], {"JAXDEM_COMPILE_CACHE": str(cache)})):
            out = Path(tmp) / label.replace(" ", "_")
            supported = "--no-compile-cache" in subprocess.run([sys.executable, "-m", "calibration", "--help"], cwd=args.repo,
                                                              env=env, capture_output=True, text=True).stdout
            command = [sys.executable, "-m", "calibration"] + (extra if supported else []) + ["study", "--out", str(out),
                                                                                            "--n", "32"]
            done, wall = run(command, args.repo, dict(env, **cache_env))
            report = json.loads((out / "size_effect.json").read_text())
            cli.append({"run": label, "wall_s": wall, "alarms": alarms(done.stderr),
                        "compile_s_per_size": [r.get("compile_s") for r in report["sizes"]]})
            print(json.dumps(cli[-1]), flush=True)
            if not supported:
                break
        result["study_command"] = cli
    args.out.mkdir(parents=True, exist_ok=True)
    name = f"study_compile{'_' + args.tag if args.tag else ''}.json"
    (args.out / name).write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out / name}")


if __name__ == "__main__":
    main()
