//! The `analytic` fidelity: the grip process run against the continuum model alone.
//!
//! The gripper is the hemispherical shell of the continuum model (paper Fig. 5): the object of
//! radius `r_in` pressed into granulate reaching out to `r_out`. The model has no dynamics, so
//! its load cell reads zero until the pull, and during the pull, while the object is still in
//! the gripper, the friction-limited force of Eq. 8 at the current vacuum:
//! `force_z = -F_z(dp)` with `F_z = -r_in^2 p_c(dp) 2 pi (1/2 - mu pi/4)` (a lifting force when
//! `mu > 2/pi`; for `mu < 2/pi` the object is pushed out and the holding force is zero). Contact
//! lasts while the stage is above the gripper's lowest point.

use serde::{Deserialize, Serialize};

use super::process::{GripCycle, GripProcessSpec, Measurement, Phase};
use super::{Fidelity, GripResult, GripSample};
use crate::continuum::HollowSphere;
use crate::error::{check_positive, ConfigError};

/// Control period of the analytic run, s.
pub const ANALYTIC_CONTROL_PERIOD: f64 = 1e-4;

/// The continuum gripper (validated by [`AnalyticGripper::validate`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnalyticGripper {
    /// Object radius r_in, m.
    pub object_radius: f64,
    /// Gripper (bag) radius r_out, m.
    pub gripper_radius: f64,
    /// Poisson's ratio of the jammed granulate as a bulk. Valid: (-1, 0.5].
    pub bulk_poisson_ratio: f64,
    /// Friction coefficient between membrane and object. Valid: [0, inf).
    pub friction: f64,
}

impl AnalyticGripper {
    /// The hollow sphere of the model (E = 1 Pa: the counterpressure does not depend on it).
    pub fn validate(&self, field: &str) -> Result<HollowSphere, ConfigError> {
        crate::error::check_non_negative(&format!("{field}.friction"), self.friction)?;
        check_positive(&format!("{field}.object_radius"), self.object_radius)?;
        HollowSphere::new(
            self.object_radius,
            self.gripper_radius,
            1.0,
            self.bulk_poisson_ratio,
        )
        .map_err(|e| prefix(e, field))
    }

    /// Eq. 8 at vacuum `dp` (Pa), N (positive: held).
    pub fn holding_force(&self, dp: f64) -> f64 {
        let shell = HollowSphere {
            r_in: self.object_radius,
            r_out: self.gripper_radius,
            youngs_modulus: 1.0,
            poisson_ratio: self.bulk_poisson_ratio,
        };
        shell.holding_force(dp, self.friction)
    }

    /// Eq. 8 over a cap of half-angle `wrap` (rad, from the object's top) instead of the whole
    /// upper hemisphere, at vacuum `dp` (Pa) with this model's counterpressure, N (positive:
    /// held; negative: the cap presses the object out): [`crate::continuum::cap_holding_force`].
    pub fn cap_holding_force(&self, dp: f64, wrap: f64) -> f64 {
        let shell = HollowSphere {
            r_in: self.object_radius,
            r_out: self.gripper_radius,
            youngs_modulus: 1.0,
            poisson_ratio: self.bulk_poisson_ratio,
        };
        crate::continuum::cap_holding_force(
            self.object_radius,
            shell.counterpressure(dp),
            self.friction,
            wrap,
        )
    }
}

/// What the continuum gripper exerts on the object for a given stage state and vacuum: the
/// plant behind the `analytic` fidelity of the `gripper_sim` node, which (unlike
/// [`run_analytic`]) does not know the phase of the process and sees only the stage and the pump.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalyticLoad {
    /// Force of the stage on the object along +z, N (negative while held during a pull).
    pub force_z: f64,
    /// The object is inside the gripper (stage position >= 0).
    pub in_contact: bool,
}

