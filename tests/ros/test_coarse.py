"""DEM grips through the node suite, in a module of its own: the shared suite of
test_nodes.py is not running then (its idle 1 kHz lockstep costs CPU the two DEM threads need;
measured for this whole test, its jamgrip reference included: 252 s beside it, 131 s without)."""

import os
import re
import time

from diagnostic_msgs.msg import DiagnosticArray

from std_srvs.srv import Trigger

from conftest import NODES, REPO, call, get_client, spin_for, wait_for_nodes
from test_nodes import holding_force, jamgrip_grip_output, jamgrip_grip_value, level, run_cycle


def test_a_coarse_grip_through_the_nodes_matches_sim_core(ros, start_suite, tmp_path):
    # The DEM fidelity behind the same nodes: the glass scene at `coarse`, unthrottled. The
    # plant packs and settles into `packing_dir`; sim_core's own grip, the reference, then
    # reads the packing file (`jamgrip grip --packing`) and the settled fill (`--settled`):
    # the node and jamgrip share their files. A second reset starts from the settled fill.
    packs = tmp_path / "packs"  # created by gripper_sim
    start_suite(ns="/coarse", remaps=["/clock:=/coarse/clock"],
                params={"gripper_sim": {"fidelity": "coarse", "scene": "gripper_glass_free",
                                        "max_real_time_factor": 0.0, "packing_dir": str(packs)}})
    wait_for_nodes(ros, "/coarse", NODES)
    t = time.time()
    r = run_cycle(ros, "/coarse", timeout=900.0)
    wall = time.time() - t
    assert r.success, r.message
    node_force = holding_force(r)
    files = sorted(packs.iterdir())
    print("gripper_sim wrote", [f.name for f in files])
    assert len(files) == 2, files
    packing, settled = files
    assert packing.name.startswith("packing_seed1_")
    # gripper_sim runs the coarse level on 1 thread, and the thread count is in the key.
    assert settled.name.startswith("settled_seed1_") and settled.name.endswith("_threads1.cbor")
    written = {f: f.read_bytes() for f in files}
    scene = os.path.join(REPO, "params", "gripper_glass_free.yaml")
    out = jamgrip_grip_output("coarse", scene, "--packing", str(packing))
    assert f"packing: read from {packing}" in out
    reference = float(re.search(r"^holding_force_n: (\S+)", out, re.M).group(1))
    # From the node's settled fill, sim_core's cycle is its own from the packing to the last
    # printed digit (the wall times aside). Given the directory, jamgrip finds the file under
    # the name gripper_sim gave it.
    settling = jamgrip_grip_output("coarse", scene, "--threads", "1", "--packing", str(packing))
    resumed = jamgrip_grip_output("coarse", scene, "--threads", "1", "--settled", str(packs))
    assert f"settled: settled fill read from {settled}" in resumed
    physics = lambda text: [l for l in text.splitlines()
                            if "wall_time" not in l and "real_time" not in l and ": " in l
                            and not l.startswith(("packing:", "settled:"))]
    assert physics(resumed) == physics(settling), (settling, resumed)
    print(f"jamgrip from the node's settled fill: {len(physics(resumed))} output lines identical")
    reset = get_client(ros, Trigger, "/coarse/sim/reset")
    t = time.time()
    r = call(ros, reset, Trigger.Request(), timeout=120.0)
    print(f"sim/reset in {time.time() - t:.2f} s: {r.message}")
    assert r.success and f"settled fill read from {settled}" in r.message, r.message
    assert {f: f.read_bytes() for f in sorted(packs.iterdir())} == written
    # 2 % of the reference, or the force estimator's contact threshold (0.05 N) when the
    # reference is below it (the DEM holds nothing here: issue 4).
    tol = max(0.02 * abs(reference), 0.05)
    print(f"coarse glass: nodes {node_force:.6f} N in {wall:.0f} s wall (packing included), "
          f"jamgrip grip --fidelity coarse {reference:.6f} N, tolerance {tol:.3f} N")
    assert abs(node_force - reference) <= tol


