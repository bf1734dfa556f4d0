//! `grip_cycle`: the paper's measurement cycle (section 2, Fig. 2) run through the other nodes'
//! services and topics only.
//!
//! `grip_cycle/run` (Trigger): fluidize (tare, `vacuum/fluidize`, the stage to
//! `start_position`, `fluidize_time`) -> immersion (a trajectory to `indentation_depth` above the
//! gripper's lowest point at `approach_speed`) -> relaxation (`relaxation_time`) -> evacuation
//! (`vacuum/evacuate`, `evacuation_time`) -> pull (a trajectory `pull_distance` down at
//! `pull_speed`, until contact has been absent for `release_window` after the object pulled, or
//! the end of the travel) -> done (vent, back to the start). The reply's message carries
//! `holding_force_n: <N>`, the largest pulling force (`max(-force_z)` of `force/estimate`) of the
//! pull, and `valid: false` when gripper_sim reported the run outside the contact law's valid
//! range (an overlap beyond the scene's limit; `valid: true` otherwise). All waits are in sim time; trajectories are stamped `lead_time` ahead so the stage
//! follows them in the simulation's own time. Every move the cycle waits on is confirmed: a
//! stage that has not moved toward the target `command_confirm_time` after the trajectory was
//! due gets it again, stamped to start on receipt so it cannot arrive late, with each further
//! wait twice the one before (at most `command_attempts` sends, then the cycle fails).
//!
//! `grip` / `release` (Trigger) are the robot-stack verbs: jam (evacuate, wait
//! `evacuation_time`; the phase stays `evacuation` while held) and unjam (vent, back to `idle`).
//! With `resume_sim`, the cycle sends `sim/pause` false once its first trajectory is out (for a
//! simulation started with `start_paused`: the cycle then starts at t = 0 in every run).
//! `grip_cycle/abort` stops a running cycle. Calls in the wrong state get `success: false` and
//! why. The phase is published on `grip/phase` (transient-local) at every change.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use msgs::builtin_interfaces::Duration as RosDuration;
use msgs::diagnostic_msgs::DiagnosticArray;
use msgs::geometry_msgs::WrenchStamped;
use msgs::sensor_msgs::{FluidPressure, JointState};
use msgs::std_msgs::{Bool, String as RosString};
use msgs::std_srvs::{SetBool, SetBoolRequest, Trigger, TriggerResponse};
use msgs::trajectory_msgs::{JointTrajectory, JointTrajectoryPoint};
use nodes::params::{Kind, ParamSpec, Values};
use nodes::ros::{
    call, call_trigger, header, on_message, serve, trigger_response, LogLevel, NodeBuilder,
    RosNode, SetBoolClient, TriggerClient,
};
use nodes::{qos, NodeError};

