"""The node suite against real rclpy (Jazzy, Fast DDS): graph, topics, services, parameters,
the grip cycle against sim_core, namespaces, latched state, markers (issue 6)."""

import os
import re
import signal
import subprocess
import time

import pytest
from conftest import (
    BIN_DIR,
    NODES,
    get_client,
    REPO,
    call,
    spin_for,
    spin_until,
    wait_for_nodes,
    wait_for_service_listed,
    warm_clients,
)
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import Log, Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import (
    DescribeParameters,
    GetParameters,
    GetParameterTypes,
    ListParameters,
    SetParameters,
    SetParametersAtomically,
)
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Bool, Float64, String
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)

# The contract (DESIGN.md section 4): relative names resolve in the namespace.
PUBLISHED = {
    "/clock": Clock,
    "load_cell/wrench": WrenchStamped,
    "sim/markers": MarkerArray,
    "/diagnostics": DiagnosticArray,
    "vacuum/pressure": FluidPressure,
    "stage/joint_states": JointState,
    "force/estimate": WrenchStamped,
    "force/contact": Bool,
    "force/holding_force": Float64,
    "grip/phase": String,
}
SUBSCRIBED = {"stage/command": Float64, "stage/joint_trajectory": JointTrajectory}
SERVICES = {
    "sim/reset": Trigger,
    "sim/pause": SetBool,
    "vacuum/evacuate": Trigger,
    "vacuum/vent": Trigger,
    "vacuum/fluidize": Trigger,
    "stage/stop": Trigger,
    "stage/home": Trigger,
    "force/tare": Trigger,
    "force/reset_peak": Trigger,
    "grip": Trigger,
    "release": Trigger,
    "grip_cycle/run": Trigger,
    "grip_cycle/abort": Trigger,
}
PARAMETERS = {
    "gripper_sim": ["scene", "fidelity", "max_real_time_factor", "seed", "packing_dir", "start_paused"],
    "vacuum_controller": ["ambient_pressure", "max_vacuum", "time_constant", "fluidize_pressure"],
    "stage_controller": ["max_velocity", "max_acceleration", "min_position", "max_position", "force_limit"],
    "force_estimator": ["cutoff_frequency", "contact_threshold"],
    "grip_cycle": [
        "indentation_depth",
        "approach_speed",
        "relaxation_time",
        "evacuation_time",
        "pull_speed",
        "pull_distance",
        "timeout",
        "resume_sim",
    ],
}


def level(status):
    """DiagnosticStatus.level is a `byte`: rclpy gives bytes."""
    return status.level if isinstance(status.level, int) else status.level[0]


def full(ns, name):
    return name if name.startswith("/") else f"{ns}/{name}"


def type_name(cls):
    # e.g. std_msgs.msg._float64 -> std_msgs/msg/Float64
    parts = cls.__module__.split(".")
    return f"{parts[0]}/{parts[1]}/{cls.__name__}"


def run_cycle(ros, ns="/gripper", timeout=60.0):
    client = get_client(ros, Trigger, f"{ns}/grip_cycle/run")
    t = time.time()
    r = call(ros, client, Trigger.Request(), timeout=timeout)
    print(f"{ns}/grip_cycle/run in {time.time() - t:.2f} s wall: success={r.success} {r.message}")
    return r


def secs(t):
    """A builtin_interfaces/Time as seconds."""
    return t.sec + t.nanosec * 1e-9


def holding_force(reply):
    m = re.search(r"holding_force_n: ([-0-9.eE+]+)", reply.message)
    assert m, reply.message
    return float(m.group(1))


def set_params(ros, node_fqn, **values):
    client = get_client(ros, SetParameters, f"{node_fqn}/set_parameters")
    params = []
    for k, v in values.items():
        pv = ParameterValue()
        if isinstance(v, bool):
            pv.type, pv.bool_value = ParameterType.PARAMETER_BOOL, v
        elif isinstance(v, int):
            pv.type, pv.integer_value = ParameterType.PARAMETER_INTEGER, v
        elif isinstance(v, float):
            pv.type, pv.double_value = ParameterType.PARAMETER_DOUBLE, v
        else:
            pv.type, pv.string_value = ParameterType.PARAMETER_STRING, v
        params.append(Parameter(name=k, value=pv))
    r = call(ros, client, SetParameters.Request(parameters=params))
    return r.results


def get_params(ros, node_fqn, names):
    client = get_client(ros, GetParameters, f"{node_fqn}/get_parameters")
    r = call(ros, client, GetParameters.Request(names=names))
    return r.values


def jamgrip_grip_output(fidelity, scene_path, *extra):
    """The output of sim_core's own grip (`jamgrip grip`) on the scene file `scene_path`."""
    return subprocess.run(
        [os.path.join(BIN_DIR, "jamgrip"), "grip", "--fidelity", fidelity,
         "--scene", str(scene_path), *extra],
        capture_output=True, text=True, check=True,
    ).stdout


def jamgrip_grip_value(key, fidelity, scene_path, *extra):
    """One `key: value` of sim_core's own grip (`jamgrip grip`) on the scene file `scene_path`."""
    out = jamgrip_grip_output(fidelity, scene_path, *extra)
    return float(re.search(rf"^{key}: (\S+)", out, re.M).group(1))


