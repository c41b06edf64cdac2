"""`racecar grade` and `racecar new follower` (docs/experiments/grading.md, docs/tutorial.md).

    racecar grade                                   # the stack's own follower (pursuit) through the suite
    racecar grade --controller seed                 # the seed report's PD instead
    racecar grade --follower-cmd "python follower.py"   # yours, started by the grader for every case
    racecar grade --follower external               # yours, started by you: RACECAR_CONNECT=tcp/127.0.0.1:7447
    racecar grade --cases cone_2mps straight_left_2mps  # some of the cases; --list names them
    racecar grade --out DIR                         # also DIR/grade.md and DIR/grade.json
    racecar new follower DIR                        # a follower of your own to start from, with its test

Prints a table, a row per case (its score, the MIT loss, collisions, stuck time, ...), and the score of
each part and overall. Exit code 0 graded, 1 a case could not be run (the line says why: no follower,
the follower exited, ...), 2 bad input (a suite file, an option), 130 interrupted."""
from __future__ import annotations

import argparse
import json
import shlex
import shutil
import sys
import tempfile
import time
from pathlib import Path

from racecar.evaluation import runner
from racecar.evaluation.scenario import ScenarioError
from racecar.grading.run import (
    BUILTIN,
    COMMAND,
    EXTERNAL,
    FOLLOWER_WAIT_S,
    ZENOH_PORT,
    FollowerSpec,
    GradeFailed,
    Grader,
)
from racecar.grading.scoring import ALPHA_PER_M, CaseResult, summary
from racecar.grading.suite import WALL, SuiteError, load_suite
from racecar.stack.compile_kernels import ensure_compiled
from racecar.tables import cell, markdown_table
from runtime.params import ParamError, SafetyParams, WallFollowerParams, load
from services.wall_follower.followers import FOLLOWERS

INTERRUPTED = 130  # a shell's code for a command stopped by Ctrl-C
HERE = Path(__file__).resolve().parent
TEMPLATES = {  # `racecar new follower --language`: the files copied, from this package
    "python": (HERE / "template", ("follower.py", "wire.py", "test_follower.py")),
    "javascript": (HERE / "examples" / "javascript", ("follower.js", "test_follower.js", "bridge.py")),
}
NEXT_STEPS = {
    "python": ("python -m pytest test_follower.py", 'racecar grade --follower-cmd "python follower.py"'),
    "javascript": ("node --test test_follower.js", 'racecar grade --follower-cmd "python bridge.py node follower.js"'),
}