impl AnalyticGripper {
    /// The load at stage position `stage_position` (m, the object's top above the gripper's
    /// lowest point), stage velocity `stage_velocity` (m/s, +z towards the gripper) and pressure
    /// difference `dp` (Pa, ambient minus inside).
    ///
    /// The continuum model is quasi-static and knows only the jammed state: the granulate holds
    /// the object with the friction-limited force of Eq. 8 when it is evacuated (`dp > 0`), the
    /// object is inside (`stage_position >= 0`) and the stage pulls it out (`stage_velocity < 0`);
    /// in every other state (fluidized, pushing in, at rest) the model gives no force. Non-finite
    /// input is refused with the name of the input.
    pub fn load(
        &self,
        stage_position: f64,
        stage_velocity: f64,
        dp: f64,
    ) -> Result<AnalyticLoad, ConfigError> {
        crate::error::check_finite("stage_position", stage_position)?;
        crate::error::check_finite("stage_velocity", stage_velocity)?;
        crate::error::check_finite("pressure_difference", dp)?;
        let in_contact = stage_position >= 0.0;
        let force_z = if in_contact && dp > 0.0 && stage_velocity < 0.0 {
            -self.holding_force(dp).max(0.0)
        } else {
            0.0
        };
        Ok(AnalyticLoad {
            force_z,
            in_contact,
        })
    }
}

fn prefix(e: ConfigError, field: &str) -> ConfigError {
    match e {
        ConfigError::OutOfRange {
            field: f,
            value,
            valid,
        } => ConfigError::OutOfRange {
            field: format!("{field}.{f}"),
            value,
            valid,
        },
        ConfigError::NotFinite {
            field: f,
            value,
            valid,
        } => ConfigError::NotFinite {
            field: format!("{field}.{f}"),
            value,
            valid,
        },
        other => other,
    }
}

