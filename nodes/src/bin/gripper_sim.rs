//! `gripper_sim`: the simulation and the suite's clock.
//!
//! It runs the scene and fidelity of its parameters ([`nodes::plant::Plant`]) one control period
//! (`control_period`, at every fidelity) at a time and owns `/clock`. Each period from t, in
//! lockstep with the controllers (`/clock` = t is out already):
//!
//! 1. wait (at most `lockstep_timeout` of wall time) for `stage/joint_states` and
//!    `vacuum/pressure` stamped t from every controller that has spoken before (they answer each
//!    clock tick with their state at that time);
//! 2. publish `/clock` = t + period, so the controllers work out their state there while
//! 3. the plant advances from t to t + period with the stage state and pressure of t;
//! 4. publish `load_cell/wrench` stamped t + period; markers and diagnostics at their rates;
//! 5. throttle to `max_real_time_factor` (0: as fast as it goes).
//!
//! Step 2 before 3 overlaps the controllers' answers with the plant's stepping: the exchange
//! (DDS round trips to two nodes) costs about 0.5 ms, two thirds of a 1 ms `coarse` DEM period,
//! and in series the two kept the interactive level below real time (measured at 1 ms: 0.71-0.84
//! x in series, 0.89-1.17 x pipelined). The inputs of a period are still those
//! stamped at its start; the controllers only see the wrench of t + period after they have
//! answered that tick (a sensor one period late, as on hardware).
//!
//! The result of a run therefore depends on sim time only, not on how fast the machine is.
//! An overlap beyond the contact law's valid range is flagged, not stopped (as in `jamgrip`): the
//! diagnostics turn WARN ("invalid regime", `valid: false`) until `sim/reset`.
//! A detected failure (non-finite input or state, self-intersection) stops the
//! run (the clock stops), is published on `/diagnostics` as an ERROR, and waits for `sim/reset`,
//! which rebuilds the plant from the current parameters (`scene`, `fidelity`, `seed` take effect
//! there). `sim/pause` (SetBool) stops and resumes the clock; with `start_paused` the clock
//! holds at t = 0 from the start (the first tick is out, so the controllers answer it) until
//! the first `sim/pause false`.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use msgs::builtin_interfaces::Time;
use msgs::diagnostic_msgs::DiagnosticArray;
use msgs::geometry_msgs::{Vector3, Wrench, WrenchStamped};
use msgs::rosgraph_msgs::Clock;
use msgs::sensor_msgs::{FluidPressure, JointState};
use msgs::std_srvs::{SetBool, SetBoolResponse, Trigger};
use msgs::visualization_msgs::MarkerArray;
use nodes::markers::scene_markers;
use nodes::params::{Kind, ParamSpec, Values};
use nodes::plant::{load_scene, Plant};
use nodes::ros::{
    diagnostic, header, on_message, serve, trigger_response, LogLevel, NodeBuilder, RosNode,
};
use nodes::{qos, NodeError};
use sim_core::grip::Fidelity;

const FRAME: &str = "gripper";