fn specs() -> Vec<ParamSpec> {
    vec![
        ParamSpec::double(
            "indentation_depth",
            0.015,
            Kind::positive_up_to(0.0, 0.08),
            "Stage position at the end of the immersion: the object's top above the gripper's lowest point, m",
        ),
        ParamSpec::double("approach_speed", 0.1, Kind::positive_up_to(0.0, 1.0), "Stage speed pushing in, m/s"),
        ParamSpec::double("relaxation_time", 0.05, Kind::closed(0.0, 100.0), "Hold before evacuating, s"),
        ParamSpec::double(
            "evacuation_time",
            0.15,
            Kind::positive_up_to(0.0, 100.0),
            "Time from vacuum/evacuate to the pull (>= 5 pump time constants for 99.3 % of the vacuum), s",
        ),
        ParamSpec::double("pull_speed", 0.1, Kind::positive_up_to(0.0, 1.0), "Stage speed pulling out, m/s"),
        ParamSpec::double(
            "pull_distance",
            0.03,
            Kind::positive_up_to(0.0, 1.0),
            "Most stage travel during the pull, m",
        ),
        ParamSpec::double("timeout", 30.0, Kind::positive_up_to(0.0, 3600.0), "Longest cycle, s of sim time"),
        ParamSpec::double("fluidize_time", 0.05, Kind::closed(0.0, 100.0), "Fluidizing before the immersion, s"),
        ParamSpec::double(
            "release_window",
            0.01,
            Kind::positive_up_to(0.0, 1.0),
            "Contact absent this long after a pull counts as released, s",
        ),
        ParamSpec::double(
            "start_position",
            -0.005,
            Kind::closed(-0.5, 0.0),
            "Stage position where the cycle starts and ends (below the gripper), m",
        ),
        ParamSpec::double(
            "lead_time",
            0.005,
            Kind::closed(0.0, 1.0),
            "Trajectories start this far ahead of now, s (so they arrive before they are due)",
        ),
        ParamSpec::double(
            "command_confirm_time",
            0.05,
            Kind::positive_up_to(0.0, 10.0),
            "A stage that has not left its position this long after a trajectory was due did not get it (or refused it as late): the trajectory is re-sent to start on receipt, and each further wait is twice the one before, s of sim time",
        ),
        ParamSpec::integer(
            "command_attempts",
            6,
            1,
            100,
            "Most sends of one stage trajectory before the cycle fails",
        ),
        ParamSpec::double(
            "ready_timeout",
            900.0,
            Kind::positive_up_to(0.0, 86_400.0),
            "Longest wall wait at the start of a cycle for the stage state and a running clock (gripper_sim packs and settles the DEM fidelities first), s",
        ),
        ParamSpec::boolean(
            "resume_sim",
            false,
            "Send sim/pause false once the cycle's first commands are out, at the time the clock holds (gripper_sim's start_paused holds it at t = 0): every run's cycle then starts at the same sim time from the same state; a simulated gripper only",
        ),
        ParamSpec::double(
            "service_timeout",
            5.0,
            Kind::positive_up_to(0.0, 600.0),
            "Longest wall wait for another node's service or for the clock to move, s",
        ),
    ]
}

fn cross_check(v: &Values) -> Result<(), String> {
    let need = v.f64("indentation_depth") - v.f64("start_position");
    if v.f64("pull_distance") < need - 1e-12 {
        return Err(format!(
            "pull_distance ({} m) must be at least indentation_depth - start_position = {need} m, \
             so the pull can bring the object back out",
            v.f64("pull_distance")
        ));
    }
    Ok(())
}

/// When a trajectory starts (its header stamp).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Start {
    /// `lead_time` after now: the motion is the same in sim time however fast the host.
    Ahead,
    /// Stamp zero: the stage starts it when it arrives (a trajectory cannot then be late).
    OnReceipt,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Idle,
    Running,
    Gripping,
    Held,
}

struct State {
    mode: Mode,
    abort: bool,
    stage_z: f64,
    force_z: f64,
    contact: bool,
    pressure: f64,
    /// Pull tracking.
    tracking: bool,
    peak: f64,
    contact_in_pull: bool,
    last_contact_time: f64,
    first_contact: Option<f64>,
    /// A failure gripper_sim reported, with the clock time it was seen at: it stands while the
    /// clock stands (a failed run stops the clock); a clock that moves on (by more than 10 ms,
    /// beyond ticks still in flight) means a reset.
    sim_failure: Option<(String, f64)>,
    /// gripper_sim reports the run outside the contact law's valid range (`valid: false` in
    /// its diagnostics): the cycle's result says so.
    sim_invalid: bool,
}

struct Cycle {
    node: Arc<RosNode>,
    state: Mutex<State>,
    phase_pub: ros2_client::Publisher<RosString>,
    trajectory_pub: ros2_client::Publisher<JointTrajectory>,
    evacuate: TriggerClient,
    vent: TriggerClient,
    fluidize: TriggerClient,
    tare: TriggerClient,
    reset_peak: TriggerClient,
    stage_stop: TriggerClient,
    sim_pause: SetBoolClient,
}

fn main() {
    nodes::run_node(2, run())
}