/// Runs the grip process against the continuum model. Bad input is refused before anything runs.
pub fn run_analytic(
    gripper: &AnalyticGripper,
    process: &GripProcessSpec,
) -> Result<GripResult, ConfigError> {
    gripper.validate("analytic")?;
    process.validate("process", gripper.gripper_radius)?;
    let dt = ANALYTIC_CONTROL_PERIOD;
    let mut cycle = GripCycle::new(*process, 0.0);
    // Stage position: the object's top relative to the gripper's lowest point, m.
    let mut stage = -process.approach_gap;
    let mut signal = Vec::new();
    let mut time = 0.0;
    let mut command = None;
    // Bounded: every phase has a time or travel limit; this is a safety net.
    let horizon = 1e6 as usize;
    for _ in 0..horizon {
        let in_contact = stage >= 0.0;
        let dp = command.map_or(-process.fluidize_overpressure, |c: super::Command| {
            c.pressure_difference
        });
        let force_z = if cycle.phase() == Phase::Pull && in_contact {
            -gripper.holding_force(dp.max(0.0))
        } else {
            0.0
        };
        let m = Measurement {
            time,
            stage_position: stage,
            force_z,
            in_contact,
        };
        let c = cycle.update(&m, dt);
        signal.push(GripSample {
            time,
            force_z,
            stage_position: stage,
            pressure_difference: dp,
            phase: cycle.phase(),
            bag_volume: f64::NAN,
            wrap_angle_deg: f64::NAN,
        });
        if cycle.phase() == Phase::Done {
            break;
        }
        stage += c.stage_velocity * dt;
        time += dt;
        command = Some(c);
    }
    Ok(GripResult::from_cycle(
        Fidelity::Analytic,
        &cycle,
        gripper.holding_force(process.vacuum_pressure),
        signal,
        time,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::continuum::CRITICAL_FRICTION;
    use std::f64::consts::FRAC_PI_2;

    fn gripper(friction: f64) -> AnalyticGripper {
        AnalyticGripper {
            object_radius: 0.01,
            gripper_radius: 0.04,
            bulk_poisson_ratio: 0.3,
            friction,
        }
    }

    #[test]
    fn analytic_cycle_runs_every_phase_and_holds_with_eq_8_above_critical_friction() {
        let process = super::super::process::tests::spec();
        for mu in [
            0.3,
            CRITICAL_FRICTION - 1e-3,
            CRITICAL_FRICTION + 1e-3,
            1.16,
        ] {
            let r = run_analytic(&gripper(mu), &process).unwrap();
            let phases: Vec<Phase> = r.phases.iter().map(|b| b.phase).collect();
            assert_eq!(phases, Phase::ALL.to_vec());
            assert!(r.valid() && r.released);
            let eq8 = gripper(mu).holding_force(90e3).max(0.0);
            println!(
                "mu {mu:.4}: holding {:.6} N, Eq. 8 at 90 kPa {eq8:.6} N, phases {:?}",
                r.holding_force, r.phases
            );
            if mu < CRITICAL_FRICTION {
                assert_eq!(r.holding_force, 0.0);
            } else {
                // The pull starts after 5 pump time constants and the settle window: dp is
                // within 0.7 % of p_vac.
                assert!(eq8 > 0.0);
                assert!(r.holding_force > 0.99 * eq8 && r.holding_force <= eq8 * (1.0 + 1e-12));
            }
        }
    }

    #[test]
    fn cap_holding_force_is_eq_8_over_the_hemisphere_and_changes_sign_at_the_critical_wrap() {
        let g = gripper(1.16);
        let (hemisphere, eq8) = (g.cap_holding_force(90e3, FRAC_PI_2), g.holding_force(90e3));
        let critical = crate::continuum::critical_wrap_angle(1.16).unwrap();
        let (below, above) = (
            g.cap_holding_force(90e3, critical - 1e-3),
            g.cap_holding_force(90e3, critical + 1e-3),
        );
        println!(
            "cap at 90 deg {hemisphere:.9} N, Eq. 8 {eq8:.9} N; at the critical wrap {:.3} deg \
             -/+ 1 mrad: {below:.3e} / {above:.3e} N; 0 deg: {} N",
            critical.to_degrees(),
            g.cap_holding_force(90e3, 0.0)
        );
        assert!((hemisphere - eq8).abs() <= 1e-12 * eq8);
        assert!(below < 0.0 && above > 0.0);
        assert_eq!(g.cap_holding_force(90e3, 0.0), 0.0);
    }

    #[test]
    fn analytic_load_holds_only_when_jammed_inside_and_pulled() {
        let g = gripper(1.16);
        let eq8 = g.holding_force(90e3);
        let held = g.load(0.01, -0.1, 90e3).unwrap();
        println!("held: {held:?}, Eq. 8 {eq8} N");
        assert!(held.in_contact && held.force_z == -eq8 && eq8 > 0.0);
        for (z, v, dp) in [
            (0.01, 0.1, 90e3),
            (0.01, 0.0, 90e3),
            (0.01, -0.1, -1e3),
            (-1e-4, -0.1, 90e3),
        ] {
            let l = g.load(z, v, dp).unwrap();
            assert_eq!(l.force_z, 0.0, "z {z} v {v} dp {dp}");
            assert_eq!(l.in_contact, z >= 0.0);
        }
        // Below the critical friction the object is pushed out: no holding force.
        assert_eq!(gripper(0.3).load(0.01, -0.1, 90e3).unwrap().force_z, 0.0);
        let e = g.load(0.01, -0.1, f64::NAN).unwrap_err();
        assert!(e.to_string().contains("pressure_difference"), "{e}");
    }

    #[test]
    fn analytic_input_is_checked_before_running() {
        let mut g = gripper(1.16);
        g.gripper_radius = 0.005;
        let e = run_analytic(&g, &super::super::process::tests::spec()).unwrap_err();
        assert!(e.to_string().contains("analytic.r_out"), "{e}");
        let mut p = super::super::process::tests::spec();
        p.pull_distance = 0.001;
        let e = run_analytic(&gripper(1.16), &p).unwrap_err();
        assert!(e.to_string().contains("process.pull_distance"), "{e}");
    }
}
