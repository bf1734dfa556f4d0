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

use super::lanes::{F8, LANES, M8, V8};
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

/// [`LANES`] sphere-sphere contacts in structure-of-arrays form, for [`hertz_mindlin_lanes`].
/// Vectors are `[x, y, z]` rows of lanes. Inputs are the raw state of the two spheres `i` and
/// `j` of each pair and its constants; outputs are what the kernel adds to the two spheres.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ContactLanes {
    /// Centre of j minus centre of i, m (in).
    pub d: [[f64; LANES]; 3],
    /// `|d|^2`, m^2 (in).
    pub dist2: [f64; LANES],
    /// Radii of i and j, m (in).
    pub radius_i: [f64; LANES],
    pub radius_j: [f64; LANES],
    /// 1 / mass of i and j, 1/kg (in).
    pub inv_mass_i: [f64; LANES],
    pub inv_mass_j: [f64; LANES],
    /// Velocities and angular velocities of i and j (in).
    pub velocity_i: [[f64; LANES]; 3],
    pub velocity_j: [[f64; LANES]; 3],
    pub angular_i: [[f64; LANES]; 3],
    pub angular_j: [[f64; LANES]; 3],
    /// The pair's [`PairConstants`], one field per row (in).
    pub effective_youngs: [f64; LANES],
    pub effective_shear: [f64; LANES],
    pub normal_damping: [f64; LANES],
    pub tangential_damping: [f64; LANES],
    pub friction: [f64; LANES],
    pub consistent: [bool; LANES],
    /// Tangential history, m: zero for a new contact (in), advanced by one step (out).
    pub history: [[f64; LANES]; 3],
    /// Force on i, N (out; j gets the opposite).
    pub force_i: [[f64; LANES]; 3],
    /// Torques on i and j, N m (out).
    pub torque_i: [[f64; LANES]; 3],
    pub torque_j: [[f64; LANES]; 3],
    /// Overlap / the smaller radius (out).
    pub overlap_ratio: [f64; LANES],
}

impl ContactLanes {
    /// Lane `l` takes the pair constants `c`.
    #[inline(always)]
    pub(crate) fn set_constants(&mut self, l: usize, c: &PairConstants) {
        self.effective_youngs[l] = c.effective_youngs;
        self.effective_shear[l] = c.effective_shear;
        self.normal_damping[l] = c.normal_damping;
        self.tangential_damping[l] = c.tangential_damping;
        self.friction[l] = c.friction;
        self.consistent[l] = c.consistent;
    }
}

/// The sphere-sphere contact of the DEM kernel ([`hertz_mindlin`] with the pair geometry of
/// two spheres) for every lane of `c` at once, each lane a touching pair (`dist2` below
/// `(r_i + r_j)^2`).
///
/// Every lane runs the same IEEE operations in the same order as the per-pair path (nalgebra's
/// `dot` and `cross` included, and `0 + x = x` for its squared norms, which are never -0), the
/// branches of [`hertz_mindlin`] taken as selects between both sides, each side computed in
/// full. So each lane's result is bit-identical to `hertz_mindlin` on that pair (tested
/// below), and the lanes map onto the vector registers of the instruction set the caller is
/// compiled for.
#[inline(always)]
pub(crate) fn hertz_mindlin_lanes(c: &mut ContactLanes, dt: f64) {
    let (ri, rj) = (F8(c.radius_i), F8(c.radius_j));
    let rs = ri + rj;
    let dist = F8(c.dist2).sqrt();
    let n = V8::load(&c.d).scale(F8::splat(1.0) / dist);
    let overlap = rs - dist;
    // Velocity of j relative to i at the contact point: v_j - v_i - (w_i r_i + w_j r_j) x n.
    let w = V8::load(&c.angular_i)
        .scale(ri)
        .add(V8::load(&c.angular_j).scale(rj));
    let rel = V8::load(&c.velocity_j)
        .sub(V8::load(&c.velocity_i))
        .sub(w.cross(n));
    // R* = r_i r_j / (r_i + r_j) and m* = 1 / (1/m_i + 1/m_j) from one division.
    let inv_m_sum = F8(c.inv_mass_i) + F8(c.inv_mass_j);
    let q = F8::splat(1.0) / (rs * inv_m_sum);
    let reduced_radius = ri * rj * inv_m_sum * q;
    let reduced_mass = rs * q;
    c.overlap_ratio = (overlap / ri.min(rj)).0;

    // The law, as in `hertz_mindlin`.
    let consistent = M8(c.consistent);
    let v_n = rel.dot(n);
    let v_t = rel.sub(n.scale(v_n));
    let s = (reduced_radius * overlap).sqrt();
    let sqrt_s_m = (s * reduced_mass).sqrt();
    let k_n = F8::splat(4.0 / 3.0) * F8(c.effective_youngs) * s;
    let f_n = k_n * overlap - F8(c.normal_damping) * sqrt_s_m * v_n;
    let f_n = consistent.select(f_n.max(F8::splat(0.0)), f_n);
    // History: this step's sliding, then back into the tangent plane.
    let xi = V8::load(&c.history).add(v_t.scale(F8::splat(dt)));
    let xi = xi.sub(n.scale(xi.dot(n)));
    let k_t = F8::splat(8.0) * F8(c.effective_shear) * s;
    let spring = xi.scale(k_t);
    let damping = v_t.scale(F8(c.tangential_damping) * sqrt_s_m);
    let cap = F8(c.friction) * f_n.abs();
    let cap2 = cap * cap;
    // Gross sliding: the spring shortened to the Coulomb limit, no damping.
    let slip = spring.dot(spring).gt(cap2);
    let xi_slip = xi.scale(cap / (k_t * xi.dot(xi).sqrt()));
    // Sticking: spring + damping, the whole force capped in the consistent variant.
    let f = spring.add(damping);
    let f2 = f.dot(f);
    let capped = consistent.and(f2.gt(cap2));
    let stick = V8::select(capped, f.scale(cap / f2.sqrt()), f);
    let f_t = V8::select(slip, xi_slip.scale(k_t), stick);
    V8::select(slip, xi_slip, xi).store(&mut c.history);
    f_t.sub(n.scale(f_n)).store(&mut c.force_i);
    let arm = n.cross(f_t);
    arm.scale(ri).store(&mut c.torque_i);
    arm.scale(rj).store(&mut c.torque_j);
}

