//! Lanes: [`LANES`] f64 values operated on side by side, for the hot loops that evaluate one
//! contact law or force element on several pairs at once (the sphere-sphere kernel, the
//! membrane's hinges).
//!
//! Each operation is one loop over the lanes with no data-dependent control flow, which the
//! compiler turns into vector instructions of the instruction set the caller is compiled for
//! ([`super::isa`]; LLVM picks the width: in the AVX-512 copy of the sphere-sphere kernel it
//! emits mostly 256-bit operations, some 512-bit; SSE2 takes four 128-bit ones per 8 lanes).
//! Every lane does the IEEE operation the scalar code does, so a lane's result is the scalar
//! result to the bit when the scalar expression is written in the same order (the helpers below
//! follow nalgebra's: `dot` is `(x x' + y y') + z z'`, `cross` its component formulas).

// Index loops over the lanes are the form the vectorizer maps onto registers.
#![allow(clippy::needless_range_loop)]

/// Lanes per block: one 512-bit register of f64.
pub const LANES: usize = 8;

/// [`LANES`] f64 values, operated on lane by lane. Each operation is one loop over the lanes,
/// which the compiler turns into one vector instruction (or two, four at narrower sets).
#[derive(Clone, Copy)]
pub(crate) struct F8(pub(crate) [f64; LANES]);

/// [`LANES`] conditions, one per lane.
#[derive(Clone, Copy)]
pub(crate) struct M8(pub(crate) [bool; LANES]);

macro_rules! lanewise {
    ($($trait:ident $method:ident $op:tt),*) => {$(
        impl std::ops::$trait for F8 {
            type Output = F8;
            #[inline(always)]
            fn $method(self, o: F8) -> F8 {
                let mut r = [0.0; LANES];
                for l in 0..LANES {
                    r[l] = self.0[l] $op o.0[l];
                }
                F8(r)
            }
        }
    )*};
}
lanewise!(Add add +, Sub sub -, Mul mul *, Div div /);

impl F8 {
    #[inline(always)]
    pub(crate) fn splat(x: f64) -> F8 {
        F8([x; LANES])
    }
    #[inline(always)]
    pub(crate) fn map(self, f: impl Fn(f64) -> f64) -> F8 {
        let mut r = [0.0; LANES];
        for l in 0..LANES {
            r[l] = f(self.0[l]);
        }
        F8(r)
    }
    #[inline(always)]
    pub(crate) fn sqrt(self) -> F8 {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    pub(crate) fn abs(self) -> F8 {
        self.map(f64::abs)
    }
    /// `f64::max` lane by lane (a NaN lane gives the other operand).
    #[inline(always)]
    pub(crate) fn max(self, o: F8) -> F8 {
        let mut r = [0.0; LANES];
        for l in 0..LANES {
            r[l] = self.0[l].max(o.0[l]);
        }
        F8(r)
    }
    #[inline(always)]
    pub(crate) fn min(self, o: F8) -> F8 {
        let mut r = [0.0; LANES];
        for l in 0..LANES {
            r[l] = self.0[l].min(o.0[l]);
        }
        F8(r)
    }
    /// `f64::clamp` lane by lane.
    #[inline(always)]
    pub(crate) fn clamp(self, lo: f64, hi: f64) -> F8 {
        self.map(|x| x.clamp(lo, hi))
    }
    #[inline(always)]
    pub(crate) fn neg(self) -> F8 {
        self.map(|x| -x)
    }
    #[inline(always)]
    pub(crate) fn lt(self, o: F8) -> M8 {
        let mut r = [false; LANES];
        for l in 0..LANES {
            r[l] = self.0[l] < o.0[l];
        }
        M8(r)
    }
    #[inline(always)]
    pub(crate) fn eq(self, o: F8) -> M8 {
        let mut r = [false; LANES];
        for l in 0..LANES {
            r[l] = self.0[l] == o.0[l];
        }
        M8(r)
    }
    #[inline(always)]
    pub(crate) fn gt(self, o: F8) -> M8 {
        let mut r = [false; LANES];
        for l in 0..LANES {
            r[l] = self.0[l] > o.0[l];
        }
        M8(r)
    }
}

impl M8 {
    /// `if m { a } else { b }` lane by lane.
    #[inline(always)]
    pub(crate) fn select(self, a: F8, b: F8) -> F8 {
        let mut r = [0.0; LANES];
        for l in 0..LANES {
            r[l] = if self.0[l] { a.0[l] } else { b.0[l] };
        }
        F8(r)
    }
    #[inline(always)]
    pub(crate) fn or(self, o: M8) -> M8 {
        let mut r = [false; LANES];
        for l in 0..LANES {
            r[l] = self.0[l] | o.0[l];
        }
        M8(r)
    }
    #[inline(always)]
    pub(crate) fn and(self, o: M8) -> M8 {
        let mut r = [false; LANES];
        for l in 0..LANES {
            r[l] = self.0[l] & o.0[l];
        }
        M8(r)
    }
}

/// A 3-vector of lanes.
#[derive(Clone, Copy)]
pub(crate) struct V8(pub(crate) [F8; 3]);

impl V8 {
    #[inline(always)]
    pub(crate) fn load(x: &[[f64; LANES]; 3]) -> V8 {
        V8([F8(x[0]), F8(x[1]), F8(x[2])])
    }
    #[inline(always)]
    pub(crate) fn store(self, x: &mut [[f64; LANES]; 3]) {
        for a in 0..3 {
            x[a] = self.0[a].0;
        }
    }
    #[inline(always)]
    pub(crate) fn x(self) -> F8 {
        self.0[0]
    }
    #[inline(always)]
    pub(crate) fn y(self) -> F8 {
        self.0[1]
    }
    #[inline(always)]
    pub(crate) fn z(self) -> F8 {
        self.0[2]
    }
    #[inline(always)]
    pub(crate) fn add(self, o: V8) -> V8 {
        V8([self.x() + o.x(), self.y() + o.y(), self.z() + o.z()])
    }
    #[inline(always)]
    pub(crate) fn sub(self, o: V8) -> V8 {
        V8([self.x() - o.x(), self.y() - o.y(), self.z() - o.z()])
    }
    /// Each component divided by `s` (nalgebra's `v / s`).
    #[inline(always)]
    pub(crate) fn div(self, s: F8) -> V8 {
        V8([self.x() / s, self.y() / s, self.z() / s])
    }
    #[inline(always)]
    pub(crate) fn neg(self) -> V8 {
        V8([self.x().neg(), self.y().neg(), self.z().neg()])
    }
    #[inline(always)]
    pub(crate) fn scale(self, s: F8) -> V8 {
        V8([self.x() * s, self.y() * s, self.z() * s])
    }
    /// nalgebra's `dot` of a 3-vector: `(x x' + y y') + z z'`.
    #[inline(always)]
    pub(crate) fn dot(self, o: V8) -> F8 {
        self.x() * o.x() + self.y() * o.y() + self.z() * o.z()
    }
    /// nalgebra's `cross`.
    #[inline(always)]
    pub(crate) fn cross(self, o: V8) -> V8 {
        V8([
            self.y() * o.z() - self.z() * o.y(),
            self.z() * o.x() - self.x() * o.z(),
            self.x() * o.y() - self.y() * o.x(),
        ])
    }
    #[inline(always)]
    pub(crate) fn select(m: M8, a: V8, b: V8) -> V8 {
        V8([
            m.select(a.x(), b.x()),
            m.select(a.y(), b.y()),
            m.select(a.z(), b.z()),
        ])
    }
}
