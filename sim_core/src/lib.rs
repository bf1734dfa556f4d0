//! Physics core of the granular jamming gripper suite.
//!
//! Reproduces Götz et al., "Soft particles reinforce robotic grippers" (Granular Matter 2022):
//! the continuum model of the pressurised hollow sphere ([`continuum`]), the DEM with
//! Hertz-Mindlin contacts ([`dem`]), the mass-spring membrane ([`membrane`]) and the scenes they
//! run ([`scene`]). This crate
//! has no clock and no transport: time and time step are arguments.

pub mod charts;
pub mod continuum;
pub mod dem;
pub mod error;
pub mod fidelity;
pub mod grip;
pub mod membrane;
pub mod scene;
pub mod stability;

pub use error::{ConfigError, SimError};
