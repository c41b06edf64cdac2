"""`racecar bag convert IN.mcap OUT --profile ros2`: a recording (`racecar record`'s JSON MCAP) as a
rosbag2 bag that ROS 2 tools read (ros2 bag play/info, rosbags, mcap-ros2-support, Foxglove): the
directory OUT/ with metadata.yaml and OUT_0.mcap, as `ros2 bag record -s mcap -o OUT` writes it.
The scan, odometry, drive commands, clock and the sim's pose (/tf) become CDR messages on the
topics the ROS 2 bridge names (racecar/recording/ros2_profile.py); every other key has no ROS 2 message and
is skipped, counted in the summary. `racecar replay OUT` plays the bag back.

    racecar bag convert run.mcap run_ros2                  # the packaged ros2.yaml's topics (MIT racecar)
    racecar bag convert run.mcap run_ros2 --car f1tenth    # a car file's topics

A file that is not a recording (not MCAP, truncated, corrupted) exits 2 and leaves no bag behind;
a message that does not decode is left out and counted, naming its channel.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from racecar.recording import bags
from racecar.recording.ros2_bag import BagError, convert, profile_for, report
from racecar.recording.ros2_profile import PROFILE
from runtime.params import ParamError

BAD_INPUT = 2  # as racecar replay: a file it cannot read


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("bag", help="convert recordings (to rosbag2 bags that ROS 2 tools read)",
                            description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    which = parser.add_subparsers(dest="action", required=True)
    conv = which.add_parser("convert", help="a racecar record MCAP as a rosbag2 bag (directory of metadata.yaml "
                                            "and .mcap)", description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    conv.add_argument("source", type=Path, help="the .mcap file `racecar record` wrote")
    conv.add_argument("out", type=Path, help="the bag's directory, new (like ros2 bag record -o)")
    conv.add_argument("--profile", choices=(PROFILE,), default=PROFILE, help="what to write (default %(default)s)")
    conv.add_argument("--car", help="a car file or packaged car (runtime/params/cars): its topic names and "
                                    "wheelbase (default: the packaged ros2.yaml and car.yaml)")
    conv.set_defaults(func=cmd_convert)


def cmd_convert(args: argparse.Namespace) -> int:
    try:
        profile = profile_for(args.car)
    except ParamError as exc:
        print(f"racecar bag convert: {exc}", file=sys.stderr)
        return BAD_INPUT
    try:
        done = convert(args.source, args.out, profile)
    except bags.RecordingError as exc:
        print(f"racecar bag convert: {args.source}: {exc}", file=sys.stderr)
        return BAD_INPUT
    except BagError as exc:
        print(f"racecar bag convert: {exc}", file=sys.stderr)
        return BAD_INPUT
    summary, problems = report(done)
    print("\n".join(summary))
    for line in problems:
        print(f"racecar bag convert: {line}", file=sys.stderr)
    return 0