def jamgrip_grip(fidelity, scene):
    """sim_core's own grip, the reference of the node suite: holding force, N."""
    return jamgrip_grip_value("holding_force_n", fidelity, os.path.join(REPO, "params", f"{scene}.yaml"))


def test_every_node_topic_and_service_of_the_contract_appears_with_its_type(ros, suite):
    wait_for_nodes(ros, "/gripper", NODES)
    expected_topics = {full("/gripper", n): type_name(t) for n, t in {**PUBLISHED, **SUBSCRIBED}.items()}
    expected_services = {full("/gripper", n): type_name(t) for n, t in SERVICES.items()}
    for node in NODES:
        for p in ["get_parameters", "get_parameter_types", "set_parameters",
                  "set_parameters_atomically", "list_parameters", "describe_parameters"]:
            expected_services[f"/gripper/{node}/{p}"] = None

    def complete():
        topics = dict(ros.get_topic_names_and_types())
        services = dict(ros.get_service_names_and_types())
        return all(t in topics and topics[t] == [ty] for t, ty in expected_topics.items()) and all(
            s in services and (ty is None or services[s] == [ty]) for s, ty in expected_services.items()
        )

    try:
        spin_until(ros, complete, 20.0, "the contract's graph")
    finally:
        topics = dict(ros.get_topic_names_and_types())
        for t, ty in expected_topics.items():
            print(f"topic {t}: expected {ty}, listed {topics.get(t)}")
    # /clock carries exactly one type (ros2-client's own Time-typed /clock reader is not used).
    assert dict(ros.get_topic_names_and_types())["/clock"] == ["rosgraph_msgs/msg/Clock"]


def test_a_message_of_every_published_topic_arrives_and_decodes(ros, suite):
    # A grip first, so force/holding_force (published on a release) has a value.
    assert run_cycle(ros).success
    got = {}
    subs = []
    for name, cls in PUBLISHED.items():
        qos = LATCHED if name in ("force/holding_force", "grip/phase") else 10
        topic = full("/gripper", name)
        subs.append(ros.create_subscription(cls, topic, lambda m, t=topic: got.setdefault(t, m), qos))
    rosout = []
    subs.append(ros.create_subscription(Log, "/rosout", lambda m: rosout.append(m), 100))
    # Markers and diagnostics come at low rates.
    spin_until(ros, lambda: len(got) == len(PUBLISHED), 15.0, f"every topic (have {sorted(got)})")
    spin_until(ros, lambda: rosout, 10.0, "/rosout")
    for s in subs:
        ros.destroy_subscription(s)
    assert got["/clock"].clock.sec >= 0
    assert got["/gripper/vacuum/pressure"].fluid_pressure > 0
    assert got["/gripper/stage/joint_states"].name == ["stage_z"]
    assert got["/gripper/force/holding_force"].data > 10.0
    assert got["/gripper/grip/phase"].data == "done"
    assert got["/gripper/load_cell/wrench"].header.frame_id == "gripper"
    diag = got["/diagnostics"].status[0]
    print("diagnostics:", diag.name, diag.message, {kv.key: kv.value for kv in diag.values})
    assert diag.name.startswith("/gripper/")


def test_subscribed_topics_react_to_rclpy(ros, suite):
    states = []
    sub = ros.create_subscription(JointState, "/gripper/stage/joint_states", lambda m: states.append(m), 100)
    cmd = ros.create_publisher(Float64, "/gripper/stage/command", 10)
    traj = ros.create_publisher(JointTrajectory, "/gripper/stage/joint_trajectory", 10)
    spin_until(ros, lambda: cmd.get_subscription_count() > 0 and traj.get_subscription_count() > 0,
               10.0, "stage_controller to match our publishers")
    spin_for(ros, 1.0)  # the asymmetric discovery gap (DESIGN.md section 4)
    cmd.publish(Float64(data=-0.02))
    spin_until(ros, lambda: states and abs(states[-1].position[0] + 0.02) < 1e-9, 10.0, "stage at -0.02 m")
    print("stage/command -0.02 m reached:", states[-1].position[0])
    t = JointTrajectory(joint_names=["stage_z"])
    t.points = [JointTrajectoryPoint(positions=[-0.01])]
    t.points[0].time_from_start.nanosec = 200_000_000  # 10 mm in 0.2 s: 0.05 m/s
    traj.publish(t)
    spin_until(ros, lambda: abs(states[-1].position[0] + 0.01) < 1e-9, 10.0, "stage at -0.01 m")
    moving = [s.velocity[0] for s in states if abs(s.velocity[0]) > 0]
    print("trajectory speed seen:", max(moving, default=0.0))
    assert any(abs(v - 0.05) < 1e-6 for v in moving)
    # Beyond the soft limits: refused, nothing moves, the reason is on /rosout.
    logs = []
    lsub = ros.create_subscription(Log, "/rosout", lambda m: logs.append(m), 100)
    spin_for(ros, 3.5)  # past the asymmetric discovery gap (DESIGN.md section 4)
    cmd.publish(Float64(data=5.0))
    spin_until(ros, lambda: any("soft limits" in m.msg for m in logs), 10.0, "the refusal on /rosout")
    spin_for(ros, 0.3)
    assert abs(states[-1].position[0] + 0.01) < 1e-9
    print("refusal:", [m.msg for m in logs if "soft limits" in m.msg][0])
    home = get_client(ros, Trigger, "/gripper/stage/home")
    assert call(ros, home, Trigger.Request()).success
    for e in (sub, lsub):
        ros.destroy_subscription(e)
    for e in (cmd, traj):
        ros.destroy_publisher(e)


