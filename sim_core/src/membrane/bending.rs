//! Bending between neighbouring triangles (Bridson, Marino, Fedkiw 2003, "Simulation of
//! clothing with folds and wrinkles", section 4.1: the bending element).
//!
//! A hinge has the edge `x3 -> x4` (`E = x4 - x3`) and the opposite vertices `x1` (triangle
//! `(x3, x4, x1)`) and `x2` (triangle `(x4, x3, x2)`), with the area-weighted normals
//! `N1 = (x1 - x3) x (x1 - x4)`, `N2 = (x2 - x4) x (x2 - x3)`. The four force directions are
//!
//! - `u1 = |E| N1 / |N1|^2`, `u2 = |E| N2 / |N2|^2`,
//! - `u3 = (x1 - x4).E/|E| N1/|N1|^2 + (x2 - x4).E/|E| N2/|N2|^2`,
//! - `u4 = -(x1 - x3).E/|E| N1/|N1|^2 - (x2 - x3).E/|E| N2/|N2|^2`,
//!
//! (`u1 + u2 + u3 + u4 = 0`, no net force or torque), and the elastic force is
//! `F_i = k_b |E|^2 / (|N1| + |N2|) (sin(theta/2) - sin(theta_0/2)) u_i` with `theta` the angle
//! between the normals, positive where the hinge is convex (`(N1 x N2).E > 0`), and `theta_0` the
//! rest angle (the mesh as built). Up to the variation of its prefactor this is the negative
//! gradient of `W = k_b |E|^2 / (|N1| + |N2|) (sin(theta/2) - sin(theta_0/2))^2`, which for small
//! angles is `k_b |E|^2 / (8 (A1 + A2)) (theta - theta_0)^2` (`|N| = 2A`): the discrete-shell
//! energy `(D/2) 3 |E|^2 / (A1 + A2) (theta - theta_0)^2` of Grinspun et al. (2003) when
//! `k_b = 12 D`, with `D = E t^3 / (12 (1 - nu^2))` the plate bending stiffness (N m).

use crate::dem::lanes::{F8, LANES, V8};
use crate::dem::Vec3;

/// The vertices of a hinge, `[x3, x4, x1, x2]` in the notation above (edge first).
pub type Hinge = [u32; 4];

/// `sin(theta / 2)` of a hinge, signed (positive where convex). Zero for a degenerate hinge.
pub fn sin_half_angle(x: &[Vec3], h: &Hinge) -> f64 {
    let (x3, x4, x1, x2) = corners(x, h);
    let n1 = (x1 - x3).cross(&(x1 - x4));
    let n2 = (x2 - x4).cross(&(x2 - x3));
    let (l1, l2) = (n1.norm(), n2.norm());
    if l1 == 0.0 || l2 == 0.0 {
        return 0.0;
    }
    let cos = (n1.dot(&n2) / (l1 * l2)).clamp(-1.0, 1.0);
    let s = (0.5 * (1.0 - cos)).sqrt();
    if n1.cross(&n2).dot(&(x4 - x3)) >= 0.0 {
        s
    } else {
        -s
    }
}

/// Adds the bending forces of hinge `h` (stiffness `k_b`, N m; rest value `rest_sin_half`) to
/// `force`.
pub fn add_bending_force(x: &[Vec3], h: &Hinge, k_b: f64, rest_sin_half: f64, force: &mut [Vec3]) {
    let (x3, x4, x1, x2) = corners(x, h);
    let e = x4 - x3;
    let n1 = (x1 - x3).cross(&(x1 - x4));
    let n2 = (x2 - x4).cross(&(x2 - x3));
    let (q1, q2) = (n1.norm_squared(), n2.norm_squared());
    let le = e.norm();
    if q1 == 0.0 || q2 == 0.0 || le == 0.0 {
        return; // degenerate triangle: no defined angle
    }
    let (l1, l2) = (q1.sqrt(), q2.sqrt());
    let cos = (n1.dot(&n2) / (l1 * l2)).clamp(-1.0, 1.0);
    let mut s = (0.5 * (1.0 - cos)).sqrt();
    if n1.cross(&n2).dot(&e) < 0.0 {
        s = -s;
    }
    let scale = k_b * le * le / (l1 + l2) * (s - rest_sin_half);
    let (m1, m2) = (n1 / q1, n2 / q2);
    let eh = e / le;
    let u1 = m1 * le;
    let u2 = m2 * le;
    let u3 = m1 * (x1 - x4).dot(&eh) + m2 * (x2 - x4).dot(&eh);
    let u4 = -(m1 * (x1 - x3).dot(&eh)) - m2 * (x2 - x3).dot(&eh);
    force[h[2] as usize] += u1 * scale;
    force[h[3] as usize] += u2 * scale;
    force[h[0] as usize] += u3 * scale;
    force[h[1] as usize] += u4 * scale;
}

