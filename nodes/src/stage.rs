//! The linear stage of `stage_controller`: one joint `stage_z` (m, +z towards the gripper)
//! moved by trapezoidal profiles (`stage/command`: a target position) or by time-stamped
//! trajectories (`stage/joint_trajectory`: positions at `time_from_start` after the header stamp,
//! followed by linear interpolation in the clock's time), within soft position limits and a
//! velocity limit, stopped at once when the load exceeds the force limit.
//!
//! Time is an argument: [`Stage::advance`] moves the stage to a time, so a trajectory is followed
//! in sim time whatever the wall clock does.

/// Limits of the stage (validated by the node's parameter ranges and cross check).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageLimits {
    /// m/s
    pub max_velocity: f64,
    /// m/s^2
    pub max_acceleration: f64,
    /// m
    pub min_position: f64,
    /// m
    pub max_position: f64,
    /// |force| above which the stage stops, N.
    pub force_limit: f64,
}

#[derive(Debug, Clone, PartialEq)]
enum Motion {
    Hold,
    /// Trapezoidal move to `target`.
    Profile {
        target: f64,
    },
    /// Linear interpolation through `(time, position)` knots (absolute times, increasing).
    Trajectory {
        knots: Vec<(f64, f64)>,
    },
}

/// Why a command was refused.
pub type Refusal = String;

/// The stage state.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    pub limits: StageLimits,
    /// m
    pub position: f64,
    /// m/s
    pub velocity: f64,
    /// s
    pub time: f64,
    motion: Motion,
    /// The reason of the last safety stop, until the next accepted command.
    pub safety_stop: Option<String>,
}

/// Integration step of the trapezoidal profile, s.
const PROFILE_STEP: f64 = 1e-5;

impl Stage {
    pub fn new(limits: StageLimits, position: f64, time: f64) -> Stage {
        Stage {
            limits,
            position,
            velocity: 0.0,
            time,
            motion: Motion::Hold,
            safety_stop: None,
        }
    }

    /// The stage is moving or has a move to make.
    pub fn busy(&self) -> bool {
        self.motion != Motion::Hold
    }

    fn check_position(&self, field: &str, z: f64) -> Result<(), Refusal> {
        let l = &self.limits;
        if !z.is_finite() || z < l.min_position - 1e-12 || z > l.max_position + 1e-12 {
            return Err(format!(
                "{field} = {z} m is outside the soft limits [{}, {}] m",
                l.min_position, l.max_position
            ));
        }
        Ok(())
    }

    /// A trapezoidal move to `target` (m) from the state at `time`.
    pub fn command_target(&mut self, target: f64, time: f64) -> Result<(), Refusal> {
        self.check_position("stage/command target", target)?;
        self.advance(time);
        self.motion = Motion::Profile { target };
        self.safety_stop = None;
        Ok(())
    }

    /// A trajectory of `(time_from_start, position)` points starting at `start` (s; the header
    /// stamp, or now when zero), checked whole before it replaces the current motion: times
    /// increasing, positions within the limits, no segment faster than `max_velocity`.
    pub fn command_trajectory(
        &mut self,
        start: f64,
        points: &[(f64, f64)],
        now: f64,
    ) -> Result<(), Refusal> {
        if points.is_empty() {
            return Err("stage/joint_trajectory has no points".into());
        }
        self.advance(now);
        let start = if start <= 0.0 { now } else { start };
        // A trajectory stamped in the past starts from here and now (its first segment is then
        // faster than planned, and checked as such); the suite stamps them slightly ahead.
        let mut knots = vec![(start.max(now), self.position)];
        let mut prev = knots[0];
        for (k, &(t, z)) in points.iter().enumerate() {
            self.check_position(&format!("points[{k}].positions[stage_z]"), z)?;
            let t_abs = start + t;
            if t.is_finite() && t_abs < prev.0 && k == 0 {
                return Err(format!(
                    "points[0] is due at {t_abs} s, already past (now {now} s)"
                ));
            }
            if !t.is_finite() || t < 0.0 || (k > 0 && t_abs <= prev.0) {
                return Err(format!(
                    "points[{k}].time_from_start = {t} s: times must be >= 0 and increasing"
                ));
            }
            let dt = t_abs - prev.0;
            if dt <= 0.0 {
                if (z - prev.1).abs() > 1e-12 {
                    return Err(format!(
                        "points[{k}]: a jump of {} m in zero time",
                        z - prev.1
                    ));
                }
                continue;
            }
            let speed = (z - prev.1).abs() / dt;
            if speed > self.limits.max_velocity * (1.0 + 1e-9) {
                return Err(format!(
                    "points[{k}]: segment speed {speed:.6} m/s exceeds max_velocity {} m/s",
                    self.limits.max_velocity
                ));
            }
            knots.push((t_abs, z));
            prev = (t_abs, z);
        }
        self.motion = Motion::Trajectory { knots };
        self.safety_stop = None;
        Ok(())
    }

    /// Stops where the stage is (`stage/stop`).
    pub fn stop(&mut self, time: f64) {
        self.advance(time);
        self.motion = Motion::Hold;
        self.velocity = 0.0;
    }