def test_every_service_answers_and_wrong_states_are_refused(ros, suite):
    answers = {}
    warm_clients(ros, [(cls, f"/gripper/{name}") for name, cls in SERVICES.items()])
    # Idle first: release and abort have nothing to act on.
    order = ["release", "grip_cycle/abort"] + [n for n in SERVICES if n not in ("release", "grip_cycle/abort")]
    for name in order:
        cls = SERVICES[name]
        if name in ("grip_cycle/run", "sim/reset"):
            continue
        client = get_client(ros, cls, f"/gripper/{name}")
        req = cls.Request()
        if cls is SetBool:
            req.data = False
        answers[name] = call(ros, client, req)
        print(f"{name}: success={answers[name].success} message={answers[name].message!r}")
    # Idle: release and abort have nothing to act on; grip jams.
    assert not answers["release"].success and "not gripping" in answers["release"].message
    assert not answers["grip_cycle/abort"].success and "nothing to abort" in answers["grip_cycle/abort"].message
    assert answers["grip"].success
    assert all(a.success for n, a in answers.items() if n not in ("release", "grip_cycle/abort"))
    rel = get_client(ros, Trigger, "/gripper/release")
    r = call(ros, rel, Trigger.Request())
    print("release after grip:", r.message)
    assert r.success
    # A second run while one runs is refused, and the first completes.
    run = get_client(ros, Trigger, "/gripper/grip_cycle/run")  # warmed past the discovery gap above
    first = run.call_async(Trigger.Request())
    spin_for(ros, 0.2)
    second = call(ros, run, Trigger.Request())
    print("second run:", second.message)
    assert not second.success and "busy" in second.message
    spin_until(ros, first.done, 30.0, "the first run")
    assert first.result().success
    reset = get_client(ros, Trigger, "/gripper/sim/reset")
    r = call(ros, reset, Trigger.Request())
    print("sim/reset:", r.message)
    assert r.success


def test_parameters_list_get_set_and_invalid_sets_are_refused_unchanged(ros, suite):
    warm_clients(ros, [(cls, f"/gripper/{node}/{service}") for node in PARAMETERS for cls, service in (
        (ListParameters, "list_parameters"), (DescribeParameters, "describe_parameters"),
        (GetParameterTypes, "get_parameter_types"), (GetParameters, "get_parameters"),
        (SetParameters, "set_parameters"), (SetParametersAtomically, "set_parameters_atomically"))])
    for node, names in PARAMETERS.items():
        fqn = f"/gripper/{node}"
        lst = get_client(ros, ListParameters, f"{fqn}/list_parameters")
        listed = call(ros, lst, ListParameters.Request()).result.names
        assert set(names) <= set(listed), (node, listed)
        assert "use_sim_time" in listed
        desc = get_client(ros, DescribeParameters, f"{fqn}/describe_parameters")
        ds = call(ros, desc, DescribeParameters.Request(names=names)).descriptors
        # Every parameter at once, as `ros2 param describe` with all names and rqt_reconfigure
        # ask: gripper_sim's 12 descriptors are 2 kB of text, more than one datagram, a reply
        # rustdds used to fragment and rclpy then dropped (vendor/README.md).
        every = call(ros, desc, DescribeParameters.Request(names=listed)).descriptors
        text = sum(len(d.name) + len(d.description) + len(d.additional_constraints) for d in every)
        print(f"{node}: all {len(every)} parameters described at once, {text} characters")
        assert [d.name for d in every] == list(listed) and all(d.description for d in every if d.name != "use_sim_time")
        types = get_client(ros, GetParameterTypes, f"{fqn}/get_parameter_types")
        ts = call(ros, types, GetParameterTypes.Request(names=names)).types
        values = get_params(ros, fqn, names)
        for n, d, t, v in zip(names, ds, ts, values):
            assert d.name == n and d.description and d.type == t == v.type, (n, d, t, v)
            if t == ParameterType.PARAMETER_DOUBLE:
                assert d.floating_point_range, n
        print(node, "parameters:", {d.name: (d.description, [(r.from_value, r.to_value) for r in d.floating_point_range]) for d in ds})
    fqn = "/gripper/vacuum_controller"
    before = get_params(ros, fqn, ["time_constant"])[0].double_value
    for bad in (-1.0, float("nan"), "fast"):
        res = set_params(ros, fqn, time_constant=bad)[0]
        print(f"set time_constant={bad!r}: successful={res.successful} reason={res.reason!r}")
        assert not res.successful and "time_constant" in res.reason
    assert get_params(ros, fqn, ["time_constant"])[0].double_value == before
    res = set_params(ros, "/gripper/gripper_sim", fidelity="best")[0]
    assert not res.successful and "analytic" in res.reason
    readme = os.path.join(REPO, "README.md")  # a file, not a directory
    res = set_params(ros, "/gripper/gripper_sim", packing_dir=readme)[0]
    print("packing_dir:", res.reason)
    assert not res.successful and "packing_dir" in res.reason and readme in res.reason
    assert get_params(ros, "/gripper/gripper_sim", ["packing_dir"])[0].string_value == ""
    res = set_params(ros, "/gripper/stage_controller", min_position=0.5)[0]
    print("cross check:", res.reason)
    assert not res.successful and "max_position" in res.reason
    atomic = get_client(ros, SetParametersAtomically, f"{fqn}/set_parameters_atomically")
    pv = lambda x: ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=x)  # noqa: E731
    r = call(ros, atomic, SetParametersAtomically.Request(parameters=[
        Parameter(name="time_constant", value=pv(0.03)), Parameter(name="max_vacuum", value=pv(1e6))]))
    assert not r.result.successful
    assert get_params(ros, fqn, ["time_constant"])[0].double_value == before
    assert set_params(ros, fqn, time_constant=0.03)[0].successful
    assert get_params(ros, fqn, ["time_constant"])[0].double_value == 0.03
    assert set_params(ros, fqn, time_constant=before)[0].successful


