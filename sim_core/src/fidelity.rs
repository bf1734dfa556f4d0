//! Fidelity levels: how much physics a run models ("model no more than a scene needs").
//!
//! A level is a [`Recipe`] of savings applied to a scene as written (the `full` level). Each
//! saving is justified by a measurement, `jamgrip speed-accuracy --scene S`, which runs every
//! level over time steps of 0.05 to 0.8 of the critical step and reports the wall time and the
//! error of the scene's headline number against `full` at the finest step (README, "Fidelity
//! levels"). Each scene names the cheapest level within its stated error bound
//! (`default_fidelity` in its YAML); the CLI and `gripper_sim` use it unless told otherwise.

use serde::{Deserialize, Serialize};

/// A fidelity level, cheapest first in [`Fidelity::ALL`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Fidelity {
    /// The continuum model only (Eqs. 3 and 8): instant, no dynamics.
    Analytic,
    /// The interactive DEM level: coarse-grained spheres, a coarser membrane, mass scaling in
    /// the quasi-static phases and a larger step; runs at least as fast as real time.
    Coarse,
    /// Coarse-grained spheres and a coarser membrane only, at the default step.
    Medium,
    /// DEM at the paper's resolution, as the scene is written.
    Full,
}

impl Fidelity {
    /// Every level, cheapest first.
    pub const ALL: [Fidelity; 4] = [
        Fidelity::Analytic,
        Fidelity::Coarse,
        Fidelity::Medium,
        Fidelity::Full,
    ];

    /// Lower-case name, as on the command line and in parameter files.
    pub fn name(self) -> &'static str {
        match self {
            Fidelity::Analytic => "analytic",
            Fidelity::Coarse => "coarse",
            Fidelity::Medium => "medium",
            Fidelity::Full => "full",
        }
    }
}

impl std::fmt::Display for Fidelity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Fidelity {
    type Err = crate::ConfigError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Fidelity::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| crate::ConfigError::UnknownReference {
                field: "fidelity".into(),
                what: "fidelity level (analytic, coarse, medium, full)",
                name: s.into(),
            })
    }
}

/// The savings of a DEM level against the scene as written. The identity is `full`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Recipe {
    /// Sphere radius x this (coarse graining: about `scale^-3` as many spheres, and a critical
    /// step `scale` times longer, since both the Rayleigh and the Hertz time grow with r).
    pub particle_radius_scale: f64,
    /// The membrane's icosphere level at most (level 2: 162 vertices, 320 triangles; the
    /// spring constant does not depend on the level, so the sheet keeps its stiffness).
    pub membrane_level: Option<u32>,
    /// Inertia x this in the quasi-static grip process after settling, gravity / this
    /// ([`crate::dem::DemWorld::scale_inertia`]); 1 = none.
    pub process_mass_scale: f64,
    /// The time step as a fraction of the critical step; `None`: the default
    /// ([`crate::dem::timestep::DEFAULT_STEP_FRACTION`]).
    pub time_step_fraction: Option<f64>,
}

impl Recipe {
    /// No saving: the scene as written.
    pub const FULL: Recipe = Recipe {
        particle_radius_scale: 1.0,
        membrane_level: None,
        process_mass_scale: 1.0,
        time_step_fraction: None,
    };
}

/// Relative error of `value` against `reference`: `|value - reference| / |reference|`; 0 when
/// both are 0 and infinite when only the reference is; NaN when either is not finite (a failed
/// run has no error).
pub fn relative_error(value: f64, reference: f64) -> f64 {
    if !value.is_finite() || !reference.is_finite() {
        f64::NAN
    } else if reference == 0.0 {
        if value == 0.0 {
            0.0
        } else {
            f64::INFINITY
        }
    } else {
        (value - reference).abs() / reference.abs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_list_the_levels() {
        for f in Fidelity::ALL {
            assert_eq!(f.name().parse::<Fidelity>().unwrap(), f);
        }
        let e = "best".parse::<Fidelity>().unwrap_err().to_string();
        assert!(e.contains("fidelity") && e.contains("medium"), "{e}");
    }

    #[test]
    fn relative_error_cases() {
        assert_eq!(relative_error(1.1, 1.0), 0.10000000000000009);
        assert_eq!(relative_error(0.0, 0.0), 0.0);
        assert!(relative_error(1.0, 0.0).is_infinite());
        assert!(relative_error(f64::NAN, 1.0).is_nan());
    }
}