fn specs() -> Vec<ParamSpec> {
    vec![
        ParamSpec::string(
            "scene",
            "gripper_eps_free",
            &[],
            "Gripper scene: a name in params/ (gripper_eps_free, gripper_glass_free, gripper_sweep_free) or a YAML path; applied at sim/reset",
        ),
        ParamSpec::string(
            "fidelity",
            nodes::plant::SCENE_DEFAULT_FIDELITY,
            &["default", "analytic", "coarse", "medium", "full"],
            "Model level (default: the scene's default_fidelity, the cheapest within its error bound; analytic: continuum Eq. 8; coarse: interactive DEM; medium; full: the paper's resolution); applied at sim/reset",
        ),
        ParamSpec::double(
            "max_real_time_factor",
            1.0,
            Kind::closed(0.0, 1000.0),
            "Most sim seconds per wall second (0: unthrottled)",
        ),
        ParamSpec::integer("seed", 1, 0, i64::from(u32::MAX), "Seed of the packing; applied at sim/reset"),
        ParamSpec::double(
            "control_period",
            0.0,
            Kind::closed(0.0, 0.01),
            "Sim time between clock ticks (lockstep exchanges with the controllers), s (0: by fidelity, 2 ms at coarse, whose DEM the 1 kHz exchanges' DDS load kept below real time, else 1 ms)",
        ),
        ParamSpec::double(
            "ambient_pressure",
            101325.0,
            Kind::closed(50e3, 120e3),
            "Ambient pressure: the pressure difference is ambient minus vacuum/pressure, Pa",
        ),
        ParamSpec::double(
            "marker_period",
            0.2,
            Kind::positive_up_to(0.0, 60.0),
            "Wall time between sim/markers, s",
        ),
        ParamSpec::double(
            "lockstep_timeout",
            1.0,
            Kind::closed(0.0, 60.0),
            "Longest wall wait for a controller's answer to a clock tick before stepping on, s",
        ),
        ParamSpec::integer(
            "threads",
            0,
            0,
            64,
            "Threads of the DEM force loop (0: by fidelity, 1 at coarse, whose 145 spheres ran slower on 2, else 2); applied at sim/reset",
        ),
        ParamSpec::boolean(
            "start_paused",
            false,
            "Start with the clock held at t = 0 (the held time published once a second, so the controllers answer it) until sim/pause false, which grip_cycle sends with resume_sim: a cycle then starts at the same sim time and from the same plant state every run",
        )
        .read_only(),
        ParamSpec::optional_string(
            "packing_dir",
            "Directory of packing files and settled fills (jamgrip grip's --packing and --settled files): the DEM fidelities start from the settled fill kept there for the scene and thread count, else settle the packing kept there (packed and written if missing) and keep the settled fill (at full fidelity packing takes minutes, settling 1.5-4.5 minutes); created if missing; empty: pack and settle at every reset; applied at sim/reset",
        ),
    ]
}

/// How often a paused clock publishes the time it holds.
const HELD_CLOCK_PERIOD: Duration = Duration::from_secs(1);

/// The start of the WARN message while the run is outside the contact law's valid range.
const INVALID_REGIME: &str = "invalid regime (results not valid)";

fn cross_check(v: &Values) -> Result<(), String> {
    let dir = std::path::PathBuf::from(v.string("packing_dir"));
    if dir.exists() && !dir.is_dir() {
        return Err(format!(
            "packing_dir: `{}` is not a directory (give a directory, created at the first reset if missing, or empty to pack at every reset)",
            dir.display()
        ));
    }
    load_scene(&v.string("scene"), v.i64("seed") as u64).map(|_| ())
}

/// The latest input from a controller, with its stamp (ns).
#[derive(Debug, Clone, Copy, Default)]
struct Input {
    stamp_ns: Option<u64>,
    a: f64,
    b: f64,
}

fn ns(t: &Time) -> u64 {
    t.sec.max(0) as u64 * 1_000_000_000 + t.nanosec as u64
}

fn stamp(t_ns: u64) -> Time {
    Time {
        sec: (t_ns / 1_000_000_000) as i32,
        nanosec: (t_ns % 1_000_000_000) as u32,
    }
}

struct Sim {
    plant: Option<Plant>,
    fidelity: Fidelity,
    scene: String,
    failure: Option<String>,
    paused: bool,
    building: bool,
    /// Diagnostics accumulators.
    periods: u64,
    steps: u64,
    late_inputs: u64,
    markers_published: u64,
    last: Option<nodes::plant::Output>,
    /// Publish diagnostics at the next turn of the loop (after a reset).
    diagnostics_due: bool,
}

/// The control period at `control_period: 0`, s: 1 kHz, the rate of the suite's controllers.
const DEFAULT_CONTROL_PERIOD: f64 = 1e-3;

/// The control period of the interactive `coarse` level at `control_period: 0`, s. Each
/// period's exchange is about ten DDS samples between five processes; at 1 kHz their load took
/// the second core and the coarse plant ran at 0.8-1.2 x real time, at 500 Hz at 1.0-1.4 x
/// (1 s windows, unthrottled, idle before and after a grip cycle). At 0.1 m/s the stage moves
/// 0.2 mm in a period, which the plant follows at its measured velocity.
const COARSE_CONTROL_PERIOD: f64 = 2e-3;

fn main() {
    nodes::run_node(2, run())
}

/// The plant of the current parameters, its fidelity, its scene, and where its packing came
/// from (with `packing_dir`).
fn build_plant(v: &Values) -> Result<(Plant, Fidelity, String, Option<String>), String> {
    let scene = v.string("scene");
    let spec = load_scene(&scene, v.i64("seed") as u64)?;
    let fidelity = nodes::plant::resolve_fidelity(&v.string("fidelity"), &spec)?;
    let threads = match v.i64("threads") {
        0 if fidelity == Fidelity::Coarse => 1,
        0 => 2,
        n => n as usize,
    };
    let dir = v.string("packing_dir");
    let dir = (!dir.is_empty()).then(|| std::path::PathBuf::from(dir));
    let (plant, packing) = Plant::build(&spec, fidelity, threads, dir.as_deref())?;
    Ok((plant, fidelity, scene, packing))
}