def test_the_grip_matches_sim_core_and_does_not_depend_on_the_wall_clock(ros, suite):
    reference = jamgrip_grip("analytic", "gripper_eps_free")
    forces = {}
    for rtf in (1.0, 0.0):
        assert set_params(ros, "/gripper/gripper_sim", max_real_time_factor=rtf)[0].successful
        r = run_cycle(ros)
        assert r.success, r.message
        forces[rtf] = holding_force(r)
    assert set_params(ros, "/gripper/gripper_sim", max_real_time_factor=1.0)[0].successful
    print(f"holding force: throttled 1x {forces[1.0]:.6f} N, unthrottled {forces[0.0]:.6f} N, "
          f"sim_core (jamgrip grip --fidelity analytic) {reference:.6f} N; tolerance 2 %")
    for f in forces.values():
        assert abs(f - reference) <= 0.02 * reference
    assert abs(forces[1.0] - forces[0.0]) <= 0.02 * forces[0.0]


def test_late_subscribers_get_the_latest_holding_force_and_phase(ros, suite):
    values = []
    for vacuum in (45000.0, 90000.0):
        assert set_params(ros, "/gripper/vacuum_controller", max_vacuum=vacuum)[0].successful
        r = run_cycle(ros)
        assert r.success
        values.append(holding_force(r))
    print("holding forces at 45 and 90 kPa:", values)
    assert values[0] < 0.6 * values[1]
    got, phase = [], []
    a = ros.create_subscription(Float64, "/gripper/force/holding_force", lambda m: got.append(m.data), LATCHED)
    b = ros.create_subscription(String, "/gripper/grip/phase", lambda m: phase.append(m.data), LATCHED)
    spin_until(ros, lambda: got and phase, 10.0, "the latched values")
    spin_for(ros, 0.5)
    print("late subscriber got holding_force", got, "phase", phase)
    assert got == [pytest.approx(values[1], rel=0.02)]  # the latest, once; not the stale one
    assert phase == ["done"]
    ros.destroy_subscription(a)
    ros.destroy_subscription(b)


