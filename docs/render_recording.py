"""Draw a `racecar record` recording from its Foxglove view channels alone, as Foxglove's 3D panel
would: the /map Grid, one /scan LaserScan placed through /tf (map -> base_link -> laser) at the
scan's log time, the /car box and the /path line. Each message is decoded with the protobuf
schema the file carries, so what is drawn is what the file holds.

    .venv/bin/python docs/render_recording.py run.mcap docs/images/recording_channels.png --at 6.0
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # a file, no display
import matplotlib.pyplot as plt  # noqa: E402 (after the backend)
import numpy as np  # noqa: E402
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory  # noqa: E402
from mcap.reader import make_reader  # noqa: E402

NS_PER_S = 1_000_000_000
FIGURE_IN = (8.0, 8.0)
DPI = 120
VIEW_RADIUS_M = 6.0  # how much of the map round the car is shown
SCAN_RGB, CAR_RGB, PATH_RGB = "#e0301e", "#2672f2", "#1a99f2"


def yaw_of(rotation) -> float:
    return 2 * math.atan2(rotation.z, rotation.w)


def apply(transform, xy: np.ndarray) -> np.ndarray:
    """Child-frame points (N, 2) in the parent frame of a planar FrameTransform or Pose."""
    translation = getattr(transform, "translation", None) or transform.position
    rotation = getattr(transform, "rotation", None) or transform.orientation
    c, s = math.cos(yaw_of(rotation)), math.sin(yaw_of(rotation))
    return xy @ np.array([[c, s], [-s, c]]) + (translation.x, translation.y)


def read(path: Path) -> dict[str, list[tuple[int, object]]]:
    """The protobuf channels' messages: topic -> [(log time, decoded)]."""
    classes: dict[int, type] = {}
    out: dict[str, list] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.message_encoding != "protobuf":
                continue
            if schema.id not in classes:
                pool = descriptor_pool.DescriptorPool()
                for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
                    pool.Add(file)
                classes[schema.id] = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
            out.setdefault(channel.topic, []).append((message.log_time, classes[schema.id].FromString(message.data)))
    return out


def latest(entries, log_time: int):
    """The last message logged at or before `log_time`."""
    before = [m for t, m in entries if t <= log_time]
    return before[-1] if before else entries[0][1]


def render(path: Path, out: Path, at_s: float) -> None:
    channels = read(path)
    first = channels["/scan"][0][0]
    scan_time, scan = min(channels["/scan"], key=lambda e: abs(e[0] - first - at_s * NS_PER_S))
    frames = {(t.parent_frame_id, t.child_frame_id): t for t in latest(channels["/tf"], scan_time).transforms}
    to_map = frames[("map", "base_link")]

    fig, ax = plt.subplots(figsize=FIGURE_IN, dpi=DPI)
    grid = channels["/map"][0][1]
    rows = len(grid.data) // grid.row_stride
    cells = np.frombuffer(grid.data, np.uint8).reshape(rows, grid.row_stride)
    rgba = cells[:, :grid.column_count * grid.cell_stride].reshape(rows, grid.column_count, grid.cell_stride)
    x0, y0 = grid.pose.position.x, grid.pose.position.y
    ax.imshow(rgba, origin="lower", extent=(x0, x0 + grid.column_count * grid.cell_size.x, y0,
                                             y0 + rows * grid.cell_size.y))

    ranges = np.array(scan.ranges)
    angles = np.linspace(scan.start_angle, scan.end_angle, len(ranges))
    valid = np.isfinite(ranges)
    in_laser = np.column_stack([ranges * np.cos(angles), ranges * np.sin(angles)])[valid]
    points = apply(to_map, apply(frames[("base_link", scan.frame_id)], in_laser))
    ax.scatter(points[:, 0], points[:, 1], s=4, color=SCAN_RGB, label="/scan (LaserScan through /tf)")

    car = latest(channels["/car"], scan_time).entities[0]
    cube = car.cubes[0]
    hx, hy = cube.size.x / 2, cube.size.y / 2
    box = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
    outline = apply(to_map, apply(cube.pose, box))
    ax.fill(outline[:, 0], outline[:, 1], color=CAR_RGB, alpha=0.8, label="/car (SceneUpdate)")
    path_update = latest(channels.get("/path", [(0, None)]), scan_time)
    if path_update is not None and path_update.entities:
        line = np.array([(p.x, p.y) for p in path_update.entities[0].lines[0].points])
        drawn = apply(to_map, line)
        ax.plot(drawn[:, 0], drawn[:, 1], color=PATH_RGB, linewidth=2, label="/path (SceneUpdate)")

    cx, cy = to_map.translation.x, to_map.translation.y
    ax.set_xlim(cx - VIEW_RADIUS_M, cx + VIEW_RADIUS_M)
    ax.set_ylim(cy - VIEW_RADIUS_M, cy + VIEW_RADIUS_M)
    ax.set_aspect("equal")
    ax.set_xlabel("map x (m)")
    ax.set_ylabel("map y (m)")
    ax.set_title(f"{path.name}: /map, /scan, /tf, /car, /path at {(scan_time - first) / NS_PER_S:.1f} s "
                 f"(text: {car.texts[0].text})", fontsize=9)
    ax.legend(loc="upper right", fontsize=8)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("recording", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--at", type=float, default=0.0, help="seconds after the first scan")
    args = parser.parse_args()
    render(args.recording, args.out, args.at)


if __name__ == "__main__":
    main()