async fn run() -> Result<(), NodeError> {
    let mut b = NodeBuilder::new("grip_cycle", specs(), Some(Box::new(cross_check)))?;
    let phase_pub = b.publisher::<RosString>("grip/phase", qos::latched())?;
    let trajectory_pub =
        b.publisher::<JointTrajectory>("stage/joint_trajectory", qos::command())?;
    let estimate_sub = b.subscription::<WrenchStamped>("force/estimate", qos::stream())?;
    let contact_sub = b.subscription::<Bool>("force/contact", qos::stream())?;
    let joint_sub = b.subscription::<JointState>("stage/joint_states", qos::stream())?;
    let pressure_sub = b.subscription::<FluidPressure>("vacuum/pressure", qos::stream())?;
    let diag_sub = b.subscription::<DiagnosticArray>("/diagnostics", qos::status())?;
    let evacuate = b.client::<Trigger>("vacuum/evacuate")?;
    let vent = b.client::<Trigger>("vacuum/vent")?;
    let fluidize = b.client::<Trigger>("vacuum/fluidize")?;
    let tare = b.client::<Trigger>("force/tare")?;
    let reset_peak = b.client::<Trigger>("force/reset_peak")?;
    let stage_stop = b.client::<Trigger>("stage/stop")?;
    let sim_pause = b.client::<SetBool>("sim/pause")?;
    let run_srv = b.server::<Trigger>("grip_cycle/run")?;
    let abort_srv = b.server::<Trigger>("grip_cycle/abort")?;
    let grip_srv = b.server::<Trigger>("grip")?;
    let release_srv = b.server::<Trigger>("release")?;
    let sim_name = b.resolve("gripper_sim");
    let node = b.start()?;
    let cycle = Arc::new(Cycle {
        node: node.clone(),
        state: Mutex::new(State {
            mode: Mode::Idle,
            abort: false,
            stage_z: f64::NAN,
            force_z: 0.0,
            contact: false,
            pressure: f64::NAN,
            tracking: false,
            peak: 0.0,
            contact_in_pull: false,
            last_contact_time: f64::NEG_INFINITY,
            first_contact: None,
            sim_failure: None,
            sim_invalid: false,
        }),
        phase_pub,
        trajectory_pub,
        evacuate,
        vent,
        fluidize,
        tare,
        reset_peak,
        stage_stop,
        sim_pause,
    });
    cycle.publish_phase("idle");

    {
        let c = cycle.clone();
        on_message(estimate_sub, move |m: WrenchStamped| {
            let mut s = c.state.lock().unwrap();
            s.force_z = m.wrench.force.z;
            if s.tracking {
                s.peak = s.peak.max(-m.wrench.force.z);
            }
        });
    }
    {
        let c = cycle.clone();
        on_message(contact_sub, move |m: Bool| {
            let now = c.node.now();
            let mut s = c.state.lock().unwrap();
            s.contact = m.data;
            if m.data {
                s.last_contact_time = now;
                if s.mode == Mode::Running && s.first_contact.is_none() {
                    s.first_contact = Some(now);
                }
                if s.tracking {
                    s.contact_in_pull = true;
                }
            }
        });
    }
    {
        let c = cycle.clone();
        on_message(joint_sub, move |m: JointState| {
            if let Some(j) = m.name.iter().position(|n| n == "stage_z") {
                if let Some(z) = m.position.get(j) {
                    c.state.lock().unwrap().stage_z = *z;
                }
            }
        });
    }
    {
        let c = cycle.clone();
        on_message(pressure_sub, move |m: FluidPressure| {
            c.state.lock().unwrap().pressure = m.fluid_pressure;
        });
    }
    {
        let c = cycle.clone();
        on_message(diag_sub, move |m: DiagnosticArray| {
            let now = c.node.now();
            for st in &m.status {
                if st.name == sim_name {
                    let mut s = c.state.lock().unwrap();
                    s.sim_failure = (st.level >= 2).then(|| (st.message.clone(), now));
                    s.sim_invalid = st
                        .values
                        .iter()
                        .any(|kv| kv.key == "valid" && kv.value == "false");
                }
            }
        });
    }

    {
        let c = cycle.clone();
        serve(run_srv, move |_| {
            let c = c.clone();
            async move {
                {
                    let mut s = c.state.lock().unwrap();
                    if s.mode != Mode::Idle {
                        return trigger_response(
                            false,
                            format!(
                                "refused: the gripper is busy ({:?}); wait, abort or release first",
                                s.mode
                            ),
                        );
                    }
                    s.mode = Mode::Running;
                    s.abort = false;
                }
                let r = c.measure().await;
                c.finish(r).await
            }
        });
    }
    {
        let c = cycle.clone();
        serve(abort_srv, move |_| {
            let mut s = c.state.lock().unwrap();
            std::future::ready(match s.mode {
                Mode::Running | Mode::Gripping => {
                    s.abort = true;
                    trigger_response(true, "aborting the running cycle")
                }
                m => trigger_response(false, format!("refused: nothing to abort ({m:?})")),
            })
        });
    }
    {
        let c = cycle.clone();
        serve(grip_srv, move |_| {
            let c = c.clone();
            async move {
                {
                    let mut s = c.state.lock().unwrap();
                    if s.mode != Mode::Idle {
                        return trigger_response(
                            false,
                            format!("refused: the gripper is busy ({:?})", s.mode),
                        );
                    }
                    s.mode = Mode::Gripping;
                    s.abort = false;
                }
                let r = c.jam().await;
                match r {
                    Ok(msg) => {
                        c.state.lock().unwrap().mode = Mode::Held;
                        trigger_response(true, msg)
                    }
                    Err(why) => c.finish(Err(why)).await,
                }
            }
        });
    }
    {
        let c = cycle.clone();
        serve(release_srv, move |_| {
            let c = c.clone();
            async move {
                {
                    let s = c.state.lock().unwrap();
                    if s.mode != Mode::Held {
                        return trigger_response(
                            false,
                            format!("refused: not gripping ({:?})", s.mode),
                        );
                    }
                }
                let t = c.timeout();
                let r = call_trigger(&c.vent, t).await;
                c.state.lock().unwrap().mode = Mode::Idle;
                c.publish_phase("idle");
                match r {
                    Ok(resp) if resp.success => {
                        trigger_response(true, format!("released: {}", resp.message))
                    }
                    Ok(resp) => trigger_response(false, format!("vent refused: {}", resp.message)),
                    Err(e) => trigger_response(false, format!("vacuum/vent: {e}")),
                }
            }
        });
    }
    node.log(LogLevel::Info, "grip_cycle ready");
    std::future::pending::<()>().await;
    Ok(())
}