def test_markers_reach_a_stock_subscriber_with_the_scene(ros, suite):
    assert set_params(ros, "/gripper/gripper_sim", marker_period=0.05)[0].successful
    msgs = []
    diag = []
    sub = ros.create_subscription(MarkerArray, "/gripper/sim/markers", lambda m: msgs.append(m), 10)
    dsub = ros.create_subscription(DiagnosticArray, "/diagnostics",
                                   lambda m: diag.append(m) if m.status[0].name == "/gripper/gripper_sim" else None, 10)
    spin_until(ros, lambda: len(diag) >= 1, 10.0, "diagnostics")

    def published():
        return int({kv.key: kv.value for kv in diag[-1].status[0].values}["markers_published"])

    spin_for(ros, 1.0)
    n0, k0 = published(), len(msgs)
    spin_for(ros, 6.0)
    n1, k1 = published(), len(msgs)
    assert set_params(ros, "/gripper/gripper_sim", marker_period=0.2)[0].successful
    ros.destroy_subscription(sub)
    ros.destroy_subscription(dsub)
    # The two counts are read at diagnostics times: allow the messages of one second of skew.
    delivered = (k1 - k0) / max(1, n1 - n0)
    print(f"sim/markers: published {n1 - n0}, received {k1 - k0} between two diagnostics ({delivered:.3f})")
    assert n1 - n0 > 50 and delivered >= 0.99 - 60 / (n1 - n0)
    by_stamp = {}
    for m in msgs:
        for mk in m.markers:
            s = (mk.header.stamp.sec, mk.header.stamp.nanosec)
            by_stamp.setdefault(s, []).append(mk)
    complete = 0
    for s, mks in by_stamp.items():
        tri = sum(len(mk.points) // 3 for mk in mks if mk.ns == "membrane" and mk.type == Marker.TRIANGLE_LIST)
        obj = [mk for mk in mks if mk.ns == "object" and mk.type == Marker.SPHERE]
        if tri == 1280 and obj:
            complete += 1
            assert obj[0].scale.x == pytest.approx(0.02) and mks[0].header.frame_id == "gripper"
    print(f"{complete} complete scenes of {len(by_stamp)} stamps (1280 membrane triangles + object)")
    assert complete >= 0.9 * len(by_stamp) - 2
    # The analytic fidelity has no particles (the continuum model).
    assert not any(mk.ns == "particles" for m in msgs for mk in m.markers)


def test_a_detected_failure_stops_the_run_is_reported_and_reset_recovers(ros, suite):
    diag = []
    dsub = ros.create_subscription(DiagnosticArray, "/diagnostics",
                                   lambda m: diag.append(m.status[0]) if m.status[0].name == "/gripper/gripper_sim" else None, 10)
    pub = ros.create_publisher(FluidPressure, "/gripper/vacuum/pressure", 10)
    spin_until(ros, lambda: pub.get_subscription_count() >= 3, 10.0, "the pressure readers")
    spin_for(ros, 3.5)  # past the asymmetric discovery gap (DESIGN.md section 4)
    run = get_client(ros, Trigger, "/gripper/grip_cycle/run")
    assert run.wait_for_service(timeout_sec=5)
    cycle = run.call_async(Trigger.Request())
    spin_for(ros, 0.3)
    # A broken pressure sensor: NaN, stamped far ahead so the lockstep takes it as the latest.
    bad = FluidPressure(fluid_pressure=float("nan"))
    bad.header.stamp.sec = 2_000_000_000
    sent = 0
    end = time.time() + 10.0
    while time.time() < end and not any(level(s) == 2 for s in diag):
        pub.publish(bad)  # again until it is seen: a sample in the discovery gap is lost
        sent += 1
        spin_for(ros, 0.05)
    print(f"NaN pressure samples sent until the failure was reported: {sent}")
    spin_until(ros, lambda: any(level(s) == 2 for s in diag), 1.0, "an ERROR on /diagnostics")
    print("diagnostics levels seen:", [level(s) for s in diag])
    err = [s for s in diag if level(s) == 2][0]
    print("diagnostics:", err.message)
    assert "non-finite" in err.message
    spin_until(ros, cycle.done, 15.0, "the running cycle's reply")
    print("running call:", cycle.result().message)
    assert not cycle.result().success and "gripper_sim failed" in cycle.result().message
    assert all(suite.alive().values())
    ros.destroy_publisher(pub)
    reset = get_client(ros, Trigger, "/gripper/sim/reset")
    r = call(ros, reset, Trigger.Request())
    print("sim/reset:", r.message)
    assert r.success and "cleared failure" in r.message
    r = run_cycle(ros)
    assert r.success and holding_force(r) > 10.0
    ros.destroy_subscription(dsub)


def test_namespaces_move_every_name_and_two_grippers_do_not_cross_talk(ros, start_suite):
    left = start_suite(ns="/left_gripper", remaps=["/clock:=/left_gripper/clock"],
                       params={"vacuum_controller": {"max_vacuum": 45000.0}})
    right = start_suite(ns="/right_gripper", remaps=["/clock:=/right_gripper/clock"])
    for ns in ("/left_gripper", "/right_gripper"):
        wait_for_nodes(ros, ns, NODES)
        for name in SERVICES:
            wait_for_service_listed(ros, f"{ns}/{name}")
    wanted = [f"{ns}/{name}" for ns in ("/left_gripper", "/right_gripper")
              for name in list(PUBLISHED) + list(SUBSCRIBED) if not name.startswith("/")]
    missing = lambda: [t for t in wanted if t not in dict(ros.get_topic_names_and_types())]
    spin_until(ros, lambda: not missing(), 20.0, lambda: f"every namespaced topic (missing {missing()})")
    phases = {"/left_gripper": [], "/right_gripper": []}
    subs = [ros.create_subscription(String, f"{ns}/grip/phase", lambda m, ns=ns: phases[ns].append(m.data), LATCHED)
            for ns in phases]
    spin_until(ros, lambda: all(phases.values()), 10.0, "both phases")
    l = holding_force(run_cycle(ros, "/left_gripper"))
    assert phases["/right_gripper"] == ["idle"], phases
    r = holding_force(run_cycle(ros, "/right_gripper"))
    print(f"left (45 kPa) {l:.4f} N, right (90 kPa) {r:.4f} N; phases seen {phases}")
    assert l == pytest.approx(r * 0.5, rel=0.02)
    for s in subs:
        ros.destroy_subscription(s)
    assert all(left.alive().values()) and all(right.alive().values())


def test_a_paused_start_holds_the_clock_at_zero_until_the_cycle_resumes_it(ros, start_suite):
    """gripper_sim's start_paused holds /clock at t = 0 (published again every second, for nodes
    that join during the pause) and grip_cycle's resume_sim starts it once the cycle's first
    commands are out: every run's cycle then starts at the same sim time."""
    ns = "/paused"
    start_suite(ns=ns, remaps=[f"/clock:={ns}/clock"],
                params={"gripper_sim": {"start_paused": "true"}, "grip_cycle": {"resume_sim": "true"}})
    wait_for_nodes(ros, ns, NODES)
    ticks = []
    sub = ros.create_subscription(Clock, f"{ns}/clock", lambda m: ticks.append(m.clock.sec + m.clock.nanosec * 1e-9), 1000)
    spin_for(ros, 3.5)
    held = list(ticks)
    print(f"{ns}/clock while paused: {len(held)} messages in 3.5 s, times {sorted(set(held))}")
    assert held and set(held) == {0.0}, held
    assert len(held) <= 6, f"{len(held)} held-clock messages in 3.5 s: it should repeat once a second"
    r = run_cycle(ros, ns)
    assert r.success, r.message
    assert "phases: fluidize@0.0000 " in r.message, r.message
    spin_for(ros, 0.5)
    ros.destroy_subscription(sub)
    print(f"{ns}/clock after the cycle: {len(ticks) - len(held)} ticks, up to t = {max(ticks):.4f} s")
    assert max(ticks) > 0.1


def test_a_lost_stage_trajectory_is_re_sent_and_one_never_acted_on_fails_the_cycle(ros, start_suite):
    """The suite without stage_controller, and an rclpy stand-in stage in its place that answers
    every clock tick with its joint state (the lockstep) and follows trajectories, but drops the
    ones it is told to: as a command lost in a fresh peer's discovery gap (DESIGN.md section 4)."""
    ns = "/lossy_stage"
    start_suite(ns=ns, nodes=[n for n in NODES if n != "stage_controller"], remaps=[f"/clock:={ns}/clock"])
    wait_for_nodes(ros, ns, [n for n in NODES if n != "stage_controller"])
    stage = {"z": -0.005, "v": 0.0, "now": 0.0, "plan": None, "drop": 0, "got": [], "dropped": 0}

    def on_trajectory(m):
        t0, p = secs(m.header.stamp), m.points[0]
        target, t1 = p.positions[0], secs(m.header.stamp) + secs(p.time_from_start)
        stage["got"].append((round(t0, 4), target))
        if abs(target - stage["z"]) > 1e-9 and stage["drop"] > 0:
            stage["drop"] -= 1
            stage["dropped"] += 1
            return
        stage["plan"] = (max(t0, stage["now"]), stage["z"], t1, target)

    def on_clock(m):
        t = secs(m.clock)
        stage["now"], stage["v"] = t, 0.0
        if stage["plan"]:
            t0, z0, t1, z1 = stage["plan"]
            if t >= t1:
                stage["z"], stage["plan"] = z1, None
            elif t > t0:
                stage["z"], stage["v"] = z0 + (z1 - z0) * (t - t0) / (t1 - t0), (z1 - z0) / (t1 - t0)
        js = JointState(name=["stage_z"], position=[stage["z"]], velocity=[stage["v"]], effort=[0.0])
        js.header.stamp, js.header.frame_id = m.clock, "gripper"
        joints.publish(js)

    def on_stop(req, res):
        stage["plan"] = None
        res.success, res.message = True, f"stopped at {stage['z']:.6f} m"
        return res

    joints = ros.create_publisher(JointState, f"{ns}/stage/joint_states", 100)
    subs = [ros.create_subscription(JointTrajectory, f"{ns}/stage/joint_trajectory", on_trajectory, 10),
            ros.create_subscription(Clock, f"{ns}/clock", on_clock, 10)]
    stop = ros.create_service(Trigger, f"{ns}/stage/stop", on_stop)
    spin_until(ros, lambda: joints.get_subscription_count() >= 2, 20.0, "gripper_sim and grip_cycle reading the stand-in")
    spin_until(ros, lambda: ros.count_publishers(f"{ns}/stage/joint_trajectory") >= 1, 20.0, "grip_cycle's trajectory writer")
    spin_for(ros, 3.5)  # past the asymmetric discovery gap, both ways
    immersion = 0.015

    def cycle(drop):
        spin_until(ros, lambda: stage["plan"] is None, 10.0, "the stand-in stage at rest")
        stage["drop"], stage["got"], stage["dropped"] = drop, [], 0
        r = run_cycle(ros, ns)
        sent = [t0 for t0, z in stage["got"] if z == immersion]
        print(f"  dropping {drop}: {stage['dropped']} dropped, immersion trajectories stamped {sent}")
        return r, sent

    lossy, sent = cycle(1)
    assert lossy.success, lossy.message
    # The re-send is stamped zero: the stage starts it on receipt, so it cannot be late.
    assert stage["dropped"] == 1 and len(sent) == 2 and sent[0] > 0.0 and sent[1] == 0.0, stage["got"]
    clean, sent = cycle(0)
    assert clean.success and len(sent) == 1, (clean.message, stage["got"])
    print(f"holding force with one trajectory re-sent {holding_force(lossy):.6f} N, none lost {holding_force(clean):.6f} N")
    assert holding_force(lossy) == pytest.approx(holding_force(clean), rel=0.02) and holding_force(clean) > 10.0
    never, sent = cycle(1000)
    assert not never.success and len(sent) == 6, (never.message, stage["got"])
    assert "stage/joint_trajectory" in never.message and "6 sends over 3.150 s" in never.message, never.message
    for s in subs:
        ros.destroy_subscription(s)
    ros.destroy_publisher(joints)
    ros.destroy_service(stop)


def test_a_trajectory_that_arrives_late_is_re_sent_to_start_on_receipt(ros, start_suite):
    """grip_cycle reads a clock 0.5 s behind the simulation's, as a loaded host's /clock
    subscriber can lag (measured with two CPU hogs: a trajectory stamped now + 5 ms reached the
    stage 160 ms past its stamp; CI once failed a cycle so). Every trajectory it stamps
    lead_time ahead then ends in the past for the stage, which refuses it, as
    joint_trajectory_controller would. The re-send is stamped zero (start on receipt): the
    stage takes it and the cycle completes with the holding force of an unlagged cycle."""
    ns, lag_ns = "/late_stage", 500_000_000
    others = [n for n in NODES if n != "grip_cycle"]
    start_suite(ns=ns, nodes=others, remaps=[f"/clock:={ns}/clock"])
    start_suite(ns=ns, nodes=["grip_cycle"], remaps=[f"/clock:={ns}/lagged_clock"])
    wait_for_nodes(ros, ns, NODES)
    lagged = ros.create_publisher(Clock, f"{ns}/lagged_clock", 10)

    def on_clock(m):
        t_ns = m.clock.sec * 1_000_000_000 + m.clock.nanosec - lag_ns  # exact: no rounding
        if t_ns > 0:
            out = Clock()
            out.clock.sec, out.clock.nanosec = divmod(t_ns, 1_000_000_000)
            lagged.publish(out)

    stamps, stage_z = [], []
    subs = [ros.create_subscription(Clock, f"{ns}/clock", on_clock, 10),
            ros.create_subscription(JointTrajectory, f"{ns}/stage/joint_trajectory",
                                    lambda m: stamps.append((round(secs(m.header.stamp), 4), m.points[0].positions[0])), 10),
            ros.create_subscription(JointState, f"{ns}/stage/joint_states", lambda m: stage_z.append(m.position[0]), 100)]
    spin_until(ros, lambda: lagged.get_subscription_count() >= 1, 20.0, "grip_cycle reading the lagged clock")
    spin_for(ros, 3.5)  # past the asymmetric discovery gap, both ways
    r = run_cycle(ros, ns)
    immersion = [t for t, z in stamps if z == 0.015]
    pull = [t for t, z in stamps if z == 0.015 - 0.03]
    print(f"  trajectory stamps (s, target m): {stamps}")
    assert r.success, r.message
    # The first send of each move is stamped ahead and refused; every re-send is stamped zero
    # (one is enough here; a starved host may need a second before the stage is seen moving).
    for sends in (immersion, pull):
        assert len(sends) >= 2 and sends[0] > 0.0 and all(t == 0.0 for t in sends[1:]), stamps
    assert holding_force(r) == pytest.approx(13.947, rel=0.02), r.message
    # The return to the start after the cycle is stamped zero too: stamped ahead, it would be
    # refused as late and leave the stage at the pull's end (-0.015 m).
    assert stamps[-1] == (0.0, -0.005), stamps
    spin_until(ros, lambda: stage_z and abs(stage_z[-1] + 0.005) < 1e-6, 10.0, "the stage back at the start, -0.005 m")
    print(f"  stage after the cycle: {stage_z[-1]:.6f} m")
    for s in subs:
        ros.destroy_subscription(s)
    ros.destroy_publisher(lagged)


def test_the_force_estimator_filters_detects_contact_and_reports_a_release(ros, start_suite):
    start_suite(ns="/bench_fe", nodes=["force_estimator"], params={"force_estimator": {"use_sim_time": "false"}})
    wait_for_nodes(ros, "/bench_fe", ["force_estimator"])
    est, contact, held = [], [], []
    subs = [
        ros.create_subscription(WrenchStamped, "/bench_fe/force/estimate", lambda m: est.append(m.wrench.force.z), 100),
        ros.create_subscription(Bool, "/bench_fe/force/contact", lambda m: contact.append(m.data), 100),
        ros.create_subscription(Float64, "/bench_fe/force/holding_force", lambda m: held.append(m.data), LATCHED),
    ]
    pub = ros.create_publisher(WrenchStamped, "/bench_fe/load_cell/wrench", 100)
    spin_until(ros, lambda: pub.get_subscription_count() > 0, 10.0, "force_estimator to match")
    spin_for(ros, 3.5)  # the discovery gap
    t0 = time.time()

    def send(fz, seconds):
        end = time.time() + seconds
        while time.time() < end:
            m = WrenchStamped()
            t = time.time() - t0 + 1.0
            m.header.stamp.sec, m.header.stamp.nanosec = int(t), int((t % 1) * 1e9)
            m.wrench.force.z = fz
            pub.publish(m)
            spin_for(ros, 0.002)

    send(0.0, 0.3)
    send(-2.0, 0.5)   # a 2 N pull
    pulled = min(est)
    send(0.0, 0.5)    # released
    spin_until(ros, lambda: held, 5.0, "force/holding_force")
    print(f"estimate during the pull {pulled:.4f} N, contact seen {True in contact} then {contact[-1]}, holding force {held}")
    assert pulled == pytest.approx(-2.0, abs=0.01)
    assert True in contact and contact[-1] is False
    assert held[-1] == pytest.approx(2.0, abs=0.01)
    for s in subs:
        ros.destroy_subscription(s)
    ros.destroy_publisher(pub)


def test_the_stage_stops_on_the_force_limit_and_reports_it(ros, start_suite):
    start_suite(ns="/bench_st", nodes=["stage_controller"],
                params={"stage_controller": {"use_sim_time": "false", "max_velocity": 0.01, "force_limit": 5.0}})
    wait_for_nodes(ros, "/bench_st", ["stage_controller"])
    states, diags = [], []
    subs = [
        ros.create_subscription(JointState, "/bench_st/stage/joint_states", lambda m: states.append(m), 100),
        ros.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diags.append(m.status[0]), 10),
    ]
    cmd = ros.create_publisher(Float64, "/bench_st/stage/command", 10)
    load = ros.create_publisher(WrenchStamped, "/bench_st/load_cell/wrench", 10)
    spin_until(ros, lambda: cmd.get_subscription_count() > 0 and load.get_subscription_count() > 0, 10.0, "matching")
    spin_for(ros, 3.5)
    cmd.publish(Float64(data=0.03))  # 35 mm at 10 mm/s: 3.5 s
    spin_until(ros, lambda: states and states[-1].velocity[0] > 0.005, 5.0, "the stage moving")
    w = WrenchStamped()
    w.wrench.force.z = -8.0
    for _ in range(20):
        load.publish(w)
        spin_for(ros, 0.02)
    spin_until(ros, lambda: any("safety stop" in d.message for d in diags), 5.0, "the safety stop on /diagnostics")
    z = states[-1].position[0]
    spin_for(ros, 0.5)
    stop = [d for d in diags if "safety stop" in d.message][0]
    print("safety stop:", stop.message, "level", level(stop), "; position held", z, states[-1].position[0])
    assert level(stop) == 2 and states[-1].position[0] == z and states[-1].velocity[0] == 0.0
    assert z < 0.03
    for s in subs:
        ros.destroy_subscription(s)


