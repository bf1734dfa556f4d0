"""Fixtures of the rclpy interop tests: the node binaries started as real processes on a random
ROS_DOMAIN_ID, an rclpy node to talk to them, and helpers that wait on the ROS graph.

Every process a test starts is stopped at teardown (SIGINT, then SIGKILL after 5 s).
"""

import ctypes
import os
import random
import signal
import subprocess
import time

import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BIN_DIR = os.environ.get("JAMGRIP_BIN_DIR", os.path.join(REPO, "target", "release"))
# One node at a time, as bringup starts them (nodes/src/bin/bringup.rs, START_GAP).
STAGGER = float(os.environ.get("JAMGRIP_STAGGER", "0.3"))
NODES = ["gripper_sim", "vacuum_controller", "stage_controller", "force_estimator", "grip_cycle"]

# One random domain for the whole run, set before rclpy is initialised.
DOMAIN = int(os.environ.get("JAMGRIP_TEST_DOMAIN", random.randint(1, 200)))
os.environ["ROS_DOMAIN_ID"] = str(DOMAIN)
# For tests that kill nodes with SIGKILL: a killed node cannot tell its peers it is gone, so its
# readers stay matched until its lease ends (50 s for rustdds), and reliable writers of later
# tests on the same topics would wait on their acknowledgements. Such tests run in this domain.
ISOLATED_DOMAIN = DOMAIN + 1
os.environ.setdefault("ROS_DISTRO", "jazzy")
# The nodes log rustdds warnings too (quiet when all is well), so a failure's log shows DDS trouble.
os.environ.setdefault("RUST_LOG", "warn,rustdds::dds::pubsub=off")

import rclpy  # noqa: E402
from rclpy.node import Node  # noqa: E402


def _die_with_parent():
    """Children get SIGKILL when the test process dies, however it dies (PR_SET_PDEATHSIG)."""
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)


