//! Materials and the per-pair contact constants derived from them.
//!
//! A [`Material`] is validated once at the boundary ([`MaterialSpec::validate`]); the contact
//! law then reads precomputed [`PairConstants`] from a [`ContactTable`] indexed by the two
//! material ids, so the hot loop does no mixing arithmetic.

use serde::{Deserialize, Serialize};

use crate::error::{check_positive, check_range, ConfigError};

/// Index of a material in a [`ContactTable`].
pub type MaterialId = u16;

/// A material as written in a scene file (unvalidated).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Young's modulus E, Pa. Valid: (0, inf).
    pub youngs_modulus: f64,
    /// Poisson's ratio nu. Valid: (-1, 0.5).
    pub poisson_ratio: f64,
    /// Coefficient of normal restitution e. Valid: (0, 1].
    pub restitution: f64,
    /// Coulomb friction coefficient mu. Valid: [0, inf).
    pub friction: f64,
    /// Density rho, kg/m^3. Valid: (0, inf). Walls ignore it.
    pub density: f64,
}

/// A validated material. Construct with [`MaterialSpec::validate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Young's modulus E, Pa.
    pub youngs_modulus: f64,
    /// Poisson's ratio nu.
    pub poisson_ratio: f64,
    /// Coefficient of normal restitution e.
    pub restitution: f64,
    /// Coulomb friction coefficient mu.
    pub friction: f64,
    /// Density rho, kg/m^3.
    pub density: f64,
}

impl MaterialSpec {
    /// Validates every field; `field` is the dotted path used in error messages
    /// (for example `materials.glass`).
    pub fn validate(&self, field: &str) -> Result<Material, ConfigError> {
        Ok(Material {
            youngs_modulus: check_positive(
                &format!("{field}.youngs_modulus"),
                self.youngs_modulus,
            )?,
            poisson_ratio: check_range(
                &format!("{field}.poisson_ratio"),
                self.poisson_ratio,
                -1.0,
                true,
                0.5,
                true,
                "(-1, 0.5)",
            )?,
            restitution: check_range(
                &format!("{field}.restitution"),
                self.restitution,
                0.0,
                true,
                1.0,
                false,
                "(0, 1]",
            )?,
            friction: check_range(
                &format!("{field}.friction"),
                self.friction,
                0.0,
                false,
                f64::INFINITY,
                true,
                "[0, inf)",
            )?,
            density: check_positive(&format!("{field}.density"), self.density)?,
        })
    }
}

impl Material {
    /// Shear modulus G = E / (2 (1 + nu)), Pa.
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Compliance term of the effective Young's modulus, (1 - nu^2) / E, 1/Pa.
    fn normal_compliance(&self) -> f64 {
        (1.0 - self.poisson_ratio * self.poisson_ratio) / self.youngs_modulus
    }

    /// Compliance term of the effective shear modulus, 2 (2 - nu)(1 + nu) / E, 1/Pa
    /// (the Mindlin form LIGGGHTS uses).
    fn shear_compliance(&self) -> f64 {
        2.0 * (2.0 - self.poisson_ratio) * (1.0 + self.poisson_ratio) / self.youngs_modulus
    }
}

/// Restitution and friction of one material pair, when the mixing rule does not fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairOverride {
    /// Coefficient of normal restitution of the pair. Valid: (0, 1].
    pub restitution: f64,
    /// Coulomb friction coefficient of the pair. Valid: [0, inf).
    pub friction: f64,
}