impl Cycle {
    fn values(&self) -> Values {
        self.node.params.values()
    }

    fn timeout(&self) -> Duration {
        Duration::from_secs_f64(self.values().f64("service_timeout"))
    }

    fn publish_phase(&self, phase: &str) {
        let _ = self.phase_pub.publish(RosString {
            data: phase.to_string(),
        });
        self.node.log(
            LogLevel::Info,
            &format!("phase {phase} at t = {:.4} s", self.node.now()),
        );
    }

    async fn call(&self, client: &TriggerClient, what: &str) -> Result<String, String> {
        match call_trigger(client, self.timeout()).await {
            Ok(TriggerResponse {
                success: true,
                message,
            }) => Ok(message),
            Ok(TriggerResponse { message, .. }) => Err(format!("{what} refused: {message}")),
            Err(e) => Err(format!("{what}: {e}")),
        }
    }

    /// Moves the stage to `target` (m) at `speed` (m/s) and confirms the stage acts on it;
    /// returns the time the move ends, s.
    ///
    /// A command is a single sample on a reliable volatile topic, so it can be lost for good in
    /// the discovery gap of a freshly started peer (DESIGN.md section 4), or arrive after it was
    /// due and be refused as ending in the past (as joint_trajectory_controller refuses one):
    /// on a loaded host this node's `/clock` and the stage's drift apart by more than
    /// `lead_time` (measured with two CPU hogs: the stage received a trajectory stamped
    /// now + 5 ms at 160 ms past its stamp, and refused all three sends; seen once in CI). A
    /// stage still at its position `command_confirm_time` after the trajectory was due to start
    /// did not take it: the trajectory is planned again and re-sent, at most `command_attempts`
    /// sends in all. A re-send is stamped zero, "start on receipt", so it cannot be late, and
    /// each wait is twice the one before (by default 0.05, 0.1, ... 1.6 s: 3.15 s in all), so a
    /// slow delivery is waited for rather than sent over. A re-sent trajectory has the same
    /// speed, so the motion it gives is the planned one, only later.
    async fn move_confirmed(&self, target: f64, speed: f64, deadline: f64) -> Result<f64, String> {
        self.move_confirmed_then(target, speed, deadline, false)
            .await
    }

