"""Record demonstrations of a program in a simulated soccer task as a ROS bag, with its import map.

    python demos/record_rosbag.py --env soccer-attacker --policy sketches/attacker_ref.asp \\
        -n 10 -o out/attacker_bag --storage sqlite3

writes the bag (``out/attacker_bag``: a ROS 2 bag directory; ``--storage ros1`` a
``.bag`` file, ``mcap`` a ROS 2 MCAP bag) and ``out/attacker_bag.toml``, the map
``ldips import rosbag`` reads it back with. The episodes are those `ldips demos`
records (the task's training problems, its seed unless ``--seed``); the bag
holds the topics a soccer robot's stack would publish (``ldips.data.bags``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ldips import api
from ldips.data.bags import LAYOUTS, STORAGES, map_text, write_bag
from ldips.lang.diagnostics import Diagnostics


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", required=True, choices=api.task_names())
    p.add_argument("--policy", required=True, help="the program to record")
    p.add_argument("-n", "--episodes", type=int, default=10)
    p.add_argument("-o", "--output", required=True, help="the bag to write (it must not exist)")
    p.add_argument("--storage", choices=STORAGES, default="sqlite3")
    p.add_argument("--layout", choices=LAYOUTS, default=None,
                   help="topics: soccer (odometry, as a robot publishes) or generic (one topic per input); "
                        "default: soccer for the soccer tasks")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--force", action="store_true", help="replace the bag (and its map) if they exist")
    args = p.parse_args(argv)
    out = Path(args.output)
    if out.exists():
        if not args.force:
            print(f"record_rosbag: {out} exists; give a new name or --force", file=sys.stderr)
            return 2
        import shutil

        shutil.rmtree(out) if out.is_dir() else out.unlink()
    out.parent.mkdir(parents=True, exist_ok=True)
    task = api.get_task(args.env)
    diags = Diagnostics()
    policy = api.program_for_task(api.read_source(args.policy), task, diags)
    if policy is None:
        for d in diags.items:
            print(f"{d.file}:{d.span}: {d.code}: {d.message}", file=sys.stderr)
        return 1
    layout = args.layout or ("soccer" if args.env.startswith("soccer") else "generic")
    rec = api.record_demos(task, policy, args.episodes, args.seed)
    header = api.task_header(task)
    traj = rec.trajectories
    same = np.diff(traj.episode) == 0
    steps = np.diff(traj.t)[same]
    rate = round(1.0 / float(steps[steps > 0].min()), 6)  # the task's decision rate
    first = traj.start[0] if len(traj.start) else 0
    write_bag(out, traj, header, rate_hz=rate, layout=layout, storage=args.storage)
    docs = {s.name: s.doc for s in task.inputs}
    map_path = out.with_name(out.name.removesuffix(".bag") + ".toml")
    map_path.write_text(map_text(header, rate_hz=rate, layout=layout, initial=header.actions[int(first)], docs=docs))
    print(f"wrote {out} ({args.storage}, {rec.episodes} episodes, {rec.rows} decisions) and {map_path}",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
