//! Hertz-Mindlin no-slip contact law with restitution-derived damping and a Coulomb cap.
//!
//! One law for sphere-sphere, sphere-wall and (later) sphere-triangle contacts; the caller
//! supplies the geometry in the relative frame. With overlap `delta`, unit normal `n` pointing
//! from body i to body j, reduced radius `R*`, reduced mass `m*` and `s = sqrt(R* delta)`:
//!
//! - normal: `F_n = 4/3 E* s delta + gamma_n d(delta)/dt`, `gamma_n = 2 sqrt(5/6) b sqrt(2 E* s m*)`
//!   (Hertz 1882; damping of Tsuji et al. 1992 in the LIGGGHTS form, `b` from the restitution,
//!   `b` from the restitution). By default ([`super::material::ContactVariant::Consistent`])
//!   `F_n` is clamped at zero, a contact never pulls, and `b` is calibrated so the restitution is
//!   exact; the LIGGGHTS variant leaves `F_n` unclamped with the closed-form `b`;
//! - tangential: Mindlin spring `k_t = 8 G* s` acting on the accumulated tangential displacement
//!   `xi` (the contact history, kept in the current tangent plane), plus damping
//!   `gamma_t = 2 sqrt(5/6) b sqrt(k_t m*)` on the sliding velocity while sticking;
//! - Coulomb: if `k_t |xi| > mu |F_n|` the history is shortened so that `k_t |xi| = mu |F_n|`
//!   and the force is that spring alone (gross sliding); otherwise it is spring + damping, which
//!   the consistent variant also bounds by `mu F_n` (scaling the force, not the history) and the
//!   LIGGGHTS variant does not.

use super::material::PairConstants;
use super::Vec3;

/// Geometry of one contact in the relative frame.
#[derive(Debug, Clone, Copy)]
pub struct ContactGeometry {
    /// Overlap delta > 0, m.
    pub overlap: f64,
    /// Unit normal from body i to body j.
    pub normal: Vec3,
    /// Reduced radius R* = r_i r_j / (r_i + r_j) (r_i for a wall), m.
    pub reduced_radius: f64,
    /// Reduced mass m* = m_i m_j / (m_i + m_j) (m_i for a wall), kg.
    pub reduced_mass: f64,
    /// Velocity of body j relative to body i at the contact point, m/s.
    pub relative_velocity: Vec3,
}

/// Result of evaluating the law for one contact.
#[derive(Debug, Clone, Copy)]
pub struct ContactForce {
    /// Force on body i, N (body j gets the opposite).
    pub force_on_i: Vec3,
    /// Tangential part of `force_on_i`, N (for the torques).
    pub tangential_on_i: Vec3,
    /// Signed normal force magnitude F_n, N (positive is repulsive).
    pub normal_force: f64,
}

/// Evaluates the Hertz-Mindlin law and advances the tangential history `xi` (m) by one step `dt`.
#[inline(always)]
pub fn hertz_mindlin(
    c: &PairConstants,
    g: &ContactGeometry,
    xi: &mut Vec3,
    dt: f64,
) -> ContactForce {
    let n = g.normal;
    let v_n = g.relative_velocity.dot(&n); // > 0: separating
    let v_t = g.relative_velocity - n * v_n;

    let s = (g.reduced_radius * g.overlap).sqrt();
    let sqrt_s_m = (s * g.reduced_mass).sqrt();
    let k_n = (4.0 / 3.0) * c.effective_youngs * s;
    // d(delta)/dt = -v_n
    let f_n = k_n * g.overlap - c.normal_damping * sqrt_s_m * v_n;
    let f_n = if c.consistent { f_n.max(0.0) } else { f_n };

    // Tangential history: add this step's sliding, then keep it in the tangent plane.
    *xi += v_t * dt;
    *xi -= n * xi.dot(&n);
    let k_t = 8.0 * c.effective_shear * s;
    let spring = *xi * k_t;
    let damping = v_t * (c.tangential_damping * sqrt_s_m);
    let cap = c.friction * f_n.abs();
    let f_t = if spring.norm_squared() > cap * cap {
        // Gross sliding: shorten the spring to the Coulomb limit; no damping while sliding.
        *xi *= cap / (k_t * xi.norm());
        *xi * k_t
    } else {
        let f = spring + damping;
        let f2 = f.norm_squared();
        if c.consistent && f2 > cap * cap {
            // Damping must not carry the force past the Coulomb limit either; the history
            // (the elastic part) is left as it is.
            f * (cap / f2.sqrt())
        } else {
            f
        }
    };
    ContactForce {
        force_on_i: f_t - n * f_n,
        tangential_on_i: f_t,
        normal_force: f_n,
    }
}

/// Elastic energy stored in a Hertz contact of overlap `delta`: `8/15 E* sqrt(R*) delta^(5/2)`, J.
#[inline]
pub fn hertz_elastic_energy(c: &PairConstants, reduced_radius: f64, overlap: f64) -> f64 {
    (8.0 / 15.0) * c.effective_youngs * reduced_radius.sqrt() * overlap.powf(2.5)
}
