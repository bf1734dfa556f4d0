//! Triangle geometry for the wall elements: closest point to a sphere centre with its
//! barycentric coordinates, and the barycentric spreading of a contact force to the vertices
//! (the paper's step 3).

use crate::dem::Vec3;

/// Which feature of the triangle holds the closest point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    /// Strictly inside the triangle.
    Face,
    /// On edge `k`, the edge opposite vertex `k` (interior of the edge).
    Edge(u8),
    /// At vertex `k`.
    Vertex(u8),
}

/// The closest point of a triangle to a query point.
#[derive(Debug, Clone, Copy)]
pub struct ClosestPoint {
    /// The point, m.
    pub point: Vec3,
    /// Barycentric weights of the three vertices (non-negative, sum 1).
    pub weights: [f64; 3],
    /// The feature the point lies on.
    pub feature: Feature,
}

/// Closest point of triangle `(a, b, c)` to `p` (Ericson, Real-Time Collision Detection, 5.1.5:
/// Voronoi regions of the vertices, then the edges, then the face).
#[inline(always)]
pub fn closest_point(p: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> ClosestPoint {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return at_vertex(*a, 0);
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return at_vertex(*b, 1);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return on_edge(a + ab * v, [1.0 - v, v, 0.0], 2);
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return at_vertex(*c, 2);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return on_edge(a + ac * w, [1.0 - w, 0.0, w], 1);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return on_edge(b + (c - b) * w, [0.0, 1.0 - w, w], 0);
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    ClosestPoint {
        point: a + ab * v + ac * w,
        weights: [1.0 - v - w, v, w],
        feature: Feature::Face,
    }
}

fn at_vertex(point: Vec3, k: u8) -> ClosestPoint {
    let mut weights = [0.0; 3];
    weights[k as usize] = 1.0;
    ClosestPoint {
        point,
        weights,
        feature: Feature::Vertex(k),
    }
}

fn on_edge(point: Vec3, weights: [f64; 3], opposite: u8) -> ClosestPoint {
    ClosestPoint {
        point,
        weights,
        feature: Feature::Edge(opposite),
    }
}

/// Spreads a force `f` (N) acting at the point with barycentric `weights` onto the three vertex
/// force accumulators: vertex `k` gets `w_k f`. Because the weights sum to one and the point is
/// `sum w_k x_k`, the total force and the total torque `sum x_k x w_k f = x_c x f` about any
/// origin are those of `f` at the contact point.
#[inline]
pub fn spread(f: &Vec3, weights: &[f64; 3], vertices: [u32; 3], forces: &mut [Vec3]) {
    for k in 0..3 {
        forces[vertices[k] as usize] += f * weights[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> (Vec3, Vec3, Vec3) {
        (
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        )
    }

    #[test]
    fn features_and_weights() {
        let (a, b, c) = tri();
        let cases = [
            (
                Vec3::new(0.2, 0.2, 0.5),
                Feature::Face,
                Vec3::new(0.2, 0.2, 0.0),
            ),
            (Vec3::new(-1.0, -1.0, 0.3), Feature::Vertex(0), a),
            (Vec3::new(2.0, -0.1, 0.0), Feature::Vertex(1), b),
            (Vec3::new(-0.1, 2.0, 0.0), Feature::Vertex(2), c),
            (
                Vec3::new(0.5, -1.0, 0.0),
                Feature::Edge(2),
                Vec3::new(0.5, 0.0, 0.0),
            ),
            (
                Vec3::new(-1.0, 0.5, 0.0),
                Feature::Edge(1),
                Vec3::new(0.0, 0.5, 0.0),
            ),
            (
                Vec3::new(1.0, 1.0, 0.2),
                Feature::Edge(0),
                Vec3::new(0.5, 0.5, 0.0),
            ),
        ];
        for (p, feature, expect) in cases {
            let cp = closest_point(&p, &a, &b, &c);
            assert_eq!(cp.feature, feature, "{p:?}");
            assert!((cp.point - expect).norm() < 1e-15, "{p:?}: {:?}", cp.point);
            let rebuilt = a * cp.weights[0] + b * cp.weights[1] + c * cp.weights[2];
            assert!((rebuilt - cp.point).norm() < 1e-15);
            assert!((cp.weights.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn closest_point_is_no_farther_than_samples_of_the_triangle() {
        let a = Vec3::new(0.3, -0.1, 0.2);
        let b = Vec3::new(1.1, 0.4, -0.3);
        let c = Vec3::new(-0.2, 0.9, 0.5);
        let mut state = 12345u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..500 {
            let p = Vec3::new(rnd() * 4.0 - 2.0, rnd() * 4.0 - 2.0, rnd() * 4.0 - 2.0);
            let d = (closest_point(&p, &a, &b, &c).point - p).norm();
            for _ in 0..50 {
                let (u, v) = (rnd(), rnd());
                let (u, v) = if u + v > 1.0 {
                    (1.0 - u, 1.0 - v)
                } else {
                    (u, v)
                };
                let q = a + (b - a) * u + (c - a) * v;
                assert!(d <= (q - p).norm() + 1e-12);
            }
        }
    }
}