/// [`add_bending_force`] of every hinge `hinges[k]` (rest value `rest_sin_half[k]`), in order:
/// [`LANES`] hinges at a time as vector arithmetic, then their forces added hinge by hinge.
/// Each lane does the scalar function's IEEE operations in its order, and a degenerate hinge
/// adds nothing, so `force` ends up the same to the bit as with the scalar function called
/// hinge by hinge (test below).
#[inline(always)]
pub fn add_bending_forces(
    x: &[Vec3],
    hinges: &[Hinge],
    rest_sin_half: &[f64],
    k_b: f64,
    force: &mut [Vec3],
) {
    for (block, rest) in hinges.chunks(LANES).zip(rest_sin_half.chunks(LANES)) {
        // Corners x3, x4, x1, x2 as lanes; lanes past the end stay at the origin (degenerate).
        let mut corner = [[[0.0; LANES]; 3]; 4];
        let mut rest_lanes = [0.0; LANES];
        for (l, (h, &r)) in block.iter().zip(rest).enumerate() {
            for (c, &v) in corner.iter_mut().zip(h) {
                let p = x[v as usize];
                for a in 0..3 {
                    c[a][l] = p[a];
                }
            }
            rest_lanes[l] = r;
        }
        let [x3, x4, x1, x2] = corner.map(|c| V8::load(&c));
        let e = x4.sub(x3);
        let n1 = x1.sub(x3).cross(x1.sub(x4));
        let n2 = x2.sub(x4).cross(x2.sub(x3));
        let (q1, q2) = (n1.dot(n1), n2.dot(n2));
        let le = e.dot(e).sqrt();
        let zero = F8::splat(0.0);
        let degenerate = q1.eq(zero).or(q2.eq(zero)).or(le.eq(zero));
        let (l1, l2) = (q1.sqrt(), q2.sqrt());
        let cos = (n1.dot(n2) / (l1 * l2)).clamp(-1.0, 1.0);
        let s = (F8::splat(0.5) * (F8::splat(1.0) - cos)).sqrt();
        let s = n1.cross(n2).dot(e).lt(zero).select(s.neg(), s);
        let scale = F8::splat(k_b) * le * le / (l1 + l2) * (s - F8(rest_lanes));
        let (m1, m2) = (n1.div(q1), n2.div(q2));
        let eh = e.div(le);
        let u1 = m1.scale(le).scale(scale);
        let u2 = m2.scale(le).scale(scale);
        let u3 = m1
            .scale(x1.sub(x4).dot(eh))
            .add(m2.scale(x2.sub(x4).dot(eh)))
            .scale(scale);
        let u4 = m1
            .scale(x1.sub(x3).dot(eh))
            .neg()
            .sub(m2.scale(x2.sub(x3).dot(eh)))
            .scale(scale);
        let mut out = [[[0.0; LANES]; 3]; 4];
        for (o, u) in out.iter_mut().zip([u1, u2, u3, u4]) {
            u.store(o);
        }
        for (l, h) in block.iter().enumerate() {
            if degenerate.0[l] {
                continue; // no defined angle
            }
            for (o, v) in out.iter().zip([h[2], h[3], h[0], h[1]]) {
                force[v as usize] += Vec3::new(o[0][l], o[1][l], o[2][l]);
            }
        }
    }
}