/// Elastic energy stored in a Hertz contact of overlap `delta`: `8/15 E* sqrt(R*) delta^(5/2)`, J.
#[inline]
pub fn hertz_elastic_energy(c: &PairConstants, reduced_radius: f64, overlap: f64) -> f64 {
    (8.0 / 15.0) * c.effective_youngs * reduced_radius.sqrt() * overlap.powf(2.5)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::material::{ContactTable, ContactVariant, Material};
    use rand_core::{Rng, SeedableRng};

    /// The per-pair path of the sphere-sphere kernel: the pair geometry, then `hertz_mindlin`.
    struct Pair {
        d: Vec3,
        r: [f64; 2],
        inv_mass: [f64; 2],
        velocity: [Vec3; 2],
        angular: [Vec3; 2],
        history: Vec3,
    }

    impl Pair {
        fn per_pair(&self, c: &PairConstants, dt: f64) -> ((Vec3, Vec3, Vec3, Vec3, f64), Branch) {
            let (ri, rj) = (self.r[0], self.r[1]);
            let rs = ri + rj;
            let dist = self.d.norm_squared().sqrt();
            let n = self.d * (1.0 / dist);
            let overlap = rs - dist;
            let rel = self.velocity[1]
                - self.velocity[0]
                - (self.angular[0] * ri + self.angular[1] * rj).cross(&n);
            let inv_m_sum = self.inv_mass[0] + self.inv_mass[1];
            let q = 1.0 / (rs * inv_m_sum);
            let geom = ContactGeometry {
                overlap,
                normal: n,
                reduced_radius: ri * rj * inv_m_sum * q,
                reduced_mass: rs * q,
                relative_velocity: rel,
            };
            let mut xi = self.history;
            let cf = hertz_mindlin(c, &geom, &mut xi, dt);
            let arm = n.cross(&cf.tangential_on_i);
            // The branch taken, from the law's own quantities.
            let s = (geom.reduced_radius * overlap).sqrt();
            let v_t = rel - n * rel.dot(&n);
            let xi_p = self.history + v_t * dt;
            let xi_p = xi_p - n * xi_p.dot(&n);
            let cap = c.friction * cf.normal_force.abs();
            let branch = if (xi_p * (8.0 * c.effective_shear * s)).norm() > cap {
                Branch::Slip
            } else if c.consistent
                && cf.tangential_on_i.norm()
                    < (xi_p * (8.0 * c.effective_shear * s)
                        + v_t * (c.tangential_damping * (s * geom.reduced_mass).sqrt()))
                    .norm()
            {
                Branch::DampingCapped
            } else {
                Branch::Stick
            };
            let out = (cf.force_on_i, arm * ri, arm * rj, xi, overlap / ri.min(rj));
            (out, branch)
        }
    }

    #[derive(PartialEq)]
    enum Branch {
        Slip,
        DampingCapped,
        Stick,
    }

    fn bits(v: Vec3) -> [u64; 3] {
        [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
    }

    /// Each lane of `hertz_mindlin_lanes` equals the per-pair law to the bit, on random pairs
    /// that stick, slide, approach, separate (a pulling LIGGGHTS force), start fresh, and mix
    /// materials and both variants within one block.
    #[test]
    fn the_lanes_are_the_per_pair_law_bit_for_bit() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut uniform =
            |lo: f64, hi: f64| lo + (hi - lo) * (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let material = |e: f64, mu: f64| Material {
            youngs_modulus: e,
            poisson_ratio: 0.3,
            restitution: 0.5,
            friction: mu,
            density: 1000.0,
        };
        let materials = vec![
            material(1e7, 0.5),
            material(6.3e10, 0.16),
            material(1e6, 1.2),
        ];
        let tables = [
            ContactTable::new(materials.clone(), &[], ContactVariant::Consistent),
            ContactTable::new(materials, &[], ContactVariant::Liggghts),
        ];
        let dt = 1.8e-6;
        let (mut slipped, mut capped, mut stuck, mut pulled, mut fresh) = (0, 0, 0, 0, 0);
        for block in 0..2000 {
            let mut lanes = ContactLanes::default();
            let mut expected = Vec::new();
            for l in 0..LANES {
                let r = [uniform(1e-3, 3e-3), uniform(1e-3, 3e-3)];
                let dir = Vec3::new(uniform(-1.0, 1.0), uniform(-1.0, 1.0), uniform(-1.0, 1.0));
                let dist = (r[0] + r[1]) * (1.0 - uniform(1e-6, 0.05));
                let speed = 10f64.powf(uniform(-4.0, 0.5));
                let random = |u: &mut dyn FnMut(f64, f64) -> f64, s: f64| {
                    Vec3::new(u(-s, s), u(-s, s), u(-s, s))
                };
                let is_fresh = l % 3 == 0;
                let history = if is_fresh {
                    Vec3::zeros()
                } else {
                    let size = 10f64.powf(uniform(-8.0, -4.0));
                    random(&mut uniform, size)
                };
                let pair = Pair {
                    d: dir.normalize() * dist,
                    r,
                    inv_mass: [1.0 / uniform(1e-6, 1e-3), 1.0 / uniform(1e-6, 1e-3)],
                    velocity: [random(&mut uniform, speed), random(&mut uniform, speed)],
                    angular: [random(&mut uniform, 100.0), random(&mut uniform, 100.0)],
                    history,
                };
                let table = &tables[(block + l) % 2];
                let c = table.get((l % 3) as u16, ((l + block) % 3) as u16);
                let (out, branch) = pair.per_pair(c, dt);
                for a in 0..3 {
                    lanes.d[a][l] = pair.d[a];
                    lanes.velocity_i[a][l] = pair.velocity[0][a];
                    lanes.velocity_j[a][l] = pair.velocity[1][a];
                    lanes.angular_i[a][l] = pair.angular[0][a];
                    lanes.angular_j[a][l] = pair.angular[1][a];
                    lanes.history[a][l] = pair.history[a];
                }
                lanes.dist2[l] = pair.d.norm_squared();
                (lanes.radius_i[l], lanes.radius_j[l]) = (r[0], r[1]);
                (lanes.inv_mass_i[l], lanes.inv_mass_j[l]) = (pair.inv_mass[0], pair.inv_mass[1]);
                lanes.set_constants(l, c);
                slipped += (branch == Branch::Slip) as usize;
                capped += (branch == Branch::DampingCapped) as usize;
                stuck += (branch == Branch::Stick) as usize;
                let f_n = -out.0.dot(&pair.d.normalize());
                pulled += (f_n < 0.0) as usize;
                fresh += is_fresh as usize;
                expected.push(out);
            }
            hertz_mindlin_lanes(&mut lanes, dt);
            for (l, (f, ti, tj, xi, ratio)) in expected.into_iter().enumerate() {
                let got = |x: &[[f64; LANES]; 3]| Vec3::new(x[0][l], x[1][l], x[2][l]);
                assert_eq!(
                    bits(got(&lanes.force_i)),
                    bits(f),
                    "block {block} lane {l}: force"
                );
                assert_eq!(
                    bits(got(&lanes.torque_i)),
                    bits(ti),
                    "block {block} lane {l}: torque i"
                );
                assert_eq!(
                    bits(got(&lanes.torque_j)),
                    bits(tj),
                    "block {block} lane {l}: torque j"
                );
                assert_eq!(
                    bits(got(&lanes.history)),
                    bits(xi),
                    "block {block} lane {l}: history"
                );
                assert_eq!(
                    lanes.overlap_ratio[l].to_bits(),
                    ratio.to_bits(),
                    "block {block} lane {l}"
                );
            }
        }
        println!(
            "{} pairs bit-identical: sliding {slipped}, sticking {stuck}, sticking with the damping capped {capped}, pulling {pulled}, fresh {fresh}",
            2000 * LANES
        );
        let cases = [
            ("sliding", slipped),
            ("sticking", stuck),
            ("capped damping", capped),
            ("pulling", pulled),
            ("fresh", fresh),
        ];
        for (what, count) in cases {
            assert!(count > 200, "too few pairs exercise {what}: {count}");
        }
    }
}