/// Two variants of the damped Hertz-Mindlin law that differ where damping meets the limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactVariant {
    /// Consistent with Coulomb's law: the normal force is clamped at zero (a contact never
    /// pulls); the Coulomb limit `mu F_n` bounds the whole tangential force, spring and damping
    /// (a damped force above the limit is scaled down, the elastic history is kept); and the
    /// damping ratio `b` is solved from the dimensionless clamped impact so the restitution is
    /// exactly `e` ([`calibrated_damping_ratio`]). A sliding impact then receives exactly
    /// `mu J_n` (measured in the `dem_oblique` tests). Default.
    #[default]
    Consistent,
    /// LIGGGHTS `hertz tangential history`: `b = -ln e / sqrt(ln^2 e + pi^2)`, the normal force
    /// is not clamped (it pulls just before separation), the cap `mu |F_n|` bounds the spring
    /// only and the tangential damping is added on top. Exact restitution, but a sliding impact
    /// at e = 0.5 receives about 16 % more tangential impulse than `mu J_n` (measured in the
    /// `dem_oblique` tests). Use it to run the same law as LIGGGHTS.
    Liggghts,
}

/// Constants of the Hertz-Mindlin law for one material pair.
///
/// With `s = sqrt(R* delta)` the law uses (Di Renzo & Di Maio 2004; LIGGGHTS `hertz`):
/// `k_n = 4/3 E* s`, `k_t = 8 G* s`, `gamma_n = normal_damping * sqrt(s m*)`,
/// `gamma_t = tangential_damping * sqrt(s m*)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairConstants {
    /// Effective Young's modulus E* = 1 / ((1-nu1^2)/E1 + (1-nu2^2)/E2), Pa.
    pub effective_youngs: f64,
    /// Effective shear modulus G* = 1 / (2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2), Pa.
    pub effective_shear: f64,
    /// `2 sqrt(5/6) b sqrt(2 E*)`, so that `gamma_n = normal_damping sqrt(s m*)`; see
    /// [`damping_ratio_from_restitution`].
    pub normal_damping: f64,
    /// `2 sqrt(5/6) b sqrt(8 G*)`, so that `gamma_t = tangential_damping sqrt(s m*)`.
    pub tangential_damping: f64,
    /// Coulomb friction coefficient of the pair.
    pub friction: f64,
    /// Restitution of the pair (kept for reports; the law uses the damping constants).
    pub restitution: f64,
    /// [`ContactVariant::Consistent`]: clamp the normal force at zero and cap the whole
    /// tangential force.
    pub consistent: bool,
}

