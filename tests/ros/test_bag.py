"""rosbag2 MCAP recording and the bringup (issue 7): a recorded grip opens with `mcap` +
`mcap-ros2-support` and with `rosbags`, every message decodes, counts agree; SIGINT leaves a
complete bag; kill -9 leaves every complete chunk readable; bad recorder input is refused before
anything is written."""

import collections
import glob
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import yaml
from conftest import BIN_DIR, DOMAIN, ISOLATED_DOMAIN, REPO, _die_with_parent, spin_until
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String

# The phases as the recorder reads them (qos::recording_latched): transient local, so a late
# match still gets the current phase, and a history of 100, so two phases that arrive between
# two spins of this process are both kept (a depth-1 reader keeps the second only).
LATCHED = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


# The comparison subscriber keeps a backlog of up to 10 s of a 1 kHz stream: with a depth of 100
# it loses samples whenever this Python process stalls for 0.1 s (a CI run on a loaded 2-core
# host lost 200 consecutive wrenches that the recorder had).
DEEP = QoSProfile(depth=10_000, durability=DurabilityPolicy.VOLATILE, reliability=ReliabilityPolicy.RELIABLE)

STAMPED = {"/gripper/load_cell/wrench": WrenchStamped, "/gripper/stage/joint_states": JointState}


def bag_header_stamps(bag):
    out = collections.defaultdict(list)
    for f in sorted(glob.glob(os.path.join(bag, "*.mcap"))):
        with open(f, "rb") as fh:
            for _s, channel, _m, decoded in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                    topics=list(STAMPED)):
                out[channel.topic].append((decoded.header.stamp.sec, decoded.header.stamp.nanosec))
    return out


def mcap_counts(bag):
    """Per-topic counts from decoding every message with mcap + mcap-ros2-support, and the
    summary's statistics."""
    counts = collections.Counter()
    stats = collections.Counter()
    for f in sorted(glob.glob(os.path.join(bag, "*.mcap"))):
        with open(f, "rb") as fh:
            r = make_reader(fh, decoder_factories=[DecoderFactory()])
            assert r.get_header().profile == "ros2"
            s = r.get_summary()
            assert s is not None, f"{f} has no summary (not closed)"
            for cid, n in s.statistics.channel_message_counts.items():
                stats[s.channels[cid].topic] += n
            assert all(sc.encoding == "ros2msg" for sc in s.schemas.values())
            assert all(ch.message_encoding == "cdr" and "offered_qos_profiles" in ch.metadata
                       for ch in s.channels.values())
            meta = [m for m in r.iter_metadata() if m.name == "rosbag2"]
            assert meta and meta[0].metadata["ROS_DISTRO"] == "jazzy"
            for _schema, channel, _message, decoded in r.iter_decoded_messages():
                assert decoded is not None
                counts[channel.topic] += 1
    return counts, stats


def rosbags_counts(bag):
    counts = collections.Counter()
    with AnyReader([Path(bag)]) as r:
        for conn, _t, raw in r.messages():
            r.deserialize(raw, conn.msgtype)
            counts[conn.topic] += 1
    return counts


def metadata_counts(bag):
    info = yaml.safe_load(open(os.path.join(bag, "metadata.yaml")))["rosbag2_bagfile_information"]
    assert info["storage_identifier"] == "mcap"
    return {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}, info


