//! Continuum model of the jamming gripper: a linear elastic hollow sphere (the jammed granulate)
//! around a rigid sphere (the object), evacuated so that `p_vac` acts on both of its faces
//! (paper section "Continuum mechanical description", Eqs. 1, 3 and 8).
//!
//! NOTE: Eq. 3 (label eq:pc) as printed in the paper,
//! `p_c = p_vac (2 - rho^3)(2 nu - 1) / (2 (1 - 2 nu) + rho^3 (1 + nu))` with `rho = r_out/r_in`,
//! does not satisfy the paper's own constraint `u(r_in) = 0` (Eq. 2) under its displacement field
//! Eq. 1: at rho = 1.1, nu = 0.3 it leaves `u(r_in) = -1.4e-4 m` for E = 1e7 Pa, p_vac = 90 kPa.
//! Solving Eq. 1 with `p_in = p_vac + p_c`, `p_out = p_vac`, `u(r_in) = 0` gives
//! `p_c = 2 p_vac (rho^3 - 1)(1 - 2 nu) / (2 (1 - 2 nu) + (1 + nu) rho^3)` ([`counterpressure`]),
//! which is positive for every rho > 1 when nu < 1/2: a shell loaded by the same pressure on both
//! faces is in uniform hydrostatic compression, its cavity shrinks like the material, and any
//! rigid inclusion is squeezed. The only sign line is nu = 1/2; the line rho = 2^(1/3) belongs
//! to the printed formula ([`counterpressure_as_published`], kept for Fig. 6 comparisons).

use crate::error::{check_positive, check_range, ConfigError};

/// The critical friction coefficient `mu_c = 2/pi` below which Eq. 8 pushes the object out.
pub const CRITICAL_FRICTION: f64 = std::f64::consts::FRAC_2_PI;

/// Geometry and material of the hollow sphere (validated by [`HollowSphere::new`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HollowSphere {
    /// Inner radius r_in, m (the object's radius).
    pub r_in: f64,
    /// Outer radius r_out > r_in, m.
    pub r_out: f64,
    /// Young's modulus of the bulk, Pa.
    pub youngs_modulus: f64,
    /// Poisson's ratio of the bulk, in (-1, 0.5].
    pub poisson_ratio: f64,
}

impl HollowSphere {
    /// Validates: `0 < r_in < r_out`, `E > 0`, `nu` in (-1, 0.5], all finite.
    pub fn new(
        r_in: f64,
        r_out: f64,
        youngs_modulus: f64,
        poisson_ratio: f64,
    ) -> Result<Self, ConfigError> {
        let r_in = check_positive("r_in", r_in)?;
        let r_out = check_positive("r_out", r_out)?;
        if r_out <= r_in {
            return Err(ConfigError::OutOfRange {
                field: "r_out".into(),
                value: r_out,
                valid: "(r_in, inf): the outer radius must exceed the inner one",
            });
        }
        Ok(HollowSphere {
            r_in,
            r_out,
            youngs_modulus: check_positive("youngs_modulus", youngs_modulus)?,
            poisson_ratio: check_range(
                "poisson_ratio",
                poisson_ratio,
                -1.0,
                true,
                0.5,
                false,
                "(-1, 0.5]",
            )?,
        })
    }

    /// Radial displacement u(r) (m, positive outward) for pressures `p_in` on the inner and `p_out`
    /// on the outer face (Pa, positive compressive), paper Eq. 1 (Bower 2009):
    /// `u = [2 (p_in r_in^3 - p_out r_out^3)(1 - 2 nu) r^3 + (p_in - p_out)(1 + nu) r_out^3 r_in^3]
    ///      / (2 E (r_out^3 - r_in^3) r^2)`.
    pub fn displacement(&self, r: f64, p_in: f64, p_out: f64) -> f64 {
        let (a3, b3, nu) = (self.r_in.powi(3), self.r_out.powi(3), self.poisson_ratio);
        (2.0 * (p_in * a3 - p_out * b3) * (1.0 - 2.0 * nu) * r.powi(3)
            + (p_in - p_out) * (1.0 + nu) * b3 * a3)
            / (2.0 * self.youngs_modulus * (b3 - a3) * r * r)
    }

    /// Counterpressure of the rigid object (Pa) under vacuum `p_vac` (Pa): [`counterpressure`].
    pub fn counterpressure(&self, p_vac: f64) -> f64 {
        counterpressure(self.r_out / self.r_in, self.poisson_ratio, p_vac)
    }

