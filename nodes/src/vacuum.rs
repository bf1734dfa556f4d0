//! The pump of `vacuum_controller`: the absolute pressure inside the membrane follows its
//! setpoint as a first-order lag, `dp/dt = (p_set - p) / tau`, integrated exactly between clock
//! ticks, so the pressure at a time does not depend on how often it is evaluated.

/// The three setpoints the services select.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Ambient pressure (`vacuum/vent`).
    Vented,
    /// `max_vacuum` below ambient (`vacuum/evacuate`).
    Evacuated,
    /// `fluidize_pressure` above ambient (`vacuum/fluidize`).
    Fluidized,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Vented => "vented",
            Mode::Evacuated => "evacuated",
            Mode::Fluidized => "fluidized",
        }
    }
}

/// The pump's parameters, Pa and s (validated by the node's parameter ranges).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PumpSpec {
    pub ambient_pressure: f64,
    pub max_vacuum: f64,
    pub time_constant: f64,
    pub fluidize_pressure: f64,
}

/// Pressure state of the membrane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pump {
    pub spec: PumpSpec,
    pub mode: Mode,
    /// Absolute pressure inside, Pa.
    pub pressure: f64,
    /// Time of `pressure`, s.
    pub time: f64,
}

impl Pump {
    /// Vented at `time`.
    pub fn new(spec: PumpSpec, time: f64) -> Pump {
        Pump {
            spec,
            mode: Mode::Vented,
            pressure: spec.ambient_pressure,
            time,
        }
    }

    /// The absolute setpoint of the current mode, Pa.
    pub fn setpoint(&self) -> f64 {
        let s = &self.spec;
        match self.mode {
            Mode::Vented => s.ambient_pressure,
            Mode::Evacuated => s.ambient_pressure - s.max_vacuum,
            Mode::Fluidized => s.ambient_pressure + s.fluidize_pressure,
        }
    }

    /// Advances to `time` (s; earlier times are ignored) and returns the pressure, Pa.
    pub fn advance(&mut self, time: f64) -> f64 {
        let dt = time - self.time;
        if dt > 0.0 {
            let target = self.setpoint();
            self.pressure =
                target + (self.pressure - target) * (-dt / self.spec.time_constant).exp();
            self.time = time;
        }
        self.pressure
    }

    /// Switches the setpoint at `time` (the lag starts from the pressure reached then).
    pub fn set_mode(&mut self, mode: Mode, time: f64) {
        self.advance(time);
        self.mode = mode;
    }

    /// Pressure difference across the membrane, ambient minus inside, Pa.
    pub fn pressure_difference(&self) -> f64 {
        self.spec.ambient_pressure - self.pressure
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lag_is_exact_and_independent_of_the_tick() {
        let spec = PumpSpec {
            ambient_pressure: 101325.0,
            max_vacuum: 90e3,
            time_constant: 0.02,
            fluidize_pressure: 1000.0,
        };
        let mut coarse = Pump::new(spec, 0.0);
        let mut fine = Pump::new(spec, 0.0);
        coarse.set_mode(Mode::Evacuated, 0.0);
        fine.set_mode(Mode::Evacuated, 0.0);
        for k in 1..=1000 {
            fine.advance(k as f64 * 1e-4);
        }
        coarse.advance(0.1);
        let exact = 90e3 * (1.0 - (-0.1f64 / 0.02).exp());
        println!(
            "dp after 5 tau: coarse {} fine {} exact {exact}",
            coarse.pressure_difference(),
            fine.pressure_difference()
        );
        assert!((coarse.pressure_difference() - exact).abs() < 1e-6);
        assert!((fine.pressure_difference() - exact).abs() < 1e-6);
        fine.set_mode(Mode::Fluidized, 0.1);
        fine.advance(10.0);
        assert!((fine.pressure - 102325.0).abs() < 1e-6);
    }
}