    /// [`Self::move_confirmed`], resuming the simulation (`sim/pause` false) right after the
    /// trajectory is out if `resume`, so a paused clock starts with the move already planned.
    async fn move_confirmed_then(
        &self,
        target: f64,
        speed: f64,
        deadline: f64,
        resume: bool,
    ) -> Result<f64, String> {
        let v = self.values();
        let from = self.state.lock().unwrap().stage_z;
        let (start, end) = self.send_trajectory(target, speed, Start::Ahead)?;
        if resume {
            self.resume_sim().await?;
        }
        if (target - from).abs() < 1e-9 {
            return Ok(end); // already there: nothing to confirm
        }
        let attempts = v.i64("command_attempts");
        let toward = (target - from).signum();
        let moved = |s: &State| (s.stage_z - from) * toward > 1e-9;
        let mut confirm = v.f64("command_confirm_time");
        let mut due = start;
        let mut end = end;
        let mut waited = 0.0;
        for sent in 1..=attempts {
            if self.wait(due + confirm, deadline, moved).await? {
                return Ok(end);
            }
            waited += confirm;
            if sent == attempts {
                break;
            }
            self.node.log(
                LogLevel::Warn,
                &format!(
                    "the stage did not act on the trajectory to {target} m within {confirm} s of its start \
                     (send {sent} of {attempts}): re-sending it to start on receipt"
                ),
            );
            (due, end) = self.send_trajectory(target, speed, Start::OnReceipt)?;
            confirm *= 2.0;
        }
        Err(format!(
            "the stage did not act on stage/joint_trajectory to {target} m in {attempts} sends \
             over {waited:.3} s (it stayed at {from} m; is stage_controller subscribed? a refusal's \
             reason is on /rosout)"
        ))
    }

    /// Resumes the simulation's clock (`sim/pause` false).
    async fn resume_sim(&self) -> Result<(), String> {
        match call(
            &self.sim_pause,
            SetBoolRequest { data: false },
            self.timeout(),
        )
        .await
        {
            Ok(r) if r.success => {
                self.node.log(
                    LogLevel::Info,
                    &format!("resume_sim: {} at t = {:.4} s", r.message, self.node.now()),
                );
                Ok(())
            }
            Ok(r) => Err(format!("sim/pause false refused: {}", r.message)),
            Err(e) => Err(format!(
                "sim/pause (resume_sim is set; is gripper_sim running?): {e}"
            )),
        }
    }

    /// Sends a trajectory from the stage's position to `target` (m) at `speed` (m/s), starting
    /// as `when` says; returns the times it starts and ends as this node's clock sees them, s
    /// (for [`Start::OnReceipt`], the earliest: the stage starts it when it arrives).
    fn send_trajectory(&self, target: f64, speed: f64, when: Start) -> Result<(f64, f64), String> {
        let v = self.values();
        let z = self.state.lock().unwrap().stage_z;
        if !z.is_finite() {
            return Err("no stage/joint_states received: is stage_controller running?".into());
        }
        let now = self.node.now();
        let (start, stamp) = match when {
            Start::Ahead => {
                let start = now + v.f64("lead_time");
                (start, msgs::builtin_interfaces::Time::from_seconds(start))
            }
            Start::OnReceipt => (now, msgs::builtin_interfaces::Time::default()),
        };
        let duration = ((target - z).abs() / speed).max(1e-6);
        let msg = JointTrajectory {
            header: header(&stamp, "gripper"),
            joint_names: vec!["stage_z".into()],
            points: vec![JointTrajectoryPoint {
                positions: vec![target],
                velocities: vec![0.0],
                time_from_start: RosDuration::from_seconds(duration),
                ..Default::default()
            }],
        };
        self.trajectory_pub
            .publish(msg)
            .map_err(|e| format!("stage/joint_trajectory: {e:?}"))?;
        Ok((start, start + duration))
    }

