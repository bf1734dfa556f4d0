//! The load-cell processing of `force_estimator`: a first-order low-pass of the wrench
//! (cutoff `f_c`: `y += (1 - exp(-2 pi f_c dt)) (x - y)` with `dt` from the stamps), a tare
//! offset, contact detection with hysteresis (on above `contact_threshold`, off below half of
//! it), and the peak pulling force `max(-force_z)` since the last reset; a release (contact
//! ending) closes a grip and reports its peak as the holding force.

/// One processed sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Filtered, tared force and torque (N, N m).
    pub force: [f64; 3],
    pub torque: [f64; 3],
    pub contact: bool,
    /// `Some(peak)` when this sample ended a contact that pulled (N).
    pub released_with: Option<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ForceEstimator {
    /// Hz
    pub cutoff_frequency: f64,
    /// N
    pub contact_threshold: f64,
    filtered: Option<([f64; 3], [f64; 3])>,
    offset: ([f64; 3], [f64; 3]),
    last_time: f64,
    contact: bool,
    /// Largest pulling force since the last reset, N (>= 0).
    pub peak: f64,
}

impl ForceEstimator {
    pub fn new(cutoff_frequency: f64, contact_threshold: f64) -> Self {
        ForceEstimator {
            cutoff_frequency,
            contact_threshold,
            filtered: None,
            offset: ([0.0; 3], [0.0; 3]),
            last_time: 0.0,
            contact: false,
            peak: 0.0,
        }
    }

    /// Filters the sample stamped `time` (s). Non-finite samples are refused (the previous
    /// state is kept).
    pub fn update(
        &mut self,
        time: f64,
        force: [f64; 3],
        torque: [f64; 3],
    ) -> Result<Estimate, String> {
        if !force.iter().chain(torque.iter()).all(|v| v.is_finite()) || !time.is_finite() {
            return Err(format!(
                "non-finite load cell sample at t = {time} s: {force:?} {torque:?}"
            ));
        }
        let (f, m) = match self.filtered {
            None => (force, torque),
            Some((f0, m0)) => {
                let dt = (time - self.last_time).max(0.0);
                let a = 1.0 - (-2.0 * std::f64::consts::PI * self.cutoff_frequency * dt).exp();
                let mix = |y: [f64; 3], x: [f64; 3]| [0, 1, 2].map(|k| y[k] + a * (x[k] - y[k]));
                (mix(f0, force), mix(m0, torque))
            }
        };
        self.filtered = Some((f, m));
        self.last_time = time;
        let sub = |a: [f64; 3], b: [f64; 3]| [0, 1, 2].map(|k| a[k] - b[k]);
        let (ft, mt) = (sub(f, self.offset.0), sub(m, self.offset.1));
        let magnitude = ft[2].abs();
        let was = self.contact;
        self.contact = if was {
            magnitude > 0.5 * self.contact_threshold
        } else {
            magnitude > self.contact_threshold
        };
        if self.contact {
            self.peak = self.peak.max(-ft[2]);
        }
        let released_with = (was && !self.contact && self.peak > 0.0).then_some(self.peak);
        Ok(Estimate {
            force: ft,
            torque: mt,
            contact: self.contact,
            released_with,
        })
    }

    /// Takes the current filtered load as zero.
    pub fn tare(&mut self) {
        if let Some(f) = self.filtered {
            self.offset = f;
        }
    }

    pub fn reset_peak(&mut self) {
        self.peak = 0.0;
    }

    pub fn contact(&self) -> bool {
        self.contact
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filter_has_its_time_constant_and_a_release_reports_the_peak() {
        let mut e = ForceEstimator::new(50.0, 0.05);
        e.update(0.0, [0.0, 0.0, 0.2], [0.0; 3]).unwrap();
        e.tare();
        // A pull of 2 N as a step: after one time constant 1/(2 pi 50) s, 63.2 %.
        let tau = 1.0 / (2.0 * std::f64::consts::PI * 50.0);
        let n = 1000;
        let mut last = None;
        for k in 1..=n {
            last = Some(
                e.update(k as f64 * tau / n as f64, [0.0, 0.0, 0.2 - 2.0], [0.0; 3])
                    .unwrap(),
            );
        }
        let fz = last.unwrap().force[2];
        println!(
            "after one tau: {fz} N (expected {})",
            -2.0 * (1.0 - (-1.0f64).exp())
        );
        assert!((fz + 2.0 * (1.0 - (-1.0f64).exp())).abs() < 1e-9);
        assert!(last.unwrap().contact);
        let mut released = None;
        for k in 1..=2000 {
            let s = e
                .update(tau + k as f64 * 1e-4, [0.0, 0.0, 0.2], [0.0; 3])
                .unwrap();
            released = released.or(s.released_with);
        }
        let peak = released.expect("a release");
        println!("peak at release {peak} N");
        assert!(peak > 1.26 && peak <= 2.0);
        assert!(e.update(1.0, [f64::NAN, 0.0, 0.0], [0.0; 3]).is_err());
    }
}
