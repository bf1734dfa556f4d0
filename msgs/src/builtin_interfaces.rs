//! `builtin_interfaces`: time stamps and durations.

use crate::message;

message! { "builtin_interfaces/msg/Time", "builtin_interfaces/msg/Time.msg", []
    /// A point in time: seconds and nanoseconds since the epoch (or sim time zero).
    pub struct Time { pub sec: i32, pub nanosec: u32 }
}

message! { "builtin_interfaces/msg/Duration", "builtin_interfaces/msg/Duration.msg", []
    /// A span of time: `sec` may be negative, `nanosec` in [0, 1e9).
    pub struct Duration { pub sec: i32, pub nanosec: u32 }
}

impl Time {
    /// The time `seconds` (finite, >= 0) after zero, rounded down to the nanosecond.
    pub fn from_seconds(seconds: f64) -> Self {
        let total = (seconds.max(0.0) * 1e9).floor() as u64;
        Time {
            sec: (total / 1_000_000_000).min(i32::MAX as u64) as i32,
            nanosec: (total % 1_000_000_000) as u32,
        }
    }

    /// Seconds since zero.
    pub fn seconds(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}

impl Duration {
    /// A duration of `seconds` (finite), nanoseconds normalised into [0, 1e9).
    pub fn from_seconds(seconds: f64) -> Self {
        let total = (seconds * 1e9).round() as i64;
        Duration {
            sec: total.div_euclid(1_000_000_000) as i32,
            nanosec: total.rem_euclid(1_000_000_000) as u32,
        }
    }

    /// The duration in seconds.
    pub fn seconds(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}