def test_the_soft_scene_at_its_default_level_runs_through_and_flags_an_invalid_regime(ros, start_suite, tmp_path):
    # `fidelity: default` is the scene's own default_fidelity (the cheapest level within its
    # error bound, results/speed-accuracy). At the DEM levels the EPS grains (E = 1e7 Pa) leave
    # the Hertz law's valid range under the 90 kPa vacuum: the run goes on to the end and says
    # so, a WARN with valid=false on /diagnostics and `valid: false` in the reply. Through the
    # nodes the coarse level's peak overlap lands near the shipped 0.1 r limit (0.1001 r seen),
    # so this copy of the scene halves the limit, to make the flag certain.
    text = open(os.path.join(REPO, "params", "gripper_eps_free.yaml")).read()
    default = re.search(r"^\s*default_fidelity:\s*(\w+)", text, re.M).group(1)
    tight = re.sub(r"^(\s*max_overlap_ratio:\s*)0\.1\b", r"\g<1>0.05", text, flags=re.M)
    assert tight != text
    scene = tmp_path / "gripper_eps_tight.yaml"
    scene.write_text(tight)
    # This host's speed: sim_core's own grip process on one DEM thread (the node's at coarse),
    # before any node runs. The same build runs it 1.25-1.41 x real time on the host of the
    # README's numbers, 0.83 x on a host that runs LIGGGHTS 40 % slower.
    bare = sorted(bare_real_time_factor(scene) for _ in range(3))[1] if default == "coarse" else None
    diag = []
    dsub = ros.create_subscription(
        DiagnosticArray, "/diagnostics",
        lambda m: diag.extend(s for s in m.status if s.name == "/soft/gripper_sim"), 10)
    start_suite(ns="/soft", remaps=["/clock:=/soft/clock"],
                params={"gripper_sim": {"fidelity": "default", "scene": str(scene),
                                        "max_real_time_factor": 0.0}})
    wait_for_nodes(ros, "/soft", NODES)
    t = time.time()
    r = run_cycle(ros, "/soft", timeout=900.0)
    wall = time.time() - t
    seen = len(diag)
    spin_for(ros, 7.5)  # the next diagnostics (1 Hz): the plant runs on, idle, unthrottled
    ros.destroy_subscription(dsub)
    # Issue 5: the interactive level keeps up with the wall clock through the nodes. Measured
    # after a cycle, in 1 s windows (the median of a run): 0.33 x at the scene's 0.2 ms control
    # period, 0.74 x at 1 ms, 0.91 x with the pipelined lockstep, about 1.15 x at coarse's 2 ms.
    rtfs = sorted(float({kv.key: kv.value for kv in d.values}["real_time_factor"]) for d in diag[seen + 1:])
    values = {kv.key: kv.value for kv in diag[-1].values} if diag else {}
    print(f"soft scene, fidelity default -> {values.get('fidelity')} (scene: {default}): "
          f"{wall:.0f} s wall; reply: {r.message}; last diagnostics level {level(diag[-1]) if diag else None}: "
          f"{diag[-1].message if diag else None}; real-time factor {values.get('real_time_factor')}")
    assert r.success, r.message
    assert values.get("fidelity") == default
    if default == "coarse":
        median = rtfs[len(rtfs) // 2]
        print(f"real-time factor of the idle coarse plant, 1 s windows: {rtfs}, median {median}; "
              f"sim_core alone on this host: {bare} (median of 3); the nodes keep {median / bare:.2f} "
              f"of it (at least {NODE_SHARE}); real time {'kept' if median >= 1.0 else 'not kept on this host'}")
        assert len(rtfs) >= 5 and median >= NODE_SHARE * bare, (rtfs, bare)
    if default == "analytic":
        assert "valid: true" in r.message and values.get("valid") == "true"
    else:
        assert "valid: false" in r.message
        warn = [s for s in diag if level(s) == 1]
        assert warn and "invalid regime" in warn[-1].message, [s.message for s in diag[-3:]]
        assert "beyond the valid 0.05" in warn[-1].message, warn[-1].message
        assert {kv.key: kv.value for kv in warn[-1].values}.get("valid") == "false"


# The share of sim_core's own speed the plant must keep through the nodes. The absolute real-time
# factor depends on the host (README, "The interactive level in real time through the nodes"):
# what the node suite controls is its overhead.
NODE_SHARE = 0.7


def bare_real_time_factor(scene):
    """Simulated seconds per wall second of `jamgrip grip --fidelity coarse --threads 1` on `scene`."""
    return jamgrip_grip_value("real_time_factor", "coarse", scene, "--threads", "1")
