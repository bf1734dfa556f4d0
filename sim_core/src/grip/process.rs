//! The grip process as plain data ([`GripProcessSpec`]) and a time-driven state machine
//! ([`GripCycle`]) that turns measurements into stage and vacuum commands.
//!
//! The phases are the paper's measurement cycle (section 2, Fig. 2):
//!
//! 1. **fluidize**: a slight overpressure inflates the membrane for `fluidize_time` (and stays
//!    on through immersion and relaxation); the stage waits `approach_gap` below the gripper;
//! 2. **immersion**: the stage pushes the object up at `immersion_speed`; once contact is
//!    detected it goes on for `indentation_depth` more and stops;
//! 3. **relaxation**: the stage holds until the force has settled ([`SettleSpec`]);
//! 4. **evacuation**: the pressure difference follows a first-order lag
//!    `dp(t) = p_vac - (p_vac + p_over) exp(-(t - t_0) / tau)` (the pump) from the overpressure; the phase
//!    ends once `t - t_0 >= 5 tau` (dp within 0.7 % of `p_vac`) and the force has settled;
//! 5. **pull**: the stage moves down at `pull_speed` until contact has been absent for
//!    `release_window` (released) or the stage has travelled `pull_distance` (not released);
//! 6. **done**.
//!
//! The holding force is the largest pulling force during the pull: `max(-force_z)`, where
//! `force_z` is the force the stage exerts on the object along +z (towards the gripper), as the
//! load cell between them measures it (tared: the object's weight is not part of it). A lifting
//! force is therefore negative.
//!
//! The machine has no clock: every [`GripCycle::update`] gets the time and the measurement, so
//! the same machine drives the DEM fidelities, the analytic one and the ROS 2 `grip_cycle` node.

use serde::{Deserialize, Serialize};

use crate::error::{check_positive, check_range, ConfigError};

/// The phases of the grip process, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    Fluidize,
    Immersion,
    Relaxation,
    Evacuation,
    Pull,
    Done,
}

impl Phase {
    /// The phases in process order.
    pub const ALL: [Phase; 6] = [
        Phase::Fluidize,
        Phase::Immersion,
        Phase::Relaxation,
        Phase::Evacuation,
        Phase::Pull,
        Phase::Done,
    ];

    /// Lower-case name, as in CSV files and ROS messages.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Fluidize => "fluidize",
            Phase::Immersion => "immersion",
            Phase::Relaxation => "relaxation",
            Phase::Evacuation => "evacuation",
            Phase::Pull => "pull",
            Phase::Done => "done",
        }
    }
}

/// When a force counts as settled: over the last `window` seconds of the phase its spread
/// (max - min) is at most `max(absolute_tolerance, relative_tolerance * |mean|)`. A phase that
/// does not settle within `max_time` ends anyway and is reported as not settled.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettleSpec {
    /// Window, s. Valid: (0, max_time].
    pub window: f64,
    /// Relative spread bound. Valid: [0, 1].
    pub relative_tolerance: f64,
    /// Absolute spread bound, N. Valid: (0, inf).
    pub absolute_tolerance: f64,
    /// Longest the phase may last, s. Valid: (0, 100].
    pub max_time: f64,
}

impl SettleSpec {
    fn validate(&self, field: &str) -> Result<(), ConfigError> {
        let f = |n: &str| format!("{field}.{n}");
        let max_time = check_range(
            &f("max_time"),
            self.max_time,
            0.0,
            true,
            100.0,
            false,
            "(0, 100] s",
        )?;
        check_positive(&f("window"), self.window)?;
        crate::error::check_derived(self.window <= max_time, &f("window"), self.window, || {
            format!("(0, {max_time}] s (at most {field}.max_time)")
        })?;
        check_range(
            &f("relative_tolerance"),
            self.relative_tolerance,
            0.0,
            false,
            1.0,
            false,
            "[0, 1]",
        )?;
        check_positive(&f("absolute_tolerance"), self.absolute_tolerance)?;
        Ok(())
    }
}