    /// The safety stop: `|force|` (N) above the limit stops a moving stage at once.
    pub fn check_force(&mut self, force: f64, time: f64) -> Option<String> {
        if self.busy() && force.abs() > self.limits.force_limit {
            self.stop(time);
            let why = format!(
                "safety stop at z = {:.6} m: |force| = {:.3} N exceeds force_limit {} N",
                self.position,
                force.abs(),
                self.limits.force_limit
            );
            self.safety_stop = Some(why.clone());
            return Some(why);
        }
        None
    }

    /// Moves the stage to `time` (s) along its motion.
    pub fn advance(&mut self, time: f64) {
        if time <= self.time {
            return;
        }
        match &self.motion {
            Motion::Hold => self.velocity = 0.0,
            Motion::Trajectory { knots } => {
                let knots = knots.clone();
                let last = *knots.last().unwrap();
                if time >= last.0 {
                    self.position = last.1;
                    self.velocity = 0.0;
                    self.motion = Motion::Hold;
                } else if time <= knots[0].0 {
                    self.velocity = 0.0;
                } else {
                    let i = knots.iter().position(|k| k.0 > time).unwrap();
                    let (t0, z0) = knots[i - 1];
                    let (t1, z1) = knots[i];
                    self.velocity = (z1 - z0) / (t1 - t0);
                    self.position = z0 + self.velocity * (time - t0);
                }
            }
            Motion::Profile { target } => {
                let target = *target;
                let (vmax, amax) = (self.limits.max_velocity, self.limits.max_acceleration);
                let mut t = self.time;
                while t < time {
                    let h = PROFILE_STEP.min(time - t);
                    let d = target - self.position;
                    // Fastest velocity from which the stage can still stop at the target.
                    let v_des = d.signum() * vmax.min((2.0 * amax * d.abs()).sqrt());
                    let dv = (v_des - self.velocity).clamp(-amax * h, amax * h);
                    let v_new = self.velocity + dv;
                    self.position += 0.5 * (self.velocity + v_new) * h;
                    self.velocity = v_new;
                    t += h;
                    if (target - self.position).abs() < 1e-9 && self.velocity.abs() < amax * 2.0 * h
                    {
                        self.position = target;
                        self.velocity = 0.0;
                        self.motion = Motion::Hold;
                        break;
                    }
                }
            }
        }
        self.time = time;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> StageLimits {
        StageLimits {
            max_velocity: 0.1,
            max_acceleration: 2.0,
            min_position: -0.05,
            max_position: 0.03,
            force_limit: 50.0,
        }
    }

    #[test]
    fn a_trapezoid_reaches_the_target_in_the_analytic_time() {
        let mut s = Stage::new(limits(), 0.0, 0.0);
        s.command_target(0.02, 0.0).unwrap();
        // 0.05 s to accelerate (2.5 mm), 0.15 s cruise (15 mm), 0.05 s to stop: 0.25 s.
        let mut t_reached = None;
        let mut vmax: f64 = 0.0;
        for k in 1..=400 {
            let t = k as f64 * 1e-3;
            s.advance(t);
            vmax = vmax.max(s.velocity);
            if t_reached.is_none() && !s.busy() {
                t_reached = Some(t);
            }
        }
        println!("reached 0.02 m at {t_reached:?} s (analytic 0.25 s), peak speed {vmax}");
        assert!((t_reached.unwrap() - 0.25).abs() < 3e-3);
        assert!(vmax <= 0.1 + 1e-12);
        assert_eq!(s.position, 0.02);
    }

    #[test]
    fn trajectories_are_followed_in_clock_time_and_bad_ones_refused_whole() {
        let mut s = Stage::new(limits(), -0.005, 0.0);
        s.command_trajectory(1.0, &[(0.2, 0.015)], 0.5).unwrap();
        s.advance(1.0);
        assert_eq!(s.position, -0.005);
        s.advance(1.1);
        assert!((s.position - 0.005).abs() < 1e-12 && (s.velocity - 0.1).abs() < 1e-12);
        s.advance(2.0);
        assert_eq!((s.position, s.busy()), (0.015, false));
        let before = s.clone();
        let e = s.command_trajectory(0.0, &[(0.01, 0.0)], 2.0).unwrap_err();
        assert!(e.contains("max_velocity"), "{e}");
        let e = s.command_trajectory(0.0, &[(1.0, 0.5)], 2.0).unwrap_err();
        assert!(e.contains("soft limits"), "{e}");
        let e = s.command_target(f64::NAN, 2.0).unwrap_err();
        assert!(e.contains("soft limits"), "{e}");
        assert_eq!(s.position, before.position);
        assert!(!s.busy());
    }

    #[test]
    fn the_force_limit_stops_a_moving_stage() {
        let mut s = Stage::new(limits(), 0.0, 0.0);
        s.command_target(0.02, 0.0).unwrap();
        s.advance(0.1);
        assert!(s.check_force(10.0, 0.1).is_none());
        let why = s.check_force(-60.0, 0.1).unwrap();
        let z = s.position;
        s.advance(0.2);
        println!("{why}");
        assert!(why.contains("force_limit") && s.position == z && !s.busy());
    }
}