class Suite:
    """Node processes of one gripper (namespace `ns`), with per-node extra ROS arguments."""

    def __init__(self, ns="/gripper", nodes=NODES, params=None, remaps=(), log_dir=None, params_file=None):
        self.ns = ns
        self.procs = {}
        self.log_dir = log_dir
        # The ROS plumbing tests run the continuum model (instant): the suite's own default is
        # the scene's default_fidelity, a DEM level; tests of the DEM through the nodes ask for it.
        params = {k: dict(v) for k, v in (params or {}).items()}
        params.setdefault("gripper_sim", {}).setdefault("fidelity", "analytic")
        for name in nodes:
            args = [os.path.join(BIN_DIR, name), "--ros-args", "-r", f"__ns:={ns}"]
            if params_file:
                args += ["--params-file", params_file]
            for k, v in params.get(name, {}).items():
                args += ["-p", f"{k}:={v}"]
            for r in remaps:
                args += ["-r", r]
            log = open(os.path.join(log_dir, f"{ns.strip('/').replace('/', '_')}_{name}.log"), "w")
            self.procs[name] = (subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, preexec_fn=_die_with_parent), log)
            time.sleep(STAGGER)

    def alive(self):
        return {n: p.poll() is None for n, (p, _) in self.procs.items()}

    def dead(self):
        """Nodes that have exited, with their exit status and the end of their log."""
        out = []
        for name, (p, log) in self.procs.items():
            if p.poll() is not None:
                log.flush()
                with open(log.name) as f:
                    tail = f.read()[-2000:]
                out.append(f"{self.ns}/{name} exited with status {p.returncode}; its log ends:\n{tail}")
        return out

    def stop(self):
        for p, _ in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        deadline = time.time() + 5
        for p, log in self.procs.values():
            try:
                p.wait(timeout=max(0.1, deadline - time.time()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
            log.close()


@pytest.fixture(scope="session")
def ros():
    rclpy.init(domain_id=DOMAIN)
    node = Node("jamgrip_interop_test")
    print(f"ROS_DOMAIN_ID={DOMAIN}")
    # Let Fast DDS finish its own start before the nodes start: a participant that rustdds
    # discovers while it is still creating its endpoints was seen to miss some of them for good
    # (a rustdds SEDP race; measured: rclpy joining 1 s before or 5 s after the nodes sees every
    # endpoint, joining during their start often does not).
    spin_for(node, 1.5)
    yield node
    node.destroy_node()
    rclpy.shutdown()


def _dump_logs(path):
    """Prints what the nodes logged that points at a fault: panics, errors, DDS warnings."""
    for f in sorted(os.listdir(path)):
        if f.endswith(".log"):
            lines = open(os.path.join(path, f)).read().splitlines()
            bad = [l for l in lines if "panicked" in l or "error" in l.lower() or " WARN " in l]
            if bad:
                print(f"--- {f} ({len(bad)} lines of {len(lines)}) ---\n" + "\n".join(bad[-40:]))


@pytest.fixture(scope="module")
def suite(ros, tmp_path_factory):
    """The default gripper (/gripper, every node, real time, params/default.yaml), shared by a
    test module."""
    path = tmp_path_factory.mktemp("suite")
    s = Suite(log_dir=str(path), params_file=os.path.join(REPO, "params", "default.yaml"))
    wait_for_nodes(ros, "/gripper", NODES)
    yield s
    s.stop()
    _dump_logs(path)


@pytest.fixture(autouse=True)
def _nodes_stay_up(request):
    """After every test that used the shared suite: each of its nodes is still running (a node
    that died would make every later test fail for a reason they cannot show)."""
    yield
    if "suite" in request.fixturenames:
        dead = request.getfixturevalue("suite").dead()
        assert not dead, "\n".join(dead)


@pytest.fixture
def start_suite(tmp_path):
    """start_suite(ns=..., params={node: {name: value}}, nodes=[...]) -> Suite; all stopped after."""
    suites = []

    def start(**kw):
        s = Suite(log_dir=str(tmp_path), **kw)
        suites.append(s)
        return s

    yield start
    for s in suites:
        s.stop()
    _dump_logs(tmp_path)


def spin_for(node, seconds):
    end = time.time() + seconds
    while time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.01)


def spin_until(node, cond, timeout, what="condition"):
    end = time.time() + timeout
    while time.time() < end:
        if cond():
            return True
        rclpy.spin_once(node, timeout_sec=0.01)
    if cond():
        return True
    raise AssertionError(f"timed out after {timeout} s waiting for {what() if callable(what) else what}")


_CLIENTS = {}


def get_client(node, cls, name):
    """A service client, created once per (type, name) and warmed up: rustdds may drop the
    first requests of a fresh Fast DDS writer for good (it had not matched the writer yet;
    DESIGN.md section 4), so a new client waits past that gap before its first call."""
    warm_clients(node, [(cls, name)])
    return _CLIENTS[(cls, name)]


def warm_clients(node, wanted):
    """Creates the clients of `wanted` ((type, name) pairs) not made yet and waits out the
    discovery gap once for all of them: a test that calls many services pays one wait, not
    3.5 s per client (the parameter test's 30 clients took 84 s one by one, now 11 s)."""
    new = [(cls, name) for cls, name in wanted if (cls, name) not in _CLIENTS]
    made = [(key, node.create_client(*key)) for key in dict.fromkeys(new)]
    for (cls, name), c in made:
        assert c.wait_for_service(timeout_sec=30.0), f"service {name} not available"
    if made:
        # A margin for a burst of new endpoints, which the nodes' rustdds participants match
        # one discovery message after another (30 at once in the parameter test).
        spin_for(node, 3.5 + 0.25 * (len(made) - 1))
    _CLIENTS.update(made)


def call(node, client, request, timeout=30.0):
    """Calls a service with a spin_once loop (rclpy 7.1.6's spin_until_future_complete slows
    with every call, DESIGN.md section 4)."""
    assert client.wait_for_service(timeout_sec=timeout), f"service {client.srv_name} not available"
    fut = client.call_async(request)
    spin_until(node, fut.done, timeout, f"reply of {client.srv_name}")
    return fut.result()


def wait_for_nodes(node, ns, names, timeout=20.0):
    t0 = time.time()

    def missing():
        have = set(node.get_node_names_and_namespaces())
        return [n for n in names if (n, ns) not in have]

    spin_until(node, lambda: not missing(), timeout,
               lambda: f"nodes {names} in {ns}; still missing {missing()} "
                       f"(seen in {ns}: {sorted(n for n, s in node.get_node_names_and_namespaces() if s == ns)})")
    waited = time.time() - t0
    if waited > 5.0:
        print(f"  nodes in {ns} seen after {waited:.1f} s")


def wait_for_service_listed(node, name, timeout=20.0):
    spin_until(
        node,
        lambda: any(s == name for s, _ in node.get_service_names_and_types()),
        timeout,
        f"service {name}",
    )
