"""ROS overhead of the node suite against rclpy, measured in one run (issue 6, README "Results"):

1. service round trip from one rclpy client: Rust Trigger server (`ros_bench server`, the suite's
   plumbing) vs an rclpy Trigger server, calls alternating, medians and p95 and their ratio;
2. a 1 kHz geometry_msgs/WrenchStamped stream (`ros_bench stream`, reliable, depth 100) for
   30 s into an rclpy subscriber with reliable QoS: messages lost and latency percentiles.

Run: target/ros-venv/bin/python tests/ros/bench_ros.py [--calls 400] [--seconds 30]
Writes results/ros-bench/data.csv and last_run.txt.
"""

import argparse
import os
import random
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
os.environ["ROS_DOMAIN_ID"] = str(random.randint(1, 200))
os.environ.setdefault("ROS_DISTRO", "jazzy")

import rclpy  # noqa: E402
from conftest import BIN_DIR, REPO, _die_with_parent, spin_for  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

PY_SERVER = """
import rclpy
from rclpy.node import Node
from std_srvs.srv import Trigger
rclpy.init()
n = Node("rclpy_bench_server")
def cb(req, resp):
    resp.success = True
    return resp
n.create_service(Trigger, "/bench/py_trigger", cb)
try:
    rclpy.spin(n)
except Exception:
    pass
"""


def pct(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, int(q * (len(v) - 1) + 0.5))]


def round_trips(node, client, n):
    out = []
    for _ in range(n):
        t = time.perf_counter()
        fut = client.call_async(Trigger.Request())
        while not fut.done():
            rclpy.spin_once(node, timeout_sec=0.001)
        out.append((time.perf_counter() - t) * 1e3)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=400)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    args = ap.parse_args()
    rclpy.init()
    node = Node("bench_client")
    spin_for(node, 1.5)
    procs = [
        subprocess.Popen([os.path.join(BIN_DIR, "ros_bench"), "server", "--ros-args", "-p", "use_sim_time:=false"],
                         preexec_fn=_die_with_parent, stderr=subprocess.DEVNULL),
        subprocess.Popen([sys.executable, "-c", PY_SERVER], preexec_fn=_die_with_parent),
    ]
    lines = []
    try:
        rust = node.create_client(Trigger, "/bench/trigger")
        py = node.create_client(Trigger, "/bench/py_trigger")
        assert rust.wait_for_service(timeout_sec=20) and py.wait_for_service(timeout_sec=20)
        spin_for(node, 4.0)  # past the discovery gap
        round_trips(node, rust, 20)
        round_trips(node, py, 20)
        r, p = [], []
        for _ in range(args.calls // 20):
            r += round_trips(node, rust, 10)
            p += round_trips(node, py, 10)
        ratio = pct(r, 0.5) / pct(p, 0.5)
        lines.append(f"service_rtt_rust_median_ms: {pct(r, 0.5):.4f}")
        lines.append(f"service_rtt_rust_p95_ms: {pct(r, 0.95):.4f}")
        lines.append(f"service_rtt_rclpy_median_ms: {pct(p, 0.5):.4f}")
        lines.append(f"service_rtt_rclpy_p95_ms: {pct(p, 0.95):.4f}")
        lines.append(f"service_rtt_ratio_rust_over_rclpy: {ratio:.4f}")
        lines.append(f"service_calls_each: {len(r)}")
        print("\n".join(lines), flush=True)

        got = {}
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)

        def on_msg(m):
            now = time.time()
            got[int(m.header.frame_id)] = now - (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)

        node.create_subscription(WrenchStamped, "/bench/wrench", on_msg, qos)
        spin_for(node, 0.5)
        delay = 5.0
        stream = subprocess.Popen(
            [os.path.join(BIN_DIR, "ros_bench"), "stream", str(args.rate), str(args.seconds), str(delay),
             "--ros-args", "-p", "use_sim_time:=false"],
            preexec_fn=_die_with_parent, stderr=subprocess.DEVNULL)
        procs.append(stream)
        end = time.time() + delay + args.seconds + 5.0
        while time.time() < end and stream.poll() is None:
            rclpy.spin_once(node, timeout_sec=0.01)
        spin_for(node, 1.0)
        sent = int(args.rate * args.seconds)
        lat = [v * 1e3 for v in got.values()]
        lines.append(f"stream_rate_hz: {args.rate:.0f}")
        lines.append(f"stream_seconds: {args.seconds:.0f}")
        lines.append(f"stream_sent: {sent}")
        lines.append(f"stream_received: {len(got)}")
        lines.append(f"stream_lost: {sent - len(got)}")
        for q in (0.5, 0.9, 0.99, 0.999):
            lines.append(f"stream_latency_p{q * 100:g}_ms: {pct(lat, q):.4f}")
        lines.append(f"stream_latency_max_ms: {max(lat):.4f}")
        print("\n".join(lines[-9:]), flush=True)
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait()
    out = os.path.join(REPO, "results", "ros-bench")
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "data.csv"), "w") as f:
        f.write("metric,value\n")
        for line in lines:
            k, v = line.split(": ")
            f.write(f"{k},{v}\n")
    with open(os.path.join(out, "last_run.txt"), "w") as f:
        f.write(f"# target/ros-venv/bin/python tests/ros/bench_ros.py --calls {args.calls} --seconds {args.seconds:g}\n")
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