async fn run() -> Result<(), NodeError> {
    let mut b = NodeBuilder::new("gripper_sim", specs(), Some(Box::new(cross_check)))?;
    let clock_pub = b.publisher::<Clock>("/clock", qos::clock())?;
    let wrench_pub = b.publisher::<WrenchStamped>("load_cell/wrench", qos::stream())?;
    let marker_pub = Arc::new(b.publisher::<MarkerArray>("sim/markers", qos::status())?);
    let diag_pub = Arc::new(b.publisher::<DiagnosticArray>("/diagnostics", qos::status())?);
    let pressure_sub = b.subscription::<FluidPressure>("vacuum/pressure", qos::stream())?;
    let joint_sub = b.subscription::<JointState>("stage/joint_states", qos::stream())?;
    let reset_srv = b.server::<Trigger>("sim/reset")?;
    let pause_srv = b.server::<SetBool>("sim/pause")?;
    let node = b.start()?;

    let sim = Arc::new(Mutex::new(Sim {
        plant: None,
        fidelity: Fidelity::Analytic,
        scene: String::new(),
        failure: None,
        paused: node.params.values().bool("start_paused"),
        building: true,
        periods: 0,
        steps: 0,
        late_inputs: 0,
        markers_published: 0,
        last: None,
        diagnostics_due: false,
    }));
    let (input_tx, input_rx) = tokio::sync::watch::channel((Input::default(), Input::default()));
    let input_tx = Arc::new(input_tx);
    {
        let tx = input_tx.clone();
        on_message(joint_sub, move |m: JointState| {
            let Some(j) = m.name.iter().position(|n| n == "stage_z") else {
                return;
            };
            let z = m.position.get(j).copied().unwrap_or(f64::NAN);
            let v = m.velocity.get(j).copied().unwrap_or(0.0);
            tx.send_modify(|(stage, _)| {
                *stage = Input {
                    stamp_ns: Some(ns(&m.header.stamp)),
                    a: z,
                    b: v,
                }
            });
        });
    }
    {
        let tx = input_tx.clone();
        on_message(pressure_sub, move |m: FluidPressure| {
            tx.send_modify(|(_, p)| {
                *p = Input {
                    stamp_ns: Some(ns(&m.header.stamp)),
                    a: m.fluid_pressure,
                    b: 0.0,
                }
            });
        });
    }

    // The first plant.
    let first = {
        let v = node.params.values();
        tokio::task::spawn_blocking(move || build_plant(&v))
            .await
            .unwrap()
    };
    match first {
        Ok((plant, fidelity, scene, packing)) => {
            if let Some(p) = packing {
                node.log(LogLevel::Info, &p);
            }
            let mut s = sim.lock().unwrap();
            s.plant = Some(plant);
            s.fidelity = fidelity;
            s.scene = scene;
            s.building = false;
        }
        Err(e) => return Err(NodeError::Scene(e)),
    }

    // sim/reset: rebuild from the current parameters; a failed rebuild keeps the old plant.
    // The inputs held are marked stale (a bad sample that failed the run must not fail the next
    // one): the lockstep waits for fresh ones from the controllers that have spoken.
    {
        let (sim, node, inputs) = (sim.clone(), node.clone(), input_tx.clone());
        serve(reset_srv, move |_| {
            let (sim, node, inputs) = (sim.clone(), node.clone(), inputs.clone());
            async move {
                {
                    let mut s = sim.lock().unwrap();
                    if s.building {
                        return trigger_response(false, "a reset is already rebuilding the plant");
                    }
                    s.building = true;
                }
                let v = node.params.values();
                let built = tokio::task::spawn_blocking(move || build_plant(&v))
                    .await
                    .unwrap();
                let mut s = sim.lock().unwrap();
                s.building = false;
                match built {
                    Ok((plant, fidelity, scene, packing)) => {
                        if let Some(p) = &packing {
                            node.log(LogLevel::Info, p);
                        }
                        let had = s.failure.take();
                        inputs.send_modify(|(stage, pressure)| {
                            for i in [stage, pressure] {
                                if i.stamp_ns.is_some() {
                                    i.stamp_ns = Some(0);
                                }
                            }
                        });
                        s.plant = Some(plant);
                        s.fidelity = fidelity;
                        s.scene = scene.clone();
                        s.diagnostics_due = true;
                        let msg = format!(
                            "reset: scene {scene} at fidelity {}{}{}",
                            fidelity.name(),
                            packing.map(|p| format!("; {p}")).unwrap_or_default(),
                            had.map(|f| format!(" (cleared failure: {f})"))
                                .unwrap_or_default()
                        );
                        node.log(LogLevel::Info, &msg);
                        trigger_response(true, msg)
                    }
                    Err(e) => {
                        trigger_response(false, format!("reset refused, plant unchanged: {e}"))
                    }
                }
            }
        });
    }
    {
        let sim = sim.clone();
        serve(pause_srv, move |req| {
            let mut s = sim.lock().unwrap();
            let was = s.paused;
            s.paused = req.data;
            std::future::ready(SetBoolResponse {
                success: true,
                message: format!(
                    "{} (was {})",
                    if req.data { "paused" } else { "running" },
                    if was { "paused" } else { "running" }
                ),
            })
        });
    }

    node.log(LogLevel::Info, "gripper_sim ready");
    let mut t_ns: u64 = 0;
    let mut wall_origin = (
        Instant::now(),
        0u64,
        node.params.values().f64("max_real_time_factor"),
    );
    let mut last_markers = Instant::now() - Duration::from_secs(3600);
    let mut last_diag = Instant::now();
    let mut diag_mark = (Instant::now(), 0u64, 0u64, 0u64);
    let mut input_rx = input_rx;
    let mut reported_failure = false;
    // Whether `/clock` = t is out at the top of the loop: every tick but the first goes out
    // with the period before it; the first goes out once the first plant is built.
    let mut ticked = false;
    let mut last_held = Instant::now();
    loop {
        let v = node.params.values();
        let (paused, failed, fidelity_now) = {
            let s = sim.lock().unwrap();
            (s.paused || s.building, s.failure.clone(), s.fidelity)
        };
        if last_diag.elapsed() >= Duration::from_secs(1) || (failed.is_some() && !reported_failure)
        {
            publish_diagnostics(&node, &diag_pub, &sim, t_ns, &mut diag_mark);
            last_diag = Instant::now();
            reported_failure = failed.is_some();
        }
        // The first tick goes out even when paused (start_paused), so the controllers answer it
        // and a cycle can be set up at t = 0 before the clock runs. While paused the held time
        // goes out again every second (as Gazebo's paused clock does), for nodes that join
        // during the pause: /clock is volatile, and a controller that never saw a tick never
        // answers one.
        if !ticked || (paused && failed.is_none() && last_held.elapsed() >= HELD_CLOCK_PERIOD) {
            let _ = clock_pub.publish(Clock { clock: stamp(t_ns) });
            ticked = true;
            last_held = Instant::now();
        }
        if paused || failed.is_some() {
            tokio::time::sleep(Duration::from_millis(20)).await;
            wall_origin = (Instant::now(), t_ns, v.f64("max_real_time_factor"));
            continue;
        }
        reported_failure = false;

        // Lockstep: inputs stamped t from every controller that has spoken.
        let timeout = Duration::from_secs_f64(v.f64("lockstep_timeout"));
        let ready = |(st, p): &(Input, Input)| {
            st.stamp_ns.is_none_or(|s| s >= t_ns) && p.stamp_ns.is_none_or(|s| s >= t_ns)
        };
        if tokio::time::timeout(timeout, input_rx.wait_for(ready))
            .await
            .is_err()
        {
            sim.lock().unwrap().late_inputs += 1;
        }
        let (stage, pressure) = *input_rx.borrow();
        let z = if stage.stamp_ns.is_some() {
            stage.a
        } else {
            -0.005
        };
        let vz = if stage.stamp_ns.is_some() {
            stage.b
        } else {
            0.0
        };
        let dp = if pressure.stamp_ns.is_some() {
            v.f64("ambient_pressure") - pressure.a
        } else {
            0.0
        };

        let requested = match v.f64("control_period") {
            p if p > 0.0 => p,
            _ if fidelity_now == Fidelity::Coarse => COARSE_CONTROL_PERIOD,
            _ => DEFAULT_CONTROL_PERIOD,
        };
        let (out, period_ns) = {
            let mut s = sim.lock().unwrap();
            let plant = s.plant.as_mut().expect("built");
            let period = plant.period(requested);
            let period_ns = ((period * 1e9).round() as u64).max(1);
            let _ = clock_pub.publish(Clock {
                clock: stamp(t_ns + period_ns),
            });
            ticked = true;
            let out = tokio::task::block_in_place(|| plant.advance(z, vz, dp, period));
            match out {
                Ok(o) => {
                    s.periods += 1;
                    s.steps += o.steps;
                    s.last = Some(o);
                    (Some(o), period_ns)
                }
                Err(e) => {
                    let msg = format!("run stopped at t = {:.4} s: {e}", t_ns as f64 * 1e-9);
                    s.failure = Some(msg.clone());
                    drop(s);
                    node.log(
                        LogLevel::Error,
                        &format!("{msg}; call sim/reset to recover"),
                    );
                    (None, period_ns)
                }
            }
        };
        let Some(out) = out else {
            t_ns += period_ns; // /clock is there already: it stops, it does not go back
            continue;
        };
        t_ns += period_ns;
        let _ = wrench_pub.publish(WrenchStamped {
            header: header(&stamp(t_ns), FRAME),
            wrench: Wrench {
                force: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: out.force_z,
                },
                torque: Vector3::default(),
            },
        });
        if last_markers.elapsed().as_secs_f64() >= v.f64("marker_period") {
            last_markers = Instant::now();
            let view = sim
                .lock()
                .unwrap()
                .plant
                .as_ref()
                .map(|p| p.view(z + vz * requested));
            if let Some(view) = view {
                let parts = scene_markers(&view, FRAME, &stamp(t_ns));
                let n = parts.len() as u64;
                for m in parts {
                    let _ = marker_pub.publish(m);
                }
                sim.lock().unwrap().markers_published += n;
            }
        }
        // Throttle.
        let rtf = v.f64("max_real_time_factor");
        if rtf != wall_origin.2 {
            wall_origin = (Instant::now(), t_ns, rtf);
        }
        if rtf > 0.0 {
            let due =
                wall_origin.0 + Duration::from_secs_f64((t_ns - wall_origin.1) as f64 * 1e-9 / rtf);
            let now = Instant::now();
            if due > now {
                tokio::time::sleep(due - now).await;
            }
        }
    }
}

