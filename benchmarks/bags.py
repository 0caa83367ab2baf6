"""Write and read back a 40 s episode as a bag: 400 ticks of scan, odom, camera and cmd_vel.

Times `data.bags.BagWriter` (what `vsn run --bag` uses) and `data.bags.read_streams` (what
`vsn replay-bag` and `vsn bc train` read with) for each storage: MCAP (the default), sqlite3
rosbag2 and a ROS 1 bag. The scan has 360 beams, the camera frame is 320x240 rgb8 (the
simulator's). Prints one JSON object: wall seconds, the process's CPU seconds (less
sensitive to a busy machine: the build machine's two cores are shared), the bag's size, and
the load average. The first bag of a process also pays for building the ROS 2 type store
(data/msgdefs.py), as `vsn run --bag` does.

    .venv/bin/python benchmarks/bags.py [--ticks 400]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from vlm_social_nav.data.bags import BagWriter, read_streams
from vlm_social_nav.machine import cpu_model
from vlm_social_nav.types import Command, LaserScan, RobotState


def size_of(path: Path) -> int:
    return path.stat().st_size if path.is_file() else sum(f.stat().st_size for f in path.iterdir())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=400, help="ticks at 10 Hz (400: 40 s)")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    scan = LaserScan(ranges=rng.uniform(0.2, 8.0, 360), angle_min=-math.pi,
                     angle_increment=2 * math.pi / 360, range_max=10.0)  # fmt: skip
    image = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for version, storage, name in (("ros2", "mcap", "mcap"), ("ros2", "sqlite3", "db3"),
                                       ("ros1", "sqlite3", "ros1.bag")):  # fmt: skip
            path = Path(tmp) / name
            start, cpu_start = time.perf_counter(), time.process_time()
            with BagWriter(path, version=version, storage=storage) as w:
                for k in range(args.ticks):
                    t = 0.1 * k
                    w.write_scan(t, scan)
                    w.write_odom(t, RobotState(0.03 * k, 0.0, 0.0, v=0.3))
                    w.write_image(t, image)
                    w.write_cmd(t, Command(0.3, 0.0))
            written, cpu_written = time.perf_counter(), time.process_time()
            streams = read_streams(path)
            done, cpu_done = time.perf_counter(), time.process_time()
            assert len(streams.get("image")[1]) == args.ticks
            key = name if version == "ros2" else "ros1"
            results[key] = {"write_s": written - start, "read_s": done - written,
                            "total_s": done - start, "cpu_write_s": cpu_written - cpu_start,
                            "cpu_read_s": cpu_done - cpu_written,
                            "cpu_total_s": cpu_done - cpu_start,
                            "mb": size_of(path) / 1e6}  # fmt: skip
    print(json.dumps({"benchmark": "bags", "machine": cpu_model(), "ticks": args.ticks,
                      "load_average_1min": os.getloadavg()[0], "results": results},
                     indent=1))  # fmt: skip


if __name__ == "__main__":
    main()
