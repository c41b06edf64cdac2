"""Put a wall follower written in any language on the bus, through its stdin and stdout: one JSON line
per wall estimate to it, one JSON line back. It is language-neutral plumbing (eclipse-zenoh and the
standard library, with wire.py beside it); the follower's law is the program's.

    python bridge.py node follower.js        # RACECAR_CONNECT names the router (default tcp/127.0.0.1:7447)

Each line to the program: {"estimate": <the perception/wall message as received, WallEstimate>,
"params": {"side": ..., "velocity": ..., "desired_distance": ...}}; each line back:
{"speed": <m/s>, "steering_angle": <rad, left positive>}. What is not the program's is wire.py's: the
keys, the parameters on wall_follower/params, the liveliness token, the health report and the lockstep
account."""
from __future__ import annotations

import json
import subprocess
import sys

import wire

PARAMS = {"side": -1, "velocity": 1.0, "desired_distance": 1.0}  # the stack's wall_follower.yaml defaults
STOP_TIMEOUT_S = 5.0  # for the program to end once its stdin is closed


class ProgramExited(RuntimeError):
    pass


def main(command: list[str]) -> int:
    if not command:
        print("usage: python bridge.py PROGRAM [ARGS...]   (e.g. node follower.js)", file=sys.stderr)
        return 2
    try:
        # A session of its own: a Ctrl-C or SIGTERM for the bridge is the bridge's; it then ends the program.
        program = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1,
                                   start_new_session=True)
    except OSError as exc:
        print(f"bridge: cannot start {' '.join(command)}: {exc.strerror}", file=sys.stderr)
        return 1

    def law(estimate: dict, params: dict) -> tuple[float, float]:
        program.stdin.write(json.dumps({"estimate": estimate, "params": params}) + "\n")
        program.stdin.flush()
        line = program.stdout.readline()
        if not line:
            raise ProgramExited(f"{' '.join(command)} exited with code {program.wait()}")
        answer = json.loads(line)  # ValueError: a line that is not JSON, counted as an invalid estimate
        return answer["speed"], answer["steering_angle"]

    try:
        return wire.run(law, PARAMS, wire.check)
    except (ProgramExited, BrokenPipeError) as exc:
        print(f"bridge: {exc}", file=sys.stderr)
        return 1
    finally:
        try:
            program.stdin.close()
        except BrokenPipeError:
            pass
        try:
            program.wait(STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            program.kill()
            program.wait()


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