/// The grip process (the `process` block of a gripper scene). Lengths in m, speeds in m/s,
/// pressures in Pa, times in s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GripProcessSpec {
    /// Overpressure inside the membrane while fluidizing, Pa. Valid: [0, 20000].
    pub fluidize_overpressure: f64,
    /// Duration of the fluidize phase, s. Valid: (0, 100].
    pub fluidize_time: f64,
    /// Distance of the object below the gripper's lowest point at the start, m.
    /// Valid: [0, indentation_depth].
    pub approach_gap: f64,
    /// Stage travel after first contact, m. Valid: (0, bag radius].
    pub indentation_depth: f64,
    /// Stage speed pushing in, m/s. Valid: (0, 1].
    pub immersion_speed: f64,
    /// When the relaxation ends.
    pub relaxation: SettleSpec,
    /// Pressure difference once evacuated, Pa (the paper: 90 kPa). Valid: (0, 101325).
    pub vacuum_pressure: f64,
    /// Time constant of the pump's first-order lag, s. Valid: (0, 10].
    pub vacuum_time_constant: f64,
    /// When the evacuation ends (after 5 time constants).
    pub evacuation: SettleSpec,
    /// Stage speed pulling out, m/s. Valid: (0, 1].
    pub pull_speed: f64,
    /// Most stage travel during the pull, m. Valid: [approach_gap + indentation_depth, 1]: the
    /// object must be able to return to where it started, clear of the gripper.
    pub pull_distance: f64,
    /// Contact must be absent this long for the object to count as released, s. Valid: (0, 1].
    pub release_window: f64,
}

impl GripProcessSpec {
    /// Validates every field; `bag_radius` (m) bounds the indentation. Field names are prefixed
    /// with `field` (for example `gripper.process`).
    pub fn validate(&self, field: &str, bag_radius: f64) -> Result<(), ConfigError> {
        let f = |n: &str| format!("{field}.{n}");
        check_range(
            &f("fluidize_overpressure"),
            self.fluidize_overpressure,
            0.0,
            false,
            2e4,
            false,
            "[0, 20000] Pa",
        )?;
        check_range(
            &f("fluidize_time"),
            self.fluidize_time,
            0.0,
            true,
            100.0,
            false,
            "(0, 100] s",
        )?;
        let depth = self.indentation_depth;
        crate::error::check_derived(
            depth > 0.0 && depth <= bag_radius,
            &f("indentation_depth"),
            depth,
            || format!("(0, {bag_radius}] m (at most the bag radius)"),
        )?;
        crate::error::check_derived(
            self.approach_gap >= 0.0 && self.approach_gap <= depth,
            &f("approach_gap"),
            self.approach_gap,
            || format!("[0, {depth}] m (at most indentation_depth)"),
        )?;
        check_range(
            &f("immersion_speed"),
            self.immersion_speed,
            0.0,
            true,
            1.0,
            false,
            "(0, 1] m/s",
        )?;
        self.relaxation.validate(&f("relaxation"))?;
        check_range(
            &f("vacuum_pressure"),
            self.vacuum_pressure,
            0.0,
            true,
            101_325.0,
            true,
            "(0, 101325) Pa",
        )?;
        check_range(
            &f("vacuum_time_constant"),
            self.vacuum_time_constant,
            0.0,
            true,
            10.0,
            false,
            "(0, 10] s",
        )?;
        self.evacuation.validate(&f("evacuation"))?;
        check_range(
            &f("pull_speed"),
            self.pull_speed,
            0.0,
            true,
            1.0,
            false,
            "(0, 1] m/s",
        )?;
        let shortest = self.approach_gap + depth;
        crate::error::check_derived(
            self.pull_distance >= shortest && self.pull_distance <= 1.0,
            &f("pull_distance"),
            self.pull_distance,
            || {
                format!(
                    "[{shortest}, 1] m (at least approach_gap + indentation_depth, or the object \
                     cannot be released)"
                )
            },
        )?;
        check_range(
            &f("release_window"),
            self.release_window,
            0.0,
            true,
            1.0,
            false,
            "(0, 1] s",
        )?;
        Ok(())
    }

    /// The pressure difference the pump reaches `elapsed` seconds into the evacuation, Pa: a
    /// first-order lag from the fluidizing overpressure to the vacuum,
    /// `dp = p_vac - (p_vac + p_over) exp(-elapsed / tau)`.
    pub fn evacuation_pressure(&self, elapsed: f64) -> f64 {
        let decay = (-elapsed.max(0.0) / self.vacuum_time_constant).exp();
        self.vacuum_pressure - (self.vacuum_pressure + self.fluidize_overpressure) * decay
    }
}

/// What the process reads at each control update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Time, s.
    pub time: f64,
    /// Stage position along z (up, towards the gripper), m.
    pub stage_position: f64,
    /// Force of the stage on the object along z (the load cell), N.
    pub force_z: f64,
    /// The object touches the gripper.
    pub in_contact: bool,
}

/// What the process commands until the next update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Stage velocity along z, m/s.
    pub stage_velocity: f64,
    /// Pressure difference across the membrane (ambient minus inside), Pa; negative while
    /// fluidizing.
    pub pressure_difference: f64,
}

/// A phase and the time it began, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhaseBoundary {
    pub phase: Phase,
    pub time: f64,
}