def test_a_recorded_grip_opens_with_both_readers_and_every_count_agrees(ros, tmp_path):
    bag = str(tmp_path / "grip")
    phases, stamps = [], collections.defaultdict(list)
    subs = [ros.create_subscription(String, "/gripper/grip/phase", lambda m: phases.append(m.data), LATCHED)]
    for topic, cls in STAMPED.items():
        subs.append(ros.create_subscription(
            cls, topic, lambda m, t=topic: stamps[t].append((m.header.stamp.sec, m.header.stamp.nanosec)), DEEP))
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
    # The recording is under test, not the physics: the continuum model (instant); the main job
    # itself runs the scene's default DEM level.
    p = subprocess.Popen([os.path.join(BIN_DIR, "bringup"), "--grip", "--record", bag,
                          "--params", os.path.join(REPO, "params", "default.yaml"), "--fidelity", "analytic"],
                         cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=_die_with_parent)
    spin_until(ros, lambda: p.poll() is not None, 120.0, "bringup --grip to finish")
    out, err = p.communicate()
    print(out)
    print(err[-2000:])
    for sub in subs:
        ros.destroy_subscription(sub)
    assert p.returncode == 0
    force = float(re.search(r"^holding_force_n: (\S+)", out, re.M).group(1))
    assert force > 10.0
    assert re.search(r"^bag: ", out, re.M) and os.path.exists(os.path.join(bag, "grip.png"))
    decoded, stats = mcap_counts(bag)
    meta, info = metadata_counts(bag)
    rb = rosbags_counts(bag)
    print("per topic (decoded by mcap-ros2):", dict(decoded))
    assert dict(decoded) == {k: v for k, v in stats.items() if v}
    assert dict(rb) == dict(decoded)
    assert {k: v for k, v in meta.items() if v} == dict(decoded)
    assert info["message_count"] == sum(decoded.values())
    for t in ("/gripper/load_cell/wrench", "/gripper/stage/joint_states", "/gripper/vacuum/pressure", "/clock"):
        assert decoded[t] > 500, t
    # The phases an rclpy subscriber saw in the same run are the ones recorded.
    print("rclpy saw phases", phases)
    assert decoded["/gripper/grip/phase"] == len(phases) and phases[-1] == "done"
    # The streams: between the first and the last stamp both saw (a new reader misses the samples
    # sent before discovery matched it), the rclpy subscriber and the bag hold the same messages.
    bag_stamps = bag_header_stamps(bag)
    for topic in STAMPED:
        a, b = sorted(stamps[topic]), sorted(bag_stamps[topic])
        lo, hi = max(a[0], b[0]), min(a[-1], b[-1])
        wa = [s for s in a if lo <= s <= hi]
        wb = [s for s in b if lo <= s <= hi]
        print(f"{topic}: rclpy {len(a)}, bag {len(b)}; in the common window {len(wa)} and {len(wb)}")
        assert wa == wb and len(wa) > 500