#[inline]
fn corners(x: &[Vec3], h: &Hinge) -> (Vec3, Vec3, Vec3, Vec3) {
    (
        x[h[0] as usize],
        x[h[1] as usize],
        x[h[2] as usize],
        x[h[3] as usize],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A convex roof along +x: wings at +y (triangle 1) and -y (triangle 2), hanging by `drop`.
    fn roof(drop: f64) -> Vec<Vec3> {
        vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.4, 1.0, -drop),
            Vec3::new(0.7, -1.0, -drop),
        ]
    }

    const H: Hinge = [0, 1, 2, 3];

    /// The hinges in lanes add the same forces, to the bit, as the scalar function hinge by
    /// hinge: a random crumpled sheet whose vertices are shared by many hinges (the order of
    /// the sums matters), with degenerate hinges among them and a count that is not a
    /// multiple of the lanes.
    #[test]
    fn hinges_in_lanes_add_the_scalar_forces_bit_for_bit() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut x: Vec<Vec3> = (0..40).map(|_| Vec3::new(next(), next(), next())).collect();
        x[7] = x[3]; // hinges on the edge (3, 7) have zero length
        let mut hinges = Vec::new();
        for k in 0..203u32 {
            let v = |o: u32| (k * 7 + o * 13) % 40;
            hinges.push([v(0), v(1), v(2), v(3)]);
        }
        hinges.push([3, 7, 1, 2]);
        hinges.push([1, 2, 1, 5]); // x1 on the edge: its triangle has no area
        let rest: Vec<f64> = hinges.iter().map(|_| 0.3 * next()).collect();
        let mut scalar = vec![Vec3::new(1e-3, -2e-3, 0.5); x.len()];
        let mut lanes = scalar.clone();
        let mut degenerate = 0;
        for (h, &r) in hinges.iter().zip(&rest) {
            let before = scalar.clone();
            add_bending_force(&x, h, 0.7, r, &mut scalar);
            degenerate += (before == scalar) as usize;
        }
        add_bending_forces(&x, &hinges, &rest, 0.7, &mut lanes);
        println!(
            "{} hinges ({degenerate} adding nothing) over {} vertices",
            hinges.len(),
            x.len()
        );
        assert!(degenerate >= 1);
        for (v, (a, b)) in scalar.iter().zip(&lanes).enumerate() {
            let bits = |p: &Vec3| p.map(f64::to_bits);
            assert_eq!(bits(a), bits(b), "vertex {v}: {a:?} against {b:?}");
        }
    }

    #[test]
    fn convex_hinges_have_positive_angles() {
        assert!(sin_half_angle(&roof(0.5), &H) > 0.0);
        assert!(sin_half_angle(&roof(-0.5), &H) < 0.0);
        assert!(sin_half_angle(&roof(0.0), &H).abs() < 1e-15);
    }

    #[test]
    fn forces_have_no_net_force_or_torque_and_restore_the_rest_angle() {
        let rest = sin_half_angle(&roof(0.2), &H);
        for drop in [0.5, -0.3] {
            let x = roof(drop);
            let mut f = vec![Vec3::zeros(); 4];
            add_bending_force(&x, &H, 2.0, rest, &mut f);
            let total: Vec3 = f.iter().sum();
            let torque: Vec3 = x.iter().zip(&f).map(|(p, q)| p.cross(q)).sum();
            let scale = f.iter().map(|v| v.norm()).fold(0.0, f64::max);
            assert!(scale > 0.0);
            assert!(total.norm() < 1e-14 * scale, "net force {total:?}");
            assert!(torque.norm() < 1e-14 * scale, "net torque {torque:?}");
            // A small move along the forces brings the angle back towards the rest angle.
            let before = (sin_half_angle(&x, &H) - rest).abs();
            let moved: Vec<Vec3> = x.iter().zip(&f).map(|(p, q)| p + q * 1e-4).collect();
            let after = (sin_half_angle(&moved, &H) - rest).abs();
            assert!(after < before, "drop {drop}: {before} -> {after}");
        }
    }

    #[test]
    fn small_angle_force_is_the_gradient_of_the_hinge_energy() {
        // W = c (sin(theta/2) - s0)^2, c = k |E|^2 / (|N1| + |N2|): -dW/dx = c (s - s0)
        // cos(theta/2) u, so at small angles the Bridson force is -dW/dx up to cos(theta/2) and
        // the variation of c (both relative errors of order theta).
        let k = 1.0;
        let x = roof(0.002);
        let mut f = vec![Vec3::zeros(); 4];
        add_bending_force(&x, &H, k, 0.0, &mut f);
        let energy = |x: &[Vec3]| {
            let (x3, x4, x1, x2) = corners(x, &H);
            let n1 = (x1 - x3).cross(&(x1 - x4)).norm();
            let n2 = (x2 - x4).cross(&(x2 - x3)).norm();
            let s = sin_half_angle(x, &H);
            k * (x4 - x3).norm_squared() / (n1 + n2) * s * s
        };
        let h = 1e-7;
        for v in 0..4 {
            for axis in 0..3 {
                let mut xp = x.clone();
                xp[v][axis] += h;
                let mut xm = x.clone();
                xm[v][axis] -= h;
                let grad = (energy(&xp) - energy(&xm)) / (2.0 * h);
                let err = (f[v][axis] + grad).abs();
                assert!(
                    err < 1e-2 * f[2].norm(),
                    "vertex {v} axis {axis}: F {} vs -dW {}",
                    f[v][axis],
                    -grad
                );
            }
        }
    }
}