def register(sub: argparse._SubParsersAction) -> None:
    grade = sub.add_parser("grade", help="grade a wall follower and the safety controller on a fixed suite of cases",
                           description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    grade.add_argument("--follower", choices=(BUILTIN, EXTERNAL), default=BUILTIN,
                       help="builtin (default): the stack's own follower; external: a process of yours on the "
                            "bus in its place, started by you")
    grade.add_argument("--follower-cmd", metavar="CMD",
                       help='a follower of yours, started by the grader for every case ("python follower.py"); '
                            "it finds the router in RACECAR_CONNECT")
    grade.add_argument("--controller", choices=FOLLOWERS.names(),
                       help="the stack's own follower: which registered controller (default: wall_follower.yaml's, "
                            "pursuit; seed: the seed report's PD)")
    grade.add_argument("--follower-params", type=Path, metavar="FILE",
                       help="the stack's own follower: a wall_follower.yaml over the packaged one")
    grade.add_argument("--safety-params", type=Path, metavar="FILE",
                       help="a safety.yaml over the packaged one (default: the predictive controller)")
    grade.add_argument("--suite", type=Path, help="a suite file instead of the packaged one (docs/experiments/"
                                                  "grading.md)")
    grade.add_argument("--cases", nargs="+", metavar="NAME", help="only these cases (default: all)")
    grade.add_argument("--list", action="store_true", help="print the suite's cases and exit")
    grade.add_argument("--port", type=int, help=f"the router's port on 127.0.0.1 (default: {ZENOH_PORT}, Zenoh's "
                                                "own, with --follower external, where yours looks; otherwise any "
                                                "free one; 0: any free port)")
    grade.add_argument("--wait", type=float, default=FOLLOWER_WAIT_S, metavar="S",
                       help="wall seconds to wait for the follower to appear (default %(default)g)")
    grade.add_argument("--json", action="store_true", help="print the results as one JSON object")
    grade.add_argument("--out", type=Path, metavar="DIR", help="also write DIR/grade.md (the table) and "
                                                               "DIR/grade.json (every figure, the runs' hashes)")
    grade.add_argument("--log-dir", type=Path, help="where each case's processes write their logs (default: a "
                                                    "temp dir)")
    grade.set_defaults(func=cmd_grade)
    new = sub.add_parser("new", help="start something of your own from a template")
    what = new.add_subparsers(dest="what", required=True)
    follower = what.add_parser("follower", help="a wall follower service written against the wire alone, with "
                                                "its test (docs/tutorial.md)")
    follower.add_argument("dir", type=Path, help="a new directory for it")
    follower.add_argument("--language", choices=tuple(TEMPLATES), default="python",
                          help="python (default): the follower on Zenoh's Python API; javascript: a Node.js "
                               "follower on stdin/stdout, bridged to the bus by a short Python program")
    follower.set_defaults(func=cmd_new_follower)


def follower_spec(args: argparse.Namespace) -> FollowerSpec:
    """The follower the flags ask for; ValueError for flags that do not go together."""
    if args.follower_cmd is not None:
        if args.follower == EXTERNAL:
            raise ValueError("--follower-cmd starts your follower itself: not with --follower external")
        command = tuple(shlex.split(args.follower_cmd))
        if not command:
            raise ValueError("--follower-cmd: an empty command")
        kind = COMMAND
    else:
        command, kind = (), args.follower
    if kind != BUILTIN and (args.controller or args.follower_params):
        raise ValueError("--controller and --follower-params set the stack's own follower: not with "
                         f"{'--follower-cmd' if kind == COMMAND else '--follower external'}")
    if args.wait <= 0:
        raise ValueError("--wait: more than 0 s")
    params = None
    if kind == BUILTIN:
        params = load(WallFollowerParams, args.follower_params, overrides={"controller": args.controller})
    return FollowerSpec(kind, params, command, args.wait)


def cmd_grade(args: argparse.Namespace) -> int:
    try:
        suite = load_suite(args.suite)
        cases = suite.select(args.cases)
        follower = follower_spec(args)
        safety = load(SafetyParams, args.safety_params) if args.safety_params else None
    except (SuiteError, ParamError, ValueError) as exc:
        print(f"racecar: {exc}", file=sys.stderr)
        return 2
    if args.list:
        for case in suite.cases:
            print(f"{case.name:<26} {case.part:<7} {case.about}")
        return 0
    runner.interrupted.install()  # Ctrl-C ends the wait; every process started is still stopped
    ensure_compiled("racecar")
    log_dir = args.log_dir or Path(tempfile.mkdtemp(prefix="racecar-grade-"))
    port = args.port if args.port is not None else (ZENOH_PORT if follower.kind == EXTERNAL else None)
    results: list[CaseResult] = []
    try:
        with Grader(suite, follower, log_dir, port, safety) as grader:
            if follower.kind == EXTERNAL:
                print(f"racecar grade: the router listens on {grader.endpoint}; start your follower with "
                      f"RACECAR_CONNECT={grader.endpoint} (waiting up to {follower.wait_s:g} s)",
                      file=sys.stderr, flush=True)
                grader.wait_for_follower()
            for i, case in enumerate(cases, 1):
                started = time.monotonic()
                results.append(grader.run(case))
                print(f"grade: {i}/{len(cases)} {case.name}: {results[-1].score:g} "
                      f"({time.monotonic() - started:.0f} s)", file=sys.stderr, flush=True)
    except ScenarioError as exc:  # a case the sim would refuse (a start in a wall), found before it started
        print(f"racecar: {exc}", file=sys.stderr)
        return 2
    except GradeFailed as exc:
        print(f"racecar: {exc}", file=sys.stderr)
        return INTERRUPTED if runner.interrupted.requested else 1
    scores = summary(results)
    graded = {"suite": suite.suite.name, "follower": follower.describe(), "cases": [r.as_dict() for r in results],
              "scores": scores}
    table = report(results, scores, follower.describe())
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "grade.md").write_text(table + "\n")
        (args.out / "grade.json").write_text(json.dumps(graded, indent=1) + "\n")
    print(json.dumps(graded) if args.json else table)
    return 0


def report(results: list[CaseResult], scores: dict[str, float], who: str) -> str:
    """The table of a grade, a row per case, and the scores of each part and overall."""
    head = ("case", "v (m/s)", "d* (m)", "mean \\|d - d*\\| (m)", "MIT loss (m)", "collided", "stuck (s)",
            "end reached", "stopped gap (m)", "safety stops", "score")
    rows = []
    for r in results:
        wall = r.part == WALL  # a safety case's loss is the cone's, not the follower's: not shown
        rows.append([r.case, f"{r.speed:g}", f"{r.desired_distance:g}", cell(r.mean_abs_error_m if wall else None, 4),
                     cell(r.mit_loss_m if wall else None, 4), cell(r.collided), cell(r.stuck_s, 1),
                     cell(r.reached_end), cell(r.stopped_gap_m), str(r.safety_stops), f"{r.score:.1f}"])
    parts = ", ".join(f"{part} {value:.1f}" for part, value in scores.items() if part != "overall")
    return (f"follower: {who}\n\n{markdown_table(head, rows)}\n\n"
            f"score: {scores['overall']:.1f} of 100 ({parts}; a wall case 100 / (1 + {ALPHA_PER_M:g}/m x mean "
            "|d - d*|), 0 on a collision or short of the end; a safety case 100 for a stop 0.2-0.4 m short of "
            "the cone)")


def cmd_new_follower(args: argparse.Namespace) -> int:
    source, files = TEMPLATES[args.language]
    target: Path = args.dir
    if target.exists() and (not target.is_dir() or any(target.iterdir())):
        print(f"racecar: {target} exists and is not an empty directory: name a new one", file=sys.stderr)
        return 2
    target.mkdir(parents=True, exist_ok=True)
    if args.language != "python":  # the bridge speaks the wire through the Python template's wire.py
        shutil.copyfile(TEMPLATES["python"][0] / "wire.py", target / "wire.py")
    for name in files:
        shutil.copyfile(source / name, target / name)
    test, grade = NEXT_STEPS[args.language]
    copied = sorted(p.name for p in target.iterdir())
    print(f"created {target}: {', '.join(copied)}\nnext:\n  cd {shlex.quote(str(target))}\n  {test}\n  {grade}")
    return 0
