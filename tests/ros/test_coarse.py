"""A coarse DEM grip through the node suite, in a module of its own: the shared suite of
test_nodes.py is not running then (its idle 1 kHz lockstep costs CPU the two DEM threads need;
measured for this whole test, its jamgrip reference included: 252 s beside it, 131 s without)."""

import time

from conftest import NODES, wait_for_nodes
from test_nodes import holding_force, jamgrip_grip, run_cycle


def test_a_coarse_grip_through_the_nodes_matches_sim_core(ros, start_suite):
    # The DEM fidelity behind the same nodes: the glass scene at `coarse`, unthrottled.
    start_suite(ns="/coarse", remaps=["/clock:=/coarse/clock"],
                params={"gripper_sim": {"fidelity": "coarse", "scene": "gripper_glass",
                                        "max_real_time_factor": 0.0}})
    wait_for_nodes(ros, "/coarse", NODES)
    t = time.time()
    r = run_cycle(ros, "/coarse", timeout=900.0)
    wall = time.time() - t
    assert r.success, r.message
    node_force = holding_force(r)
    reference = jamgrip_grip("coarse", "gripper_glass")
    # 2 % of the reference, or the force estimator's contact threshold (0.05 N) when the
    # reference is below it (the DEM holds nothing here: issue 4).
    tol = max(0.02 * abs(reference), 0.05)
    print(f"coarse glass: nodes {node_force:.6f} N in {wall:.0f} s wall (packing included), "
          f"jamgrip grip --fidelity coarse {reference:.6f} N, tolerance {tol:.3f} N")
    assert abs(node_force - reference) <= tol