def start_sim_and_recorder(bag, extra=()):
    """A simulation and a recorder by themselves in ISOLATED_DOMAIN (they get killed)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(ISOLATED_DOMAIN))
    sim = subprocess.Popen([os.path.join(BIN_DIR, "gripper_sim"), "--ros-args", "-r", "__ns:=/bagtest",
                            "-p", "marker_period:=0.05", "-p", "fidelity:=analytic"],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, preexec_fn=_die_with_parent)
    rec = subprocess.Popen([os.path.join(BIN_DIR, "bag_recorder"), "--ros-args", "-r", "__ns:=/bagtest",
                            "-p", f"output:={bag}", *extra],
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           preexec_fn=_die_with_parent)
    return sim, rec


def test_sigint_leaves_a_complete_bag(tmp_path):
    bag = str(tmp_path / "sigint")
    sim, rec = start_sim_and_recorder(bag)
    time.sleep(6)
    rec.send_signal(signal.SIGINT)
    _, err = rec.communicate(timeout=10)
    sim.kill()
    sim.wait()
    print(err[-1500:])
    assert rec.returncode == 0
    decoded, stats = mcap_counts(bag)
    meta, _ = metadata_counts(bag)
    print("after SIGINT:", dict(decoded))
    assert sum(decoded.values()) > 1000
    assert {k: v for k, v in meta.items() if v} == dict(decoded) == {k: v for k, v in stats.items() if v}


def test_kill_9_leaves_every_complete_chunk_readable(tmp_path):
    bag = str(tmp_path / "killed")
    sim, rec = start_sim_and_recorder(bag, ["-p", "chunk_duration:=0.5"])
    time.sleep(6)
    rec.kill()
    rec.wait()
    sim.kill()
    sim.wait()
    assert not os.path.exists(os.path.join(bag, "metadata.yaml"))
    f = glob.glob(os.path.join(bag, "*.mcap"))[0]
    recovered = 0
    chunks = 0
    error = None
    try:
        with open(f, "rb") as fh:
            for record in StreamReader(fh, skip_magic=False, emit_chunks=False).records:
                kind = type(record).__name__
                if kind == "Message":
                    recovered += 1
                elif kind == "MessageIndex":
                    chunks += 1
    except Exception as e:  # the truncated tail
        error = e
    print(f"kill -9: {os.path.getsize(f)} bytes, {recovered} messages recovered from the complete chunks "
          f"(stream ended with {type(error).__name__ if error else 'no error'})")
    assert recovered > 1000


def test_bad_recorder_input_is_refused_before_recording(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))

    def refused(*args):
        p = subprocess.run([os.path.join(BIN_DIR, "bag_recorder"), "--ros-args", *args],
                           env=env, capture_output=True, text=True, timeout=30)
        print(f"bag_recorder {' '.join(args)} -> {p.returncode}: {p.stderr.strip().splitlines()[-1]}")
        assert p.returncode == 2
        return p.stderr

    e = refused("-p", "output:=/proc/jamgrip_bag")
    assert "output" in e and "/proc/jamgrip_bag" in e
    # An existing bag is never overwritten.
    old = tmp_path / "old"
    old.mkdir()
    (old / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (old / "old_0.mcap").write_bytes(b"precious")
    e = refused("-p", f"output:={old}")
    assert "already holds a bag" in e
    assert (old / "old_0.mcap").read_bytes() == b"precious"
    assert (old / "metadata.yaml").read_text() == "rosbag2_bagfile_information: {}\n"
    new = tmp_path / "new"
    e = refused("-p", f"output:={new}", "-p", "topics:=[load_cell/wrench, /not/a/contract/topic]")
    assert "/not/a/contract/topic" in e and not new.exists()
    e = refused("-p", f"output:={new}", "-p", "topics:=[/x:foo_msgs/msg/Bar]")
    assert "foo_msgs/msg/Bar" in e and not new.exists()


def _children_of(pid):
    """PIDs whose parent is `pid` (from /proc)."""
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = open(f"/proc/{d}/stat").read()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d))
    return out


def _running(pid):
    """The process exists and is not a zombie."""
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_bringup_awaits_a_cycle_far_longer_than_its_resend_window():
    """bringup sends `grip_cycle/run` again only while grip/phase stays idle (a lost request).
    Here the cycle runs at a quarter of real time, so its reply comes many times `--resend-after`
    after the request: bringup must keep waiting on it. (With a fixed wait per request, as
    before, the resend would be refused as busy and the grip would fail; a full-fidelity cycle
    outlasted the old fixed 600 s.)"""
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
    resend_after = 0.5
    t0 = time.time()
    p = subprocess.run([os.path.join(BIN_DIR, "bringup"), "--grip", "--namespace", "/bringup_slow",
                        "--params", os.path.join(REPO, "params", "default.yaml"),
                        "--max-real-time-factor", "0.25", "--resend-after", str(resend_after)],
                       cwd=REPO, env=env, capture_output=True, text=True, timeout=300,
                       preexec_fn=_die_with_parent)
    print(p.stdout)
    print(p.stderr[-3000:])
    assert p.returncode == 0
    m = re.search(r"replied (\S+) s after the first request, to request (\d+) of (\d+) sent", p.stderr)
    assert m, "no reply line"
    replied_after, answered, sent = float(m.group(1)), int(m.group(2)), int(m.group(3))
    print(f"reply {replied_after} s after the first request (resend window {resend_after} s), "
          f"request {answered} of {sent} answered; bringup took {time.time() - t0:.1f} s")
    assert replied_after > 4 * resend_after
    assert re.search(r"^holding_force_n: \S+$", p.stdout, re.M)
    # A resend happens only while the phase stays idle (a request lost or late): not while the
    # cycle runs, which would have reached the 5 sends of a 3 s cycle at one per 0.5 s.
    assert answered <= sent <= 2


def test_bringup_gives_up_at_its_timeout_and_stops_every_node():
    """A full-fidelity scene packs for minutes before the simulation runs: with `--timeout 3`
    bringup says what it was waiting for, exits 1 and leaves no node behind."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
    t0 = time.time()
    p = subprocess.Popen([os.path.join(BIN_DIR, "bringup"), "--grip", "--namespace", "/bringup_timeout",
                          "--params", os.path.join(REPO, "params", "default.yaml"),
                          "--fidelity", "full", "--timeout", "3"],
                         cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=_die_with_parent)
    children = set()
    while p.poll() is None and time.time() - t0 < 60:
        children.update(_children_of(p.pid))
        time.sleep(0.05)
    out, err = p.communicate(timeout=30)
    took = time.time() - t0
    print(out)
    print(err[-2000:])
    left = [c for c in children if _running(c)]
    print(f"exit {p.returncode} after {took:.1f} s; children seen {sorted(children)}, still running {left}")
    for c in left:
        os.kill(c, signal.SIGKILL)
    assert p.returncode == 1
    assert "--timeout 3 s: gripper_sim built no scene" in err
    assert len(children) == 5 and not left
    assert took < 30
    # Bad values are refused before anything starts.
    for flag, value in (("--timeout", "0"), ("--resend-after", "nan"), ("--timeout", "-1")):
        q = subprocess.run([os.path.join(BIN_DIR, "bringup"), "--grip", f"{flag}={value}"], cwd=REPO, env=env,
                           capture_output=True, text=True, timeout=30)
        print(f"bringup {flag} {value} -> {q.returncode}: {q.stderr.strip().splitlines()[0]}")
        assert q.returncode == 2 and flag in q.stderr and "(0, 86400]" in q.stderr