/// The state machine of one grip cycle.
#[derive(Debug, Clone)]
pub struct GripCycle {
    spec: GripProcessSpec,
    phase: Phase,
    phase_start: f64,
    boundaries: Vec<PhaseBoundary>,
    /// Stage position where immersion stops, m (set at first contact).
    immersion_target: Option<f64>,
    /// Stage position at the start of the pull, m.
    pull_start: f64,
    /// (time, force) samples of the current phase, for the settle test.
    window: Vec<(f64, f64)>,
    contact_established: Option<f64>,
    contact_lost: Option<f64>,
    last_contact: Option<f64>,
    holding_force: f64,
    largest_lifting_force_before_pull: f64,
    released: bool,
    settled: [bool; 2],
}

impl GripCycle {
    /// Starts a cycle at `time` (s) in the fluidize phase. `spec` must be validated.
    pub fn new(spec: GripProcessSpec, time: f64) -> Self {
        GripCycle {
            spec,
            phase: Phase::Fluidize,
            phase_start: time,
            boundaries: vec![PhaseBoundary {
                phase: Phase::Fluidize,
                time,
            }],
            immersion_target: None,
            pull_start: 0.0,
            window: Vec::new(),
            contact_established: None,
            contact_lost: None,
            last_contact: None,
            holding_force: 0.0,
            largest_lifting_force_before_pull: 0.0,
            released: false,
            settled: [false; 2],
        }
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Every phase boundary so far, in order.
    pub fn boundaries(&self) -> &[PhaseBoundary] {
        &self.boundaries
    }

    /// Largest pulling force during the pull so far, N (>= 0).
    pub fn holding_force(&self) -> f64 {
        self.holding_force
    }

    /// Largest lifting force (`-force_z`, N, >= 0) before the pull: during evacuation it shows
    /// the gripper shrinking onto the object (paper Fig. 2, EPS).
    pub fn lifting_force_before_pull(&self) -> f64 {
        self.largest_lifting_force_before_pull
    }

    /// Time of the first contact, s.
    pub fn contact_established(&self) -> Option<f64> {
        self.contact_established
    }

    /// Time contact ceased in the pull, s.
    pub fn contact_lost(&self) -> Option<f64> {
        self.contact_lost
    }

    /// The object was released within the pull distance.
    pub fn released(&self) -> bool {
        self.released
    }

    /// Whether relaxation and evacuation ended by the settle criterion (not by `max_time`).
    pub fn settled(&self) -> (bool, bool) {
        (self.settled[0], self.settled[1])
    }

    /// The spec the cycle runs.
    pub fn spec(&self) -> &GripProcessSpec {
        &self.spec
    }

    /// Advances the machine with measurement `m` and returns the command for the next `dt`
    /// seconds (the stage stops exactly at its immersion target).
    pub fn update(&mut self, m: &Measurement, dt: f64) -> Command {
        let s = self.spec;
        if m.in_contact {
            self.contact_established.get_or_insert(m.time);
            self.last_contact = Some(m.time);
        }
        if self.phase < Phase::Pull {
            self.largest_lifting_force_before_pull =
                self.largest_lifting_force_before_pull.max(-m.force_z);
        }
        self.window.push((m.time, m.force_z));
        let elapsed = m.time - self.phase_start;
        match self.phase {
            Phase::Fluidize if elapsed >= s.fluidize_time => self.enter(Phase::Immersion, m.time),
            Phase::Immersion => {
                if self.immersion_target.is_none() && m.in_contact {
                    self.immersion_target = Some(m.stage_position + s.indentation_depth);
                }
                if self
                    .immersion_target
                    .is_some_and(|z| m.stage_position >= z - 1e-12)
                {
                    self.enter(Phase::Relaxation, m.time);
                }
            }
            Phase::Relaxation => {
                let settled = self.force_settled(&s.relaxation, m.time);
                if settled || elapsed >= s.relaxation.max_time {
                    self.settled[0] = settled;
                    self.enter(Phase::Evacuation, m.time);
                }
            }
            Phase::Evacuation => {
                let pumped = elapsed >= 5.0 * s.vacuum_time_constant;
                let settled = pumped && self.force_settled(&s.evacuation, m.time);
                if settled || elapsed >= 5.0 * s.vacuum_time_constant + s.evacuation.max_time {
                    self.settled[1] = settled;
                    self.pull_start = m.stage_position;
                    self.enter(Phase::Pull, m.time);
                }
            }
            Phase::Pull => {
                self.holding_force = self.holding_force.max(-m.force_z);
                let quiet = self
                    .last_contact
                    .is_none_or(|t| m.time - t >= s.release_window);
                if quiet && !m.in_contact {
                    self.released = true;
                    self.contact_lost = self.last_contact;
                    self.enter(Phase::Done, m.time);
                } else if self.pull_start - m.stage_position >= s.pull_distance - 1e-12 {
                    self.enter(Phase::Done, m.time);
                }
            }
            _ => {}
        }
        self.command(m, dt)
    }

    fn command(&self, m: &Measurement, dt: f64) -> Command {
        let s = &self.spec;
        let elapsed = m.time - self.phase_start;
        let (stage_velocity, pressure_difference) = match self.phase {
            Phase::Fluidize => (0.0, -s.fluidize_overpressure),
            Phase::Immersion => {
                let v = match self.immersion_target {
                    Some(z) => s.immersion_speed.min((z - m.stage_position).max(0.0) / dt),
                    None => s.immersion_speed,
                };
                (v, -s.fluidize_overpressure)
            }
            Phase::Relaxation => (0.0, -s.fluidize_overpressure),
            Phase::Evacuation => (0.0, s.evacuation_pressure(elapsed)),
            Phase::Pull => {
                let left = s.pull_distance - (self.pull_start - m.stage_position);
                (
                    -s.pull_speed.min(left.max(0.0) / dt),
                    s.evacuation_pressure(m.time - self.evacuation_start()),
                )
            }
            Phase::Done => (0.0, s.evacuation_pressure(m.time - self.evacuation_start())),
        };
        Command {
            stage_velocity,
            pressure_difference,
        }
    }

    fn evacuation_start(&self) -> f64 {
        self.boundaries
            .iter()
            .find(|b| b.phase == Phase::Evacuation)
            .map_or(self.phase_start, |b| b.time)
    }

    fn enter(&mut self, phase: Phase, time: f64) {
        self.phase = phase;
        self.phase_start = time;
        self.boundaries.push(PhaseBoundary { phase, time });
        self.window.clear();
    }

    /// The settle test over the samples of the current phase.
    fn force_settled(&mut self, spec: &SettleSpec, now: f64) -> bool {
        if now - self.phase_start < spec.window {
            return false;
        }
        self.window.retain(|&(t, _)| t >= now - spec.window - 1e-12);
        let (lo, hi, sum) = self.window.iter().fold(
            (f64::INFINITY, f64::NEG_INFINITY, 0.0),
            |(lo, hi, sum), &(_, f)| (lo.min(f), hi.max(f), sum + f),
        );
        let mean = sum / self.window.len() as f64;
        hi - lo
            <= spec
                .absolute_tolerance
                .max(spec.relative_tolerance * mean.abs())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn spec() -> GripProcessSpec {
        let settle = SettleSpec {
            window: 0.01,
            relative_tolerance: 0.02,
            absolute_tolerance: 0.05,
            max_time: 0.1,
        };
        GripProcessSpec {
            fluidize_overpressure: 2000.0,
            fluidize_time: 0.01,
            approach_gap: 0.002,
            indentation_depth: 0.015,
            immersion_speed: 0.1,
            relaxation: settle,
            vacuum_pressure: 90e3,
            vacuum_time_constant: 0.005,
            evacuation: settle,
            pull_speed: 0.1,
            pull_distance: 0.03,
            release_window: 0.002,
        }
    }

    #[test]
    fn bad_process_parameters_name_the_field_and_the_range() {
        type Break = fn(&mut GripProcessSpec);
        let cases: [(&str, Break); 5] = [
            ("indentation_depth", |s| s.indentation_depth = 0.05),
            ("immersion_speed", |s| s.immersion_speed = -0.1),
            ("pull_speed", |s| s.pull_speed = f64::NAN),
            ("pull_distance", |s| s.pull_distance = 0.01),
            ("relaxation.window", |s| s.relaxation.window = 1.0),
        ];
        for (field, break_it) in cases {
            let mut s = spec();
            break_it(&mut s);
            let e = s.validate("process", 0.04).unwrap_err();
            println!("{e}");
            assert!(e.to_string().contains(&format!("process.{field}")), "{e}");
            assert!(e.to_string().contains("valid range"), "{e}");
        }
        spec().validate("process", 0.04).unwrap();
    }

    #[test]
    fn the_pump_lags_to_the_vacuum_pressure() {
        let s = spec();
        assert_eq!(s.evacuation_pressure(0.0), -s.fluidize_overpressure);
        let p = s.evacuation_pressure(s.vacuum_time_constant);
        let expected =
            s.vacuum_pressure - (s.vacuum_pressure + s.fluidize_overpressure) / 1f64.exp();
        assert!((p - expected).abs() < 1e-9 * s.vacuum_pressure);
        assert!(s.evacuation_pressure(5.0 * s.vacuum_time_constant) > 0.993 * s.vacuum_pressure);
    }
}
