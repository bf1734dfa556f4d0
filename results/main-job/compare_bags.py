"""Compares two rosbag2 MCAP bags message by message: per topic, the message count and the
SHA-256 of every message's CDR bytes in order (/rosout left out), and for stage/joint_states
the stamps, positions and velocities apart from the effort.

    target/ros-venv/bin/python results/main-job/compare_bags.py BAG_DIR_A BAG_DIR_B
"""
import glob
import hashlib
import sys

from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages


def digests(bag):
    out = {}
    with open(glob.glob(bag + "/*.mcap")[0], "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            if channel.topic != "/rosout":
                h = out.setdefault(channel.topic, [hashlib.sha256(), 0])
                h[0].update(message.data)
                h[1] += 1
    return {topic: (h.hexdigest()[:16], n) for topic, (h, n) in out.items()}


def joint_states(bag):
    path = glob.glob(bag + "/*.mcap")[0]
    topic = [t for t in digests(bag) if t.endswith("stage/joint_states")]
    rows = []
    for m in read_ros2_messages(path, topics=topic):
        j = m.ros_msg
        rows.append(((j.header.stamp.sec, j.header.stamp.nanosec, tuple(j.position), tuple(j.velocity)), tuple(j.effort)))
    return rows


a, b = sys.argv[1], sys.argv[2]
da, db = digests(a), digests(b)
for topic in sorted(set(da) | set(db)):
    print(topic, da.get(topic), db.get(topic), "same" if da.get(topic) == db.get(topic) else "DIFFERENT")
ja, jb = joint_states(a), joint_states(b)
print(f"stage/joint_states: {len(ja)} and {len(jb)} messages; stamp/position/velocity differ in "
      f"{sum(x[0] != y[0] for x, y in zip(ja, jb))}, effort differs in {sum(x[1] != y[1] for x, y in zip(ja, jb))}")