fn publish_diagnostics(
    node: &RosNode,
    publisher: &ros2_client::Publisher<DiagnosticArray>,
    sim: &Mutex<Sim>,
    t_ns: u64,
    mark: &mut (Instant, u64, u64, u64),
) {
    let s = sim.lock().unwrap();
    let wall = mark.0.elapsed().as_secs_f64().max(1e-9);
    let rtf = (t_ns - mark.1) as f64 * 1e-9 / wall;
    let step_rate = (s.steps - mark.2) as f64 / wall;
    let period_rate = (s.periods - mark.3) as f64 / wall;
    *mark = (Instant::now(), t_ns, s.steps, s.periods);
    let last = s.last;
    let invalid = last.and_then(|o| o.invalid_regime_text());
    let (level, message) = match (&s.failure, s.building, s.paused, &invalid) {
        (Some(f), _, _, _) => (2u8, f.clone()),
        (None, true, _, _) => (0, "building the plant (packing, settling)".to_string()),
        (None, false, _, Some(why)) => (1, format!("{INVALID_REGIME}: {why}")),
        (None, false, true, None) => (0, "paused".to_string()),
        _ => (0, "running".to_string()),
    };
    let values = [
        ("scene", s.scene.clone()),
        ("fidelity", s.fidelity.name().to_string()),
        ("sim_time_s", format!("{:.6}", t_ns as f64 * 1e-9)),
        ("real_time_factor", format!("{rtf:.4}")),
        ("step_rate_hz", format!("{step_rate:.1}")),
        ("control_rate_hz", format!("{period_rate:.1}")),
        (
            "max_overlap_ratio",
            format!("{:.6}", last.map_or(0.0, |o| o.max_overlap_ratio)),
        ),
        (
            "kinetic_energy_j",
            format!("{:.6e}", last.map_or(0.0, |o| o.kinetic_energy)),
        ),
        ("late_inputs", s.late_inputs.to_string()),
        ("markers_published", s.markers_published.to_string()),
        ("failure", s.failure.clone().unwrap_or_default()),
        ("valid", (invalid.is_none()).to_string()),
    ];
    drop(s);
    let _ = publisher.publish(diagnostic(
        &stamp(t_ns),
        &node.fqn,
        level,
        &message,
        &values,
    ));
}