    /// Waits in sim time until `done` holds or `until` (s) has passed (then `Ok(false)`), failing
    /// on abort, a simulation failure, the cycle's timeout, or a clock that stopped.
    async fn wait(
        &self,
        until: f64,
        deadline: f64,
        mut done: impl FnMut(&State) -> bool,
    ) -> Result<bool, String> {
        let stall = self.timeout();
        let mut last_t = self.node.now();
        let mut last_move = Instant::now();
        loop {
            let now = self.node.now();
            {
                let mut s = self.state.lock().unwrap();
                if s.abort {
                    return Err("aborted (grip_cycle/abort)".into());
                }
                if s.sim_failure
                    .as_ref()
                    .is_some_and(|(_, at)| now > *at + 0.01)
                {
                    s.sim_failure = None;
                }
                if let Some((f, _)) = &s.sim_failure {
                    return Err(format!("gripper_sim failed: {f}"));
                }
                if done(&s) {
                    return Ok(true);
                }
            }
            if now >= until {
                return Ok(false);
            }
            if now > deadline {
                return Err(format!(
                    "timeout: the cycle took longer than {} s of sim time",
                    self.values().f64("timeout")
                ));
            }
            if now != last_t {
                last_t = now;
                last_move = Instant::now();
            } else if last_move.elapsed() > stall {
                return Err(format!(
                    "the clock stopped at t = {now:.4} s for {stall:?} (is gripper_sim running and unpaused?)"
                ));
            }
            tokio::time::sleep(Duration::from_micros(500)).await;
        }
    }

    async fn sleep(&self, duration: f64, deadline: f64) -> Result<(), String> {
        let until = self.node.now() + duration;
        self.wait(until, deadline, |_| false).await.map(|_| ())
    }

