"""`racecar sweep SPEC.yaml`: run a sweep spec's trials on Ray Tune (docs/experiments/sweeps.md).

    racecar sweep sweeps/pursuit_lookahead.yaml             # an embedded Ray on this machine's cores
    racecar sweep SPEC --address HEAD:6379                  # trials on an existing Ray cluster
    racecar sweep SPEC --resume DIR                         # finish an interrupted sweep (Tune's directory)

Prints a progress line per finished trial, then the trials' table, best first; writes DIR/trials.csv,
the best set as DIR/best/wall_follower.yaml (and safety.yaml), the plots (objective.png: the objective
against each parameter; surface.png for a two-parameter grid; error_vs_speed.png: the best set's and
today's defaults' error at each speed) and keeps Tune's experiment directory."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from racecar.sweep.spec import SweepError, load_spec

DEFAULT_OUT = Path("sweep-results")
INTERRUPTED = 130  # a shell's code for a command stopped by Ctrl-C


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("sweep", help="tune parameters over scenarios with Ray Tune: trials of the whole stack",
                            description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("spec", type=Path, help="a sweep spec (docs/experiments/sweeps.md; sweeps/)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="results directory (default %(default)s)")
    parser.add_argument("--address", help="an existing Ray cluster's address (default: an embedded Ray here)")
    parser.add_argument("--node-ip", help="with --address: this machine's address on the cluster's network "
                        "(default: Ray's guess, the default route's)")
    parser.add_argument("--concurrent", type=int, help="trials at a time (default: as many as the CPUs take)")
    parser.add_argument("--resume", type=Path, metavar="DIR", help="resume the interrupted sweep in Tune's DIR")
    parser.add_argument("--json", action="store_true", help="print the trials as one JSON object")
    parser.set_defaults(func=cmd_sweep)


def cmd_sweep(args: argparse.Namespace) -> int:
    try:
        loaded = load_spec(args.spec)
    except (SweepError, OSError) as exc:
        print(f"racecar: {exc}", file=sys.stderr)
        return 2
    if args.concurrent is not None and args.concurrent < 1:
        print("racecar: --concurrent: at least 1", file=sys.stderr)
        return 2
    try:
        from racecar.sweep import plots, results
        from racecar.sweep.tune_runner import run_sweep
    except ImportError as exc:
        print(f"racecar: sweeps need Ray Tune and Optuna: pip install -e '.[sweep]' ({exc})", file=sys.stderr)
        return 2
    outcome = run_sweep(loaded, args.out, args.address, args.concurrent, args.resume, args.node_ip)
    if outcome.unfinished:
        print(f"racecar: the sweep stopped with {outcome.unfinished} trial(s) unfinished and {len(outcome.rows)} "
              f"done; finish it with: racecar sweep {args.spec} --resume {outcome.experiment_dir} --out {args.out}",
              file=sys.stderr)
    if not outcome.rows:
        print(f"racecar: no trial finished ({outcome.errors} failed; logs in {outcome.experiment_dir})",
              file=sys.stderr)
        return INTERRUPTED if outcome.unfinished else 1
    args.out.mkdir(parents=True, exist_ok=True)
    results.write_csv(outcome.rows, args.out / "trials.csv")
    top = results.best(loaded, outcome.rows)
    written = results.write_best(loaded, top, args.out / "best")
    figures = plots.plot(loaded, outcome.rows, top, args.out)
    if args.json:
        print(json.dumps({"best": top, "trials": outcome.rows, "errors": outcome.errors,
                          "unfinished": outcome.unfinished, "experiment_dir": str(outcome.experiment_dir)}))
    else:
        print(results.table(loaded, outcome.rows))
        print(f"\nbest: trial {top['trial']}, " + ", ".join(f"{n} = {top[n]}" for n in loaded.spec.parameters)
              + f", objective {top['objective']:g}; written: {', '.join(str(p) for p in written)}; "
              f"{len(outcome.rows)} trials in {args.out / 'trials.csv'}, plots {', '.join(p.name for p in figures)}, "
              f"Tune's in {outcome.experiment_dir}")
    if outcome.unfinished:
        return INTERRUPTED
    return 0 if outcome.errors == 0 else 1