def test_a_node_can_be_renamed(ros, start_suite):
    start_suite(ns="/gripper2", nodes=["vacuum_controller"], remaps=["__node:=pump"])
    wait_for_nodes(ros, "/gripper2", ["pump"])
    wait_for_service_listed(ros, "/gripper2/pump/get_parameters")
    values = get_params(ros, "/gripper2/pump", ["max_vacuum"])
    assert values[0].double_value == 90000.0


def test_a_node_stopped_with_sigint_releases_its_peers_at_once(ros, start_suite):
    # A stopped node must tell its peers that its readers are gone. If it does not, they stay
    # matched for its lease (50 s), and the simulation's reliable writers (/clock and the load
    # cell at 1 kHz) fill their windows of unacknowledged samples in about 8 s, after which
    # every write waits 100 ms: the clock all but stops (measured: 0 Hz from 8.5 s after a
    # SIGKILL, which cannot tell anyone).
    ns = "/sigint"
    remap = [f"/clock:={ns}/clock"]
    # The simulation runs without controllers, so no lockstep round trips hold its clock back:
    # it ticks at its real-time 1 kHz (the analytic plant costs nothing). With the two controllers
    # a slow CI host once reached 182 Hz, at which a stale window fills in 45 s, too close to
    # the 50 s lease that drops a stale reader anyway for a stall to show.
    start_suite(ns=ns, nodes=["gripper_sim"], remaps=remap)
    estimator = start_suite(ns=ns, nodes=["force_estimator"], remaps=remap)
    wait_for_nodes(ros, ns, ["gripper_sim", "force_estimator"])
    ticks = []
    sub = ros.create_subscription(Clock, f"{ns}/clock", lambda m: ticks.append(time.monotonic()), 1000)

    def rate_between(t0, t1):
        return sum(1 for t in ticks if t0 <= t < t1) / (t1 - t0)

    spin_for(ros, 3.0)
    t0 = time.monotonic()
    spin_for(ros, 2.0)
    before = rate_between(t0, time.monotonic())
    # A stale reader leaves 8192 samples per reliable writer unacknowledged, filling at the
    # clock's rate, and then stalls every write until the 50 s lease drops it. The watch covers
    # the fill with a margin and ends before the lease, or a stall could not show.
    fill = 8192 / max(before, 1.0)
    lease = 50.0
    if fill + 4.0 > lease - 2.0:
        pytest.skip(f"{ns}/clock runs at {before:.0f} Hz: a stale window would fill in {fill:.0f} s, "
                    f"when the {lease:.0f} s lease has all but dropped the reader, so no stall could show")
    watch = min(lease - 2.0, max(12.0, 1.5 * fill))
    p, _ = estimator.procs["force_estimator"]
    p.send_signal(signal.SIGINT)
    stopped = time.monotonic()
    assert p.wait(timeout=10) == 0
    spin_for(ros, watch - (time.monotonic() - stopped))
    ros.destroy_subscription(sub)
    # The slowest 2 s window from the stop to the end of the watch. A stall allows at most
    # 10 Hz (one write per 100 ms; measured with SIGKILL instead: 1000 Hz, then 188 Hz in the
    # second the window filled, 8.2 s after the kill, and 0 Hz on). The host's drift (up to
    # 2x within minutes) and its hiccups stay far above that.
    starts = [stopped + 0.5 * k for k in range(int((watch - 2.0) / 0.5) + 1)]
    slowest, at = min((rate_between(a, a + 2.0), a - stopped) for a in starts)
    after = rate_between(stopped + watch - 2.0, stopped + watch)
    print(f"{ns}/clock: {before:.0f} Hz before; after the force estimator stopped, {after:.0f} Hz at "
          f"{watch:.0f} s and {slowest:.0f} Hz in the slowest 2 s window (from {at:.1f} s); a stale "
          f"window would fill in {fill:.1f} s and hold the clock at 10 Hz or less from then on")
    assert slowest > 30, (f"{slowest:.0f} Hz in the 2 s from {at:.1f} s after the stop, against {before:.0f} Hz "
                          f"before: the writers stall")
