"""The numbers the README gives for this bag beside the holding force: the largest immersion
force, the lift under the vacuum at the start of the pull, the largest pulling force of the
raw load cell, and the wall time of each phase.

    target/ros-venv/bin/python results/grip-through-nodes-cup-fast/bag_numbers.py BAG_DIR

(the venv of tests/run_all.sh has mcap and mcap-ros2-support)."""

import glob
import os
import re
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

wrench, phases, pull_at = [], [], None
for f in sorted(glob.glob(os.path.join(sys.argv[1], "*.mcap"))):
    with open(f, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _s, ch, m, d in reader.iter_decoded_messages(
                topics=["/gripper/load_cell/wrench", "/gripper/grip/phase", "/rosout"]):
            if ch.topic == "/gripper/load_cell/wrench":
                wrench.append((d.header.stamp.sec + d.header.stamp.nanosec * 1e-9, d.wrench.force.z))
            elif ch.topic == "/gripper/grip/phase":
                phases.append((m.log_time * 1e-9, d.data))
            elif (hit := re.match(r"phase pull at t = (\S+) s", d.msg)):
                pull_at = float(hit.group(1))
print("phase durations, s of wall time:",
      {p: round(phases[i + 1][0] - t, 1) for i, (t, p) in enumerate(phases[:-1])})
print(f"largest immersion force: {max(z for _, z in wrench):.2f} N")
at_pull = min(wrench, key=lambda s: abs(s[0] - pull_at))
print(f"lift under the vacuum at the pull (t = {at_pull[0]:.4f} s): {-at_pull[1]:.2f} N")
print(f"largest pulling force, raw load cell: {-min(z for _, z in wrench):.2f} N")