    /// A failure reported before a cycle starts may be one a reset has just cleared (its OK
    /// diagnostics can trail the reset's reply): wait up to `service_timeout` for it to clear.
    /// Before that, wait up to `ready_timeout` for the stage state (the clock runs once the
    /// plant is built).
    async fn sim_ready(&self) -> Result<(), String> {
        let ready_by = Instant::now() + Duration::from_secs_f64(self.values().f64("ready_timeout"));
        while !self.state.lock().unwrap().stage_z.is_finite() {
            if Instant::now() > ready_by {
                return Err("no stage/joint_states within ready_timeout: are gripper_sim and stage_controller running?".into());
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        let until = Instant::now() + self.timeout();
        loop {
            let failure = self.state.lock().unwrap().sim_failure.clone();
            match failure {
                None => return Ok(()),
                Some((f, _)) if Instant::now() > until => {
                    return Err(format!("gripper_sim failed: {f}"))
                }
                Some(_) => tokio::time::sleep(Duration::from_millis(5)).await,
            }
        }
    }

    /// The measurement cycle; returns the reply message.
    async fn measure(&self) -> Result<String, String> {
        self.sim_ready().await?;
        let v = self.values();
        let t0 = self.node.now();
        let deadline = t0 + v.f64("timeout");
        let mut log = Vec::new();
        let mut mark = |phase: &str, c: &Cycle| {
            c.publish_phase(phase);
            log.push(format!("{phase}@{:.4}", c.node.now()));
        };
        {
            let mut s = self.state.lock().unwrap();
            s.first_contact = None;
            s.tracking = false;
            s.peak = 0.0;
        }
        mark("fluidize", self);
        let t_fluidize = self.node.now();
        self.call(&self.fluidize, "vacuum/fluidize").await?;
        let start = v.f64("start_position");
        let resume = v.bool("resume_sim");
        let at_start = self
            .move_confirmed_then(start, v.f64("approach_speed"), deadline, resume)
            .await?;
        // From the phase's start, not from now: with resume_sim, now may already be a tick on.
        self.wait(
            at_start.max(t_fluidize + v.f64("fluidize_time")),
            deadline,
            |_| false,
        )
        .await?;
        self.call(&self.tare, "force/tare").await?;

        mark("immersion", self);
        let target = v.f64("indentation_depth");
        let end = self
            .move_confirmed(target, v.f64("approach_speed"), deadline)
            .await?;
        self.wait(end, deadline, |_| false).await?;
        let reached = self
            .wait(end + 1.0, deadline, |s| (s.stage_z - target).abs() < 1e-6)
            .await?;
        if !reached {
            return Err(format!(
                "the stage did not reach {target} m (at {} m): a safety stop?",
                self.state.lock().unwrap().stage_z
            ));
        }
        mark("relaxation", self);
        self.sleep(v.f64("relaxation_time"), deadline).await?;

        mark("evacuation", self);
        self.call(&self.evacuate, "vacuum/evacuate").await?;
        self.sleep(v.f64("evacuation_time"), deadline).await?;

        mark("pull", self);
        self.call(&self.reset_peak, "force/reset_peak").await?;
        {
            let mut s = self.state.lock().unwrap();
            s.tracking = true;
            s.contact_in_pull = false;
        }
        let out = target - v.f64("pull_distance");
        let end = self
            .move_confirmed(out, v.f64("pull_speed"), deadline)
            .await?;
        let window = v.f64("release_window");
        let node = self.node.clone();
        self.wait(end + 1.0, deadline, |s| {
            (s.contact_in_pull && !s.contact && node.now() - s.last_contact_time >= window)
                || (s.stage_z - out).abs() < 1e-6
        })
        .await?;
        let (peak, contact_in_pull, first_contact, invalid) = {
            let mut s = self.state.lock().unwrap();
            s.tracking = false;
            (s.peak, s.contact_in_pull, s.first_contact, s.sim_invalid)
        };
        mark("done", self);
        self.call(&self.vent, "vacuum/vent").await?;
        // Back to the start, stamped to start on receipt: the measurement is over, so when it
        // starts does not matter, and a trajectory stamped ahead of a lagging clock would be
        // refused as late and leave the stage at the pull's end. Not waited for (at full
        // fidelity the move takes a minute of wall time); the next cycle's first move confirms
        // the stage is at the start.
        self.send_trajectory(start, v.f64("pull_speed"), Start::OnReceipt)?;
        Ok(format!(
            "holding_force_n: {peak:.9}; valid: {}; released: {}; first contact: {}; phases: {}",
            !invalid,
            contact_in_pull,
            first_contact.map_or("none".into(), |t| format!("{t:.4} s")),
            log.join(" ")
        ))
    }

    /// Jams the granulate around whatever is in the gripper.
    async fn jam(&self) -> Result<String, String> {
        self.sim_ready().await?;
        let v = self.values();
        let deadline = self.node.now() + v.f64("timeout");
        self.publish_phase("evacuation");
        let msg = self.call(&self.evacuate, "vacuum/evacuate").await?;
        self.sleep(v.f64("evacuation_time"), deadline).await?;
        let p = self.state.lock().unwrap().pressure;
        Ok(format!("gripped: {msg}; pressure inside now {p:.1} Pa"))
    }

    /// Ends a cycle: publishes the phase, on failure vents and stops the stage.
    async fn finish(&self, r: Result<String, String>) -> TriggerResponse {
        let out = match r {
            Ok(msg) => {
                self.node.log(LogLevel::Info, &msg);
                trigger_response(true, msg)
            }
            Err(why) => {
                self.publish_phase("failed");
                let _ = self.call(&self.stage_stop, "stage/stop").await;
                let _ = self.call(&self.vent, "vacuum/vent").await;
                self.node
                    .log(LogLevel::Error, &format!("cycle failed: {why}"));
                trigger_response(false, format!("failed: {why}"))
            }
        };
        let mut s = self.state.lock().unwrap();
        s.mode = Mode::Idle;
        s.tracking = false;
        out
    }
}