/// The damping ratio `b = -ln e / sqrt(ln^2 e + pi^2)` of the Tsuji / LIGGGHTS Hertz law.
///
/// With the damping force `2 sqrt(5/6) b sqrt(S_n m*) d(delta)/dt`, `S_n = 2 E* sqrt(R* delta)`,
/// the normal restitution of a binary impact equals `e` for every impact speed provided the
/// force is not clamped at zero, so that contact ends at delta = 0 ([`ContactVariant::Liggghts`]).
pub fn damping_ratio_from_restitution(e: f64) -> f64 {
    let ln_e = e.ln();
    -ln_e / (ln_e * ln_e + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

/// Restitution of the dimensionless clamped Hertz impact with damping ratio `b`.
///
/// In units where `m* = 1`, `4/3 E* sqrt(R*) = 1` and the impact speed is 1, the law reads
/// `x'' = -max(0, x^(3/2) + sqrt(5) b x^(1/4) x')`, `x(0) = 0`, `x'(0) = 1`; the rebound speed is
/// `e`. It is the same for every impact speed, size and modulus (the equation has no other
/// parameter). Integrated by RK4 at h = 1e-3 (error in e below 1e-5).
pub fn clamped_restitution(b: f64) -> f64 {
    let sqrt5_b = 5f64.sqrt() * b;
    let acc = |x: f64, v: f64| -> f64 {
        if x <= 0.0 {
            0.0
        } else {
            -(x * x.sqrt() + sqrt5_b * x.sqrt().sqrt() * v).max(0.0)
        }
    };
    let h = 1e-3;
    let (mut x, mut v) = (0.0f64, 1.0f64);
    // The undamped contact lasts 2.94 time units; damping only shortens it.
    for _ in 0..100_000 {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        // Separated: back at zero overlap, or the clamped force has let go while receding.
        if x <= 0.0 || (v < 0.0 && acc(x, v) == 0.0) {
            return -v;
        }
    }
    0.0
}

/// The damping ratio `b` for which the clamped law ([`ContactVariant::Consistent`]) rebounds
/// with restitution `e` in (0, 1] (bisection on [`clamped_restitution`], which falls with `b`).
pub fn calibrated_damping_ratio(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let mut hi = 1.0;
    while clamped_restitution(hi) > e && hi < 1e6 {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    for _ in 0..48 {
        let mid = 0.5 * (lo + hi);
        if clamped_restitution(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Precomputed [`PairConstants`] for every ordered pair of materials.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactTable {
    materials: Vec<Material>,
    pairs: Vec<PairConstants>,
    model: ContactVariant,
}

impl ContactTable {
    /// Builds the table. `overrides` gives restitution and friction for specific pairs
    /// (symmetric); other pairs mix by the smaller restitution and the smaller friction.
    pub fn new(
        materials: Vec<Material>,
        overrides: &[(MaterialId, MaterialId, PairOverride)],
        model: ContactVariant,
    ) -> Self {
        let n = materials.len();
        let mut pairs = Vec::with_capacity(n * n);
        for a in &materials {
            for b in &materials {
                let e = a.restitution.min(b.restitution);
                let mu = a.friction.min(b.friction);
                pairs.push(pair_constants(a, b, e, mu, model));
            }
        }
        let mut table = ContactTable {
            materials,
            pairs,
            model,
        };
        for &(a, b, o) in overrides {
            let (ma, mb) = (table.materials[a as usize], table.materials[b as usize]);
            let c = pair_constants(&ma, &mb, o.restitution, o.friction, model);
            table.pairs[a as usize * n + b as usize] = c;
            table.pairs[b as usize * n + a as usize] = c;
        }
        table
    }

    /// The constants of the pair `(a, b)`.
    #[inline(always)]
    pub fn get(&self, a: MaterialId, b: MaterialId) -> &PairConstants {
        &self.pairs[a as usize * self.materials.len() + b as usize]
    }

    /// The material with id `id`.
    pub fn material(&self, id: MaterialId) -> &Material {
        &self.materials[id as usize]
    }

    /// The law variant of every pair.
    pub fn variant(&self) -> ContactVariant {
        self.model
    }

    /// Number of materials.
    pub fn len(&self) -> usize {
        self.materials.len()
    }

    /// True when there is no material.
    pub fn is_empty(&self) -> bool {
        self.materials.is_empty()
    }
}

fn pair_constants(
    a: &Material,
    b: &Material,
    restitution: f64,
    friction: f64,
    model: ContactVariant,
) -> PairConstants {
    let effective_youngs = 1.0 / (a.normal_compliance() + b.normal_compliance());
    let effective_shear = 1.0 / (a.shear_compliance() + b.shear_compliance());
    let ratio = match model {
        ContactVariant::Consistent => calibrated_damping_ratio(restitution),
        ContactVariant::Liggghts => damping_ratio_from_restitution(restitution),
    };
    let damping = 2.0 * (5.0f64 / 6.0).sqrt() * ratio;
    PairConstants {
        effective_youngs,
        effective_shear,
        normal_damping: damping * (2.0 * effective_youngs).sqrt(),
        tangential_damping: damping * (8.0 * effective_shear).sqrt(),
        friction,
        restitution,
        consistent: model == ContactVariant::Consistent,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unclamped LIGGGHTS form reproduces e exactly; the clamped one needs the calibration.
    #[test]
    fn calibration_inverts_the_clamped_impact() {
        for e in [0.05, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99] {
            let b = calibrated_damping_ratio(e);
            let back = clamped_restitution(b);
            println!(
                "e {e}: b_calibrated {b:.6}, b_liggghts {:.6}, e(b) {back:.7}",
                damping_ratio_from_restitution(e)
            );
            assert!((back - e).abs() < 1e-6 * e.max(0.1), "e = {e}: {back}");
        }
        assert_eq!(calibrated_damping_ratio(1.0), 0.0);
    }
}
