//! `stage_controller`: the linear stage carrying the object ([`nodes::stage::Stage`]).
//! Publishes `stage/joint_states` (joint `stage_z`: m, m/s, and the load as effort, N) on every
//! clock tick; follows `stage/command` (std_msgs/Float64: a target, by a trapezoidal profile) and
//! `stage/joint_trajectory` (positions at `time_from_start` after the header stamp, in the
//! clock's time); `stage/stop` and `stage/home` (Trigger). Commands beyond the soft limits or
//! the velocity limit are refused whole, logged on /rosout and change nothing. The load cell
//! (`load_cell/wrench`) feeds the force limit: above it a moving stage stops at once (a safety
//! stop, logged as an error and published on /diagnostics).

use std::sync::{Arc, Mutex};
use std::time::Duration;

use msgs::diagnostic_msgs::DiagnosticArray;
use msgs::geometry_msgs::WrenchStamped;
use msgs::sensor_msgs::JointState;
use msgs::std_msgs::Float64;
use msgs::std_srvs::Trigger;
use msgs::trajectory_msgs::JointTrajectory;
use nodes::params::{Kind, ParamSpec, Values};
use nodes::ros::{
    diagnostic, header, on_message, serve, trigger_response, LogLevel, NodeBuilder, Ticker,
};
use nodes::stage::{Stage, StageLimits};
use nodes::{qos, NodeError};

/// The joint's name in JointState and JointTrajectory.
const JOINT: &str = "stage_z";

fn specs() -> Vec<ParamSpec> {
    vec![
        ParamSpec::double("max_velocity", 0.2, Kind::positive_up_to(0.0, 1.0), "Speed limit, m/s"),
        ParamSpec::double(
            "max_acceleration",
            5.0,
            Kind::positive_up_to(0.0, 100.0),
            "Acceleration of the trapezoidal profiles, m/s^2",
        ),
        ParamSpec::double("min_position", -0.05, Kind::closed(-1.0, 1.0), "Lower soft limit of stage_z, m"),
        ParamSpec::double("max_position", 0.04, Kind::closed(-1.0, 1.0), "Upper soft limit of stage_z, m"),
        ParamSpec::double(
            "force_limit",
            50.0,
            Kind::positive_up_to(0.0, 1000.0),
            "Load (|force_z| at the load cell) that stops a moving stage, N",
        ),
        ParamSpec::double(
            "home_position",
            -0.005,
            Kind::closed(-1.0, 1.0),
            "Where stage/home goes and the stage starts, m (the object's top below the gripper's lowest point)",
        ),
    ]
}

fn cross_check(v: &Values) -> Result<(), String> {
    let (lo, hi, home) = (
        v.f64("min_position"),
        v.f64("max_position"),
        v.f64("home_position"),
    );
    if lo >= hi {
        return Err(format!(
            "min_position ({lo} m) must be below max_position ({hi} m)"
        ));
    }
    if home < lo || home > hi {
        return Err(format!(
            "home_position ({home} m) must lie in [min_position, max_position] = [{lo}, {hi}] m"
        ));
    }
    Ok(())
}

fn limits(v: &Values) -> StageLimits {
    StageLimits {
        max_velocity: v.f64("max_velocity"),
        max_acceleration: v.f64("max_acceleration"),
        min_position: v.f64("min_position"),
        max_position: v.f64("max_position"),
        force_limit: v.f64("force_limit"),
    }
}

fn main() {
    nodes::run_node(2, run())
}

