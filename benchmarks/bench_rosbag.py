"""Benchmark: `ldips import rosbag` on a generated 1 GB-class bag: wall time, messages/s, peak memory.

The bag (rosbags' own writer; ROS 1 by default) holds one hour of a soccer robot's
recording at 60 decisions/s, laid out as a robot publishes it (ldips.data.bags,
layout soccer: two nav_msgs/Odometry per decision, the behaviour string, a goal and
an episode marker every 10 s), plus a 320x240 RGB camera at 1 Hz that the import
must skip: about 1.1 GB. The states are a synthetic random walk; only their
volume matters here. The import runs in a fresh process (the CLI, --quiet), so
its peak resident memory is its own (getrusage of the child).

Usage: python benchmarks/bench_rosbag.py [--hours H] [--storage ros1|sqlite3|mcap] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ldips import api  # noqa: E402
from ldips.data.bags import map_text, write_bag  # noqa: E402
from ldips.envs.base import Trajectories  # noqa: E402

RATE_HZ = 60
EPISODE_S = 10


def trajectories(hours: float, seed: int = 0) -> Trajectories:
    rng = np.random.default_rng(seed)
    n = int(hours * 3600 * RATE_HZ)
    per = EPISODE_S * RATE_HZ
    episode = np.arange(n) // per
    t = (np.arange(n) % per) / RATE_HZ
    walk = np.cumsum(rng.normal(scale=0.01, size=(n, 2, 4)), axis=0)
    heading = rng.normal(size=(n, 2))
    heading /= np.linalg.norm(heading, axis=1, keepdims=True)
    inputs = {"p_r": walk[:, :, 0], "v_r": walk[:, :, 1], "h_r": heading, "p_b": walk[:, :, 2], "v_b": walk[:, :, 3],
              "p_g": np.tile([4.5, 0.0], (n, 1))}
    nxt = (np.hypot(*(walk[:, :, 0] - walk[:, :, 2]).T) < 0.5).astype(np.int64) * 2
    start = np.concatenate([[0], nxt[:-1]])
    start[t == 0] = 0
    return Trajectories(episode, t, start, nxt, inputs)


def images(hours: float, storage: str):  # noqa: ANN201
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if storage == "ros1" else Stores.ROS2_HUMBLE)
    Image = store.types["sensor_msgs/msg/Image"]
    H, T = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    pixels = np.random.default_rng(1).integers(0, 255, size=240 * 320 * 3, dtype=np.uint8)
    gap = EPISODE_S * RATE_HZ * round(1e9 / RATE_HZ) + int(1e9)  # write_bag's episode spacing
    seconds = int(hours * 3600)
    for s in range(seconds):
        ts = (s // EPISODE_S) * gap + (s % EPISODE_S) * 1_000_000_000 + 1
        stamp = T(sec=ts // 1_000_000_000, nanosec=ts % 1_000_000_000)
        header = H(seq=s, stamp=stamp, frame_id="camera") if storage == "ros1" else H(stamp=stamp, frame_id="camera")
        yield ("/camera/image_raw", "sensor_msgs/msg/Image", ts,
               Image(header=header, height=240, width=320, encoding="rgb8", is_bigendian=0, step=960, data=pixels))


def size(path: Path) -> int:
    return path.stat().st_size if path.is_file() else sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--hours", type=float, default=1.0)
    p.add_argument("--storage", choices=("ros1", "sqlite3", "mcap"), default="ros1")
    p.add_argument("--keep", help="write the bag here and keep it")
    args = p.parse_args()
    tmp = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="ldips_bench_bag_"))
    tmp.mkdir(parents=True, exist_ok=True)
    bag = tmp / ("big.bag" if args.storage == "ros1" else f"big_{args.storage}")
    header = api.task_header(api.get_task("soccer-attacker"))
    traj = trajectories(args.hours)
    t0 = time.perf_counter()
    if not bag.exists():
        written = write_bag(bag, traj, header, rate_hz=RATE_HZ, storage=args.storage, extra=images(args.hours, args.storage))
        print(f"generated {bag}: {written:,} messages, {size(bag) / 1e9:.2f} GB in {time.perf_counter() - t0:.0f} s",
              flush=True)
    mp = tmp / "big.toml"
    mp.write_text(map_text(header, rate_hz=RATE_HZ, initial="Goto"))
    out_csv, out_asp = tmp / "big.csv", tmp / "big.asp"
    for f in (out_csv, out_asp):
        f.unlink(missing_ok=True)
    ldips = Path(sys.executable).with_name("ldips")
    cmd = [str(ldips), "import", "rosbag", str(bag), "--map", str(mp), "-o", str(out_csv), "--header", str(out_asp),
           "--quiet", "--format", "json"]
    t0 = time.perf_counter()
    run = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    peak_mb, cpu_s = usage.ru_maxrss / 1024, usage.ru_utime + usage.ru_stime
    if run.returncode != 0:
        sys.exit(f"import failed ({run.returncode}): {run.stdout[-2000:]} {run.stderr[-2000:]}")
    result = json.loads(run.stdout)
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        total = reader.message_count
    gb = size(bag) / 1e9
    print(f"ldips import rosbag {bag.name} ({args.storage}, {gb:.2f} GB, {total:,} messages): {wall:.1f} s wall, "
          f"{cpu_s:.1f} s CPU ({result['messages'] / cpu_s:,.0f} decoded messages per CPU second); "
          f"{result['messages']:,} messages decoded ({result['messages'] / wall:,.0f} messages/s), "
          f"{total / wall:,.0f} bag messages/s, {gb * 1000 / wall:.0f} MB/s; {result['rows']:,} decisions in "
          f"{result['episodes']:,} episodes; peak RSS {peak_mb:.0f} MB")


if __name__ == "__main__":
    main()
