//! Typed errors at the boundaries of the physics core.
//!
//! [`ConfigError`] is returned while a scene or parameter set is loaded and validated: nothing is
//! built from invalid input. [`SimError`] is returned by a running simulation when it detects a
//! state it cannot continue from; the simulation never panics on bad physics.

use thiserror::Error;

/// Invalid input, detected before any simulation state is built. Every variant names the field.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigError {
    /// A numeric field outside its valid range.
    #[error("{field} = {value} is out of range: valid range is {valid}")]
    OutOfRange {
        field: String,
        value: f64,
        valid: &'static str,
    },
    /// A numeric field outside a range that depends on other fields (the range is computed).
    #[error("{field} = {value} is out of range: valid range is {valid}")]
    OutOfDerivedRange {
        field: String,
        value: f64,
        valid: String,
    },
    /// A numeric field that is NaN or infinite.
    #[error("{field} = {value} is not finite: valid range is {valid}")]
    NotFinite {
        field: String,
        value: f64,
        valid: &'static str,
    },
    /// A reference to a material, wall or file entry that does not exist.
    #[error("{field} refers to unknown {what} '{name}'")]
    UnknownReference {
        field: String,
        what: &'static str,
        name: String,
    },
    /// A field that must not be empty.
    #[error("{field} is empty: {why}")]
    Empty { field: String, why: &'static str },
    /// The requested time step is above the critical step and `force_time_step` is not set.
    #[error(
        "{field} = {value:e} s is above the critical time step {limit:e} s \
         (min of Rayleigh {rayleigh:e} s, Hertz contact time {hertz:e} s and membrane springs \
         {membrane:e} s); set force_time_step to run anyway"
    )]
    TimeStepAboveCritical {
        field: String,
        value: f64,
        limit: f64,
        rayleigh: f64,
        hertz: f64,
        membrane: f64,
    },
    /// A file that could not be read.
    #[error("cannot read {path}: {message}")]
    Io { path: String, message: String },
    /// A YAML or CSV document that does not parse.
    #[error("cannot parse {path}: {message}")]
    Parse { path: String, message: String },
    /// The start state is already outside the model (with the stop policy for overlaps).
    #[error("invalid initial state: {0}")]
    InvalidInitialState(String),
    /// The worker threads could not be started.
    #[error("cannot start {threads} worker threads: {message}")]
    ThreadPool { threads: usize, message: String },
}

/// A failure detected while stepping. The state is left as it was when the failure was found,
/// and the world refuses further steps until it is rebuilt.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// A position, velocity or angular velocity became NaN or infinite.
    #[error("non-finite {quantity} of particle {particle} at step {step}")]
    NonFinite {
        particle: usize,
        step: u64,
        quantity: &'static str,
    },
    /// A membrane vertex position or velocity became NaN or infinite.
    #[error("non-finite {quantity} of vertex {vertex} of membrane {membrane} at step {step}")]
    NonFiniteVertex {
        membrane: usize,
        vertex: usize,
        step: u64,
        quantity: &'static str,
    },
    /// A membrane vertex crossed a triangle of its own membrane, with the policy set to stop.
    #[error(
        "membrane {membrane} intersects itself at step {step}: vertex {vertex} crossed triangle \
         {triangle}"
    )]
    SelfIntersection {
        membrane: usize,
        vertex: usize,
        triangle: usize,
        step: u64,
    },
    /// An overlap beyond the valid range of the contact law, with the policy set to stop.
    #[error(
        "invalid regime at step {step}: overlap/radius = {ratio:.4} at particle {particle} \
         exceeds the contact law's valid range {limit}"
    )]
    InvalidOverlap {
        particle: usize,
        step: u64,
        ratio: f64,
        limit: f64,
    },
    /// The total mechanical energy rose beyond the divergence detector's limit in a world that
    /// can only lose energy: the integration is unstable (time step too large for the stiffness).
    #[error(
        "diverging at step {step}: the total energy rose by {gained:.3e} J, beyond the limit \
         {limit:.3e} J of a world that can only lose energy (time step too large for the contact \
         stiffness)"
    )]
    EnergyGrowth { step: u64, gained: f64, limit: f64 },
    /// The world already failed; it must be rebuilt before it steps again.
    #[error("the simulation failed earlier ({0}); rebuild it before stepping")]
    AlreadyFailed(Box<SimError>),
}

/// Checks that `value` is finite and inside `[lo, hi]` / `(lo, hi)` as described by `valid`.
///
/// `lo_open`/`hi_open` select open ends. Used by every validator so messages look the same.
pub(crate) fn check_range(
    field: &str,
    value: f64,
    lo: f64,
    lo_open: bool,
    hi: f64,
    hi_open: bool,
    valid: &'static str,
) -> Result<f64, ConfigError> {
    if !value.is_finite() {
        return Err(ConfigError::NotFinite {
            field: field.to_string(),
            value,
            valid,
        });
    }
    let above_lo = if lo_open { value > lo } else { value >= lo };
    let below_hi = if hi_open { value < hi } else { value <= hi };
    if above_lo && below_hi {
        Ok(value)
    } else {
        Err(ConfigError::OutOfRange {
            field: field.to_string(),
            value,
            valid,
        })
    }
}

/// `ok`, else [`ConfigError::OutOfDerivedRange`] for `field` = `value` with the range `valid()`
/// computed from other fields.
pub(crate) fn check_derived(
    ok: bool,
    field: &str,
    value: f64,
    valid: impl FnOnce() -> String,
) -> Result<(), ConfigError> {
    if ok {
        Ok(())
    } else {
        Err(ConfigError::OutOfDerivedRange {
            field: field.to_string(),
            value,
            valid: valid(),
        })
    }
}

/// `index < len`, for addressing a sphere, membrane, vertex or object; `valid` names the range.
pub(crate) fn check_index(
    field: &str,
    index: usize,
    len: usize,
    valid: &'static str,
) -> Result<usize, ConfigError> {
    if index < len {
        Ok(index)
    } else {
        Err(ConfigError::OutOfRange {
            field: field.to_string(),
            value: index as f64,
            valid,
        })
    }
}

/// `value > 0`, finite.
pub(crate) fn check_positive(field: &str, value: f64) -> Result<f64, ConfigError> {
    check_range(field, value, 0.0, true, f64::INFINITY, true, "(0, inf)")
}

/// A count of at least 1 (steps between checks and the like).
pub(crate) fn check_at_least_one(field: &str, value: u64) -> Result<u64, ConfigError> {
    check_range(
        field,
        value as f64,
        1.0,
        false,
        f64::INFINITY,
        true,
        "[1, inf)",
    )?;
    Ok(value)
}

/// `value >= 0`, finite.
pub(crate) fn check_non_negative(field: &str, value: f64) -> Result<f64, ConfigError> {
    check_range(field, value, 0.0, false, f64::INFINITY, true, "[0, inf)")
}

/// Every component finite.
pub(crate) fn check_finite3(field: &str, v: [f64; 3]) -> Result<[f64; 3], ConfigError> {
    for (k, c) in v.iter().enumerate() {
        if !c.is_finite() {
            return Err(ConfigError::NotFinite {
                field: format!("{field}[{k}]"),
                value: *c,
                valid: "finite",
            });
        }
    }
    Ok(v)
}

/// `value` finite (any sign).
pub(crate) fn check_finite(field: &str, value: f64) -> Result<f64, ConfigError> {
    check_range(
        field,
        value,
        f64::NEG_INFINITY,
        true,
        f64::INFINITY,
        true,
        "finite",
    )
}