    /// Holding force (N, positive: the object is held) for friction `mu`: [`holding_force`].
    pub fn holding_force(&self, p_vac: f64, friction: f64) -> f64 {
        holding_force(self.r_in, self.counterpressure(p_vac), friction)
    }
}

/// Counterpressure `p_c` (Pa) on a rigid sphere inside an evacuated hollow sphere of radius ratio
/// `rho = r_out / r_in > 1` and Poisson's ratio `nu`, from Eq. 1 with `u(r_in) = 0`:
/// `p_c = 2 p_vac (rho^3 - 1)(1 - 2 nu) / (2 (1 - 2 nu) + (1 + nu) rho^3)`. Independent of E.
pub fn counterpressure(radius_ratio: f64, poisson_ratio: f64, p_vac: f64) -> f64 {
    let (c, nu) = (radius_ratio.powi(3), poisson_ratio);
    2.0 * p_vac * (c - 1.0) * (1.0 - 2.0 * nu) / (2.0 * (1.0 - 2.0 * nu) + (1.0 + nu) * c)
}

/// Eq. 3 of the paper exactly as printed (see the module note: it does not satisfy Eq. 2):
/// `p_vac (2 - rho^3)(2 nu - 1) / (2 (1 - 2 nu) + rho^3 (1 + nu))`, Pa.
pub fn counterpressure_as_published(radius_ratio: f64, poisson_ratio: f64, p_vac: f64) -> f64 {
    let (c, nu) = (radius_ratio.powi(3), poisson_ratio);
    p_vac * (2.0 - c) * (2.0 * nu - 1.0) / (2.0 * (1.0 - 2.0 * nu) + c * (1.0 + nu))
}

/// Holding force of the hemispherical gripper, paper Eq. 8 (label eq:fz), N:
/// `F_z = -r_in^2 p_c 2 pi (1/2 - mu pi / 4)`. Positive (upward: the object is held) when
/// `p_c > 0` and `mu > 2/pi`; negative when the object is pressed out.
pub fn holding_force(r_in: f64, counterpressure: f64, friction: f64) -> f64 {
    -r_in
        * r_in
        * counterpressure
        * 2.0
        * std::f64::consts::PI
        * (0.5 - friction * std::f64::consts::PI / 4.0)
}

/// Holding force (N, positive: held) of a contact that covers only a cap of the object's upper
/// hemisphere or reaches past its equator, of half-angle `wrap` (rad, in (0, pi], measured
/// from the top): Eq. 8's
/// integration over the cap instead of the whole hemisphere. With a uniform normal pressure
/// `p` (Pa) on the cap and the friction at its Coulomb limit `mu p` along the surface against
/// the pull, the pressure pushes the object out with `p pi r^2 sin^2(wrap)` and the friction
/// holds it with `mu p 2 pi r^2 (wrap/2 - sin(2 wrap)/4)`, so
/// `F = p r^2 pi [mu (wrap - sin(wrap) cos(wrap)) - sin^2(wrap)]`.
/// At `wrap = pi/2` this is Eq. 8 ([`holding_force`]). Past the equator the same integrals
/// hold (the pressure on the lower part pushes the object back in, so the push-out falls as
/// `sin^2`), up to `mu p pi^2 r^2` for the whole sphere, the hollow-sphere model's own geometry.
pub fn cap_holding_force(r_in: f64, pressure: f64, friction: f64, wrap: f64) -> f64 {
    let (sn, cs) = wrap.sin_cos();
    pressure * r_in * r_in * std::f64::consts::PI * (friction * (wrap - sn * cs) - sn * sn)
}

