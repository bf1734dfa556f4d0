"""Recorder write throughput (issue 7, README "Results"): N geometry_msgs/WrenchStamped written
into an MCAP bag by the recorder's write path (`ros_bench bag N DIR`: CDR serialization +
nodes::bag::BagWriter, zstd chunks) and by the Python `mcap` writer (`mcap_ros2.writer`, zstd
chunks) writing the same messages, in one run.

Run: target/ros-venv/bin/python tests/ros/bench_bag.py [--messages 200000]
Writes results/bag-bench/data.csv and last_run.txt.
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
from conftest import BIN_DIR, REPO  # noqa: E402
from mcap.writer import CompressionType  # noqa: E402
from mcap_ros2.writer import Writer  # noqa: E402

WRENCH_STAMPED = open(os.path.join(REPO, "msgs", "definitions", "geometry_msgs", "msg", "WrenchStamped.msg")).read()


def full_definition():
    # The ros2msg schema: the type's text, then each dependency after 80 '=' (same as msgs).
    deps = [("std_msgs/Header", "std_msgs/msg/Header.msg"), ("builtin_interfaces/Time", "builtin_interfaces/msg/Time.msg"),
            ("geometry_msgs/Wrench", "geometry_msgs/msg/Wrench.msg"), ("geometry_msgs/Vector3", "geometry_msgs/msg/Vector3.msg")]
    text = WRENCH_STAMPED
    for name, path in deps:
        body = open(os.path.join(REPO, "msgs", "definitions", path)).read()
        text += "\n" + "=" * 80 + f"\nMSG: {name}\n" + body
    return text


def python_writer(n, path):
    t = time.perf_counter()
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        schema = w.register_msgdef("geometry_msgs/msg/WrenchStamped", full_definition())
        for k in range(n):
            t_ns = k * 1_000_000
            msg = {"header": {"stamp": {"sec": t_ns // 1_000_000_000, "nanosec": t_ns % 1_000_000_000}, "frame_id": "gripper"},
                   "wrench": {"force": {"x": 0.0, "y": 0.0, "z": -k * 1e-4}, "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}
            w.write_message("/gripper/load_cell/wrench", schema, msg, log_time=t_ns, publish_time=t_ns)
        w.finish()
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--messages", type=int, default=200000)
    n = ap.parse_args().messages
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run([os.path.join(BIN_DIR, "ros_bench"), "bag", str(n), os.path.join(tmp, "rust")],
                             capture_output=True, text=True, check=True).stdout
        rust_s = float(re.search(r"^seconds: (\S+)", out, re.M).group(1))
        py_s = python_writer(n, os.path.join(tmp, "py.mcap"))
    lines = [
        f"messages: {n}",
        f"rust_recorder_seconds: {rust_s:.4f}",
        f"rust_recorder_messages_per_second: {n / rust_s:.0f}",
        f"python_mcap_seconds: {py_s:.4f}",
        f"python_mcap_messages_per_second: {n / py_s:.0f}",
        f"ratio_rust_over_python: {py_s / rust_s:.1f}",
    ]
    print("\n".join(lines))
    d = os.path.join(REPO, "results", "bag-bench")
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "data.csv"), "w") as f:
        f.write("metric,value\n" + "".join(f"{k},{v}\n" for k, v in (line.split(": ") for line in lines)))
    with open(os.path.join(d, "last_run.txt"), "w") as f:
        f.write(f"# target/ros-venv/bin/python tests/ros/bench_bag.py --messages {n}\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