async fn run() -> Result<(), NodeError> {
    let mut b = NodeBuilder::new("stage_controller", specs(), Some(Box::new(cross_check)))?;
    let joint_pub = b.publisher::<JointState>("stage/joint_states", qos::stream())?;
    let diag_pub = Arc::new(b.publisher::<DiagnosticArray>("/diagnostics", qos::status())?);
    let command_sub = b.subscription::<Float64>("stage/command", qos::command())?;
    let trajectory_sub =
        b.subscription::<JointTrajectory>("stage/joint_trajectory", qos::command())?;
    let wrench_sub = b.subscription::<WrenchStamped>("load_cell/wrench", qos::stream())?;
    let stop_srv = b.server::<Trigger>("stage/stop")?;
    let home_srv = b.server::<Trigger>("stage/home")?;
    let node = b.start()?;
    let v = node.params.values();
    let stage = Arc::new(Mutex::new(Stage::new(
        limits(&v),
        v.f64("home_position"),
        node.now(),
    )));
    let load = Arc::new(Mutex::new(0.0f64));

    {
        let (stage, node) = (stage.clone(), node.clone());
        on_message(command_sub, move |m: Float64| {
            let r = stage.lock().unwrap().command_target(m.data, node.now());
            match r {
                Ok(()) => node.log(LogLevel::Info, &format!("moving to {} m", m.data)),
                Err(why) => node.log(LogLevel::Warn, &format!("refused: {why}")),
            }
        });
    }
    {
        let (stage, node) = (stage.clone(), node.clone());
        on_message(trajectory_sub, move |m: JointTrajectory| {
            let now = node.now();
            let r = (|| {
                let j = m
                    .joint_names
                    .iter()
                    .position(|n| n == JOINT)
                    .ok_or_else(|| format!("joint_names {:?} has no '{JOINT}'", m.joint_names))?;
                let points: Vec<(f64, f64)> = m
                    .points
                    .iter()
                    .enumerate()
                    .map(|(k, p)| {
                        p.positions
                            .get(j)
                            .map(|z| (p.time_from_start.seconds(), *z))
                            .ok_or_else(|| format!("points[{k}] has no position for '{JOINT}'"))
                    })
                    .collect::<Result<_, String>>()?;
                stage
                    .lock()
                    .unwrap()
                    .command_trajectory(m.header.stamp.seconds(), &points, now)
                    .map(|()| points.len())
            })();
            match r {
                Ok(n) => node.log(
                    LogLevel::Info,
                    &format!(
                        "trajectory of {n} points from t = {:.4} s",
                        m.header.stamp.seconds()
                    ),
                ),
                Err(why) => node.log(
                    LogLevel::Warn,
                    &format!("refused stage/joint_trajectory: {why}"),
                ),
            }
        });
    }
    {
        let (stage, node, load, diag_pub) =
            (stage.clone(), node.clone(), load.clone(), diag_pub.clone());
        on_message(wrench_sub, move |m: WrenchStamped| {
            let f = m.wrench.force.z;
            if !f.is_finite() {
                return;
            }
            *load.lock().unwrap() = f;
            let stop = stage.lock().unwrap().check_force(f, node.now());
            if let Some(why) = stop {
                node.log(LogLevel::Error, &why);
                let _ = diag_pub.publish(diagnostic(&node.stamp(), &node.fqn, 2, &why, &[]));
            }
        });
    }
    {
        let (stage, node) = (stage.clone(), node.clone());
        serve(stop_srv, move |_| {
            let mut s = stage.lock().unwrap();
            let was_busy = s.busy();
            s.stop(node.now());
            let msg = format!(
                "stopped at {:.6} m{}",
                s.position,
                if was_busy { "" } else { " (was not moving)" }
            );
            std::future::ready(trigger_response(true, msg))
        });
    }
    {
        let (stage, node) = (stage.clone(), node.clone());
        serve(home_srv, move |_| {
            let home = node.params.values().f64("home_position");
            let r = stage.lock().unwrap().command_target(home, node.now());
            std::future::ready(match r {
                Ok(()) => trigger_response(true, format!("homing to {home} m")),
                Err(why) => trigger_response(false, why),
            })
        });
    }
    {
        let (stage, node) = (stage.clone(), node.clone());
        let mut changes = node.params.subscribe();
        tokio::spawn(async move {
            while changes.changed().await.is_ok() {
                let l = limits(&node.params.values());
                let mut s = stage.lock().unwrap();
                s.advance(node.now());
                s.limits = l;
            }
        });
    }
    node.log(LogLevel::Info, "stage_controller ready");
    let mut ticker = Ticker::new(&node, Duration::from_millis(1));
    loop {
        let stamp = ticker.tick().await;
        let (z, v) = {
            let mut s = stage.lock().unwrap();
            s.advance(stamp.seconds());
            (s.position, s.velocity)
        };
        let msg = JointState {
            header: header(&stamp, "gripper"),
            name: vec![JOINT.to_string()],
            position: vec![z],
            velocity: vec![v],
            effort: vec![*load.lock().unwrap()],
        };
        if let Err(e) = joint_pub.publish(msg) {
            nodes::eprint_line!("stage/joint_states: {e:?}");
        }
    }
}