/// The smallest wrap half-angle (rad) from which a pressed cap holds the object
/// ([`cap_holding_force`] > 0) for friction `mu`; `None` when not even the whole upper
/// hemisphere holds (`mu <= 2/pi`, Eq. 8's critical friction). The bracket of the sign change
/// is `(atan(1/mu), pi/2]`: below `atan(1/mu)` the bracket term falls with the wrap, above it
/// rises; bisection to 1e-15 rad.
pub fn critical_wrap_angle(friction: f64) -> Option<f64> {
    if !(friction.is_finite() && friction > CRITICAL_FRICTION) {
        return None;
    }
    let f = |w: f64| cap_holding_force(1.0, 1.0, friction, w);
    let (mut lo, mut hi) = ((1.0 / friction).atan(), std::f64::consts::FRAC_PI_2);
    while hi - lo > 1e-15 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cap_to_the_equator_is_eq_8_and_smaller_caps_hold_less() {
        let (r, p) = (0.01, 54e3);
        for mu in [0.0, 0.3, CRITICAL_FRICTION, 1.0, 1.16, 2.0] {
            let cap = cap_holding_force(r, p, mu, std::f64::consts::FRAC_PI_2);
            let eq8 = holding_force(r, p, mu);
            println!("mu {mu}: cap to 90 deg {cap} N, Eq. 8 {eq8} N");
            assert!((cap - eq8).abs() <= 1e-12 * eq8.abs().max(1.0));
        }
        // For mu = 1.16 the holding force grows with the wrap beyond atan(1/mu).
        let w: Vec<f64> = (0..=18)
            .map(|k| (50.0 + 2.5 * k as f64).to_radians())
            .collect();
        let f: Vec<f64> = w
            .iter()
            .map(|&a| cap_holding_force(r, p, 1.16, a))
            .collect();
        assert!(f.windows(2).all(|x| x[1] > x[0]), "{f:?}");
        // Past the equator: no net push-out over the whole sphere, friction all round.
        let whole = cap_holding_force(r, p, 1.16, std::f64::consts::PI);
        let expected = 1.16 * p * std::f64::consts::PI.powi(2) * r * r;
        println!("whole sphere: {whole} N, mu p pi^2 r^2 = {expected} N");
        assert!((whole - expected).abs() <= 1e-12 * expected);
        assert!(cap_holding_force(r, p, 1.16, 100f64.to_radians()) > holding_force(r, p, 1.16));
    }

    #[test]
    fn the_critical_wrap_angle_separates_pushing_out_from_holding() {
        for mu in [0.7, 1.0, 1.16, 2.0, 10.0] {
            let c = critical_wrap_angle(mu).expect("held above mu_c");
            let f = |w: f64| cap_holding_force(1.0, 1.0, mu, w);
            println!("mu {mu}: critical wrap {:.6} deg", c.to_degrees());
            assert!(f(c - 1e-6) < 0.0 && f(c + 1e-6) > 0.0);
            assert!(c > (1.0 / mu).atan() && c <= std::f64::consts::FRAC_PI_2);
        }
        // The paper's membrane friction: a cap must reach about 62 degrees.
        let c = critical_wrap_angle(1.16).unwrap().to_degrees();
        assert!((c - 62.0).abs() < 1.0, "{c}");
        // Just above mu_c only the whole hemisphere holds.
        let c = critical_wrap_angle(CRITICAL_FRICTION * (1.0 + 1e-9)).unwrap();
        assert!((c - std::f64::consts::FRAC_PI_2).abs() < 1e-3, "{c}");
        for mu in [0.0, 0.5, CRITICAL_FRICTION, f64::NAN] {
            assert_eq!(critical_wrap_angle(mu), None, "mu {mu}");
        }
    }

    const P_VAC: f64 = 90e3;

    /// The constraint of Eq. 2, u(r_in) = 0 with p_in = p_vac + p_c, holds for the solved p_c
    /// and fails for the printed Eq. 3.
    #[test]
    fn counterpressure_satisfies_the_rigid_inclusion_constraint() {
        for rho in [1.05, 1.2, 2f64.cbrt(), 1.5, 1.7, 3.0] {
            for nu in [-0.5, 0.0, 0.245, 0.33, 0.45, 0.5] {
                let s = HollowSphere::new(0.02, 0.02 * rho, 1e7, nu).expect("valid");
                let pc = s.counterpressure(P_VAC);
                let u = s.displacement(s.r_in, P_VAC + pc, P_VAC);
                // Scale: the displacement without the inclusion.
                let free = s.displacement(s.r_in, P_VAC, P_VAC).abs().max(1e-30);
                assert!(
                    u.abs() <= 1e-12 * free.max(1e-12),
                    "rho {rho} nu {nu}: u(r_in) = {u:e}"
                );
                let printed = counterpressure_as_published(rho, nu, P_VAC);
                let u_printed = s.displacement(s.r_in, P_VAC + printed, P_VAC);
                if nu < 0.5 {
                    println!("rho {rho:.4} nu {nu}: p_c {pc:.2} Pa; printed Eq. 3 {printed:.2} Pa leaves u(r_in) = {u_printed:.3e} m");
                    assert!(
                        u_printed.abs() > 1e-3 * free,
                        "the printed form should miss the constraint"
                    );
                }
            }
        }
    }

    /// Closed form against an independent evaluation (the free-cavity displacement divided by the
    /// inclusion's compliance), to 1e-12 relative.
    #[test]
    fn counterpressure_matches_an_independent_derivation() {
        for (rho, nu) in [(1.3, 0.2), (1.7, 0.245), (2.5, 0.4), (1.1, -0.3)] {
            let s = HollowSphere::new(0.02, 0.02 * rho, 3e6, nu).expect("valid");
            // u(r_in) is linear in p_in: p_c = -u_free / (du/dp_in).
            let u_free = s.displacement(s.r_in, P_VAC, P_VAC);
            let slope = s.displacement(s.r_in, P_VAC + 1.0, P_VAC) - u_free;
            let independent = -u_free / slope;
            let pc = s.counterpressure(P_VAC);
            let rel = ((pc - independent) / pc).abs();
            println!(
                "rho {rho} nu {nu}: p_c {pc:.6} Pa, independent {independent:.6} Pa, rel {rel:.1e}"
            );
            assert!(rel < 1e-9, "relative difference {rel:e}");
        }
    }

    #[test]
    fn signs_and_limits() {
        // Squeezing for every rho > 1 when nu < 1/2; zero at nu = 1/2; negative above (auxetic-free
        // side is excluded by validation, so check the function itself).
        for rho in [1.1, 2f64.cbrt() * 0.99, 2f64.cbrt() * 1.01, 2.0] {
            assert!(counterpressure(rho, 0.3, P_VAC) > 0.0);
            assert!(counterpressure(rho, 0.5, P_VAC).abs() < 1e-9);
            assert!(counterpressure(rho, 0.55, P_VAC) < 0.0);
        }
        // The printed form changes sign at rho = 2^(1/3) (its white line in Fig. 6).
        let c = 2f64.cbrt();
        assert!(counterpressure_as_published(c * 0.99, 0.3, P_VAC) < 0.0);
        assert!(counterpressure_as_published(c * 1.01, 0.3, P_VAC) > 0.0);
        // E does not enter p_c.
        let a = HollowSphere::new(0.02, 0.034, 1e6, 0.3)
            .unwrap()
            .counterpressure(P_VAC);
        let b = HollowSphere::new(0.02, 0.034, 1e10, 0.3)
            .unwrap()
            .counterpressure(P_VAC);
        assert_eq!(a, b);
    }

    #[test]
    fn holding_force_vanishes_at_critical_friction() {
        let s = HollowSphere::new(0.01, 0.04, 1e7, 0.3).unwrap();
        let f = s.holding_force(P_VAC, CRITICAL_FRICTION);
        assert!(f.abs() < 1e-12 * s.counterpressure(P_VAC) * s.r_in * s.r_in);
        assert!(s.holding_force(P_VAC, 1.16) > 0.0, "held above mu_c");
        assert!(s.holding_force(P_VAC, 0.3) < 0.0, "pressed out below mu_c");
        // Eq. 8 by hand.
        let mu = 1.16;
        let expect = -0.01f64.powi(2)
            * s.counterpressure(P_VAC)
            * 2.0
            * std::f64::consts::PI
            * (0.5 - mu * std::f64::consts::PI / 4.0);
        assert!((s.holding_force(P_VAC, mu) - expect).abs() <= 1e-12 * expect.abs());
    }

    #[test]
    fn bad_geometry_and_material_are_rejected_with_the_field() {
        for (args, field) in [
            ((0.02, 0.02, 1e7, 0.3), "r_out"),
            ((0.02, 0.01, 1e7, 0.3), "r_out"),
            ((-0.02, 0.03, 1e7, 0.3), "r_in"),
            ((0.02, 0.03, 1e7, 0.51), "poisson_ratio"),
            ((0.02, 0.03, 1e7, -1.0), "poisson_ratio"),
            ((0.02, 0.03, f64::NAN, 0.3), "youngs_modulus"),
            ((0.02, f64::INFINITY, 1e7, 0.3), "r_out"),
        ] {
            let err = HollowSphere::new(args.0, args.1, args.2, args.3).expect_err("rejected");
            println!("{err}");
            assert!(err.to_string().starts_with(field), "{err}");
        }
        assert!(
            HollowSphere::new(0.02, 0.03, 1e7, 0.5).is_ok(),
            "nu = 1/2 is valid"
        );
    }
}
