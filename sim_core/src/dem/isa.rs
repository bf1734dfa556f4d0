//! The instruction set of the DEM core's hot loops, chosen at run time: the sphere-sphere force
//! kernel, the integrator, the sphere-triangle and sphere-object contacts, and the membranes'
//! spring, hinge and pressure forces.
//!
//! The default build targets the x86-64 baseline (SSE2), so one binary runs on every x86-64
//! machine. The hot loops are also compiled for AVX2 and for AVX-512 (the x86-64-v3 and -v4
//! feature sets) and the best one the CPU has is taken when a world is built. The state does not
//! depend on the choice, bit for bit: the loops are the same source, Rust never fuses `a * b +
//! c` into one rounding (no contraction without an explicit `mul_add`), and every IEEE operation
//! they use (add, multiply, divide, square root, compare) rounds the same in SSE2 and AVX
//! registers. Only the speed changes (measured in the README, "Against LIGGGHTS").

use std::fmt;

/// Which instruction sets the hot loops may use (a setting; the state does not depend on it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum VectorInstructions {
    /// The best set this CPU has: AVX-512, AVX2 or the baseline.
    #[default]
    Auto,
    /// The x86-64 baseline (SSE2) only.
    Baseline,
}

/// The instruction set a world's hot loops run with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Isa {
    /// The build's own target (x86-64: SSE2; other architectures: their default).
    Baseline,
    /// x86-64-v3: AVX2, FMA, BMI1/2, LZCNT, MOVBE.
    Avx2,
    /// x86-64-v4: the v3 set and AVX-512 F, BW, CD, DQ, VL.
    Avx512,
}

impl Isa {
    /// The set `choice` allows on this CPU.
    pub fn resolve(choice: VectorInstructions) -> Isa {
        match choice {
            VectorInstructions::Baseline => Isa::Baseline,
            VectorInstructions::Auto => Isa::detect(),
        }
    }

    /// The best set this CPU has.
    #[cfg(target_arch = "x86_64")]
    pub fn detect() -> Isa {
        use std::arch::is_x86_feature_detected as has;
        let v3 = has!("avx2")
            && has!("fma")
            && has!("bmi1")
            && has!("bmi2")
            && has!("lzcnt")
            && has!("movbe")
            && has!("popcnt");
        let v4 = v3
            && has!("avx512f")
            && has!("avx512bw")
            && has!("avx512cd")
            && has!("avx512dq")
            && has!("avx512vl");
        if v4 {
            Isa::Avx512
        } else if v3 {
            Isa::Avx2
        } else {
            Isa::Baseline
        }
    }

    /// The best set this CPU has (only the baseline off x86-64).
    #[cfg(not(target_arch = "x86_64"))]
    pub fn detect() -> Isa {
        Isa::Baseline
    }

    /// Short name: `baseline`, `avx2` or `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Baseline => "baseline",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }
}

impl fmt::Display for Isa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Defines `$name(isa, args...)` (with the visibility given, if any), which runs the
/// `#[inline(always)]` function `$body(args...)` compiled for `isa`: one copy per instruction
/// set, each the same source.
macro_rules! isa_dispatch {
    ($(#[$doc:meta])* $vis:vis fn $name:ident = $body:ident ($($arg:ident: $ty:ty),*) -> $ret:ty) => {
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name(isa: $crate::dem::isa::Isa, $($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[allow(clippy::too_many_arguments)]
                #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,movbe,popcnt")]
                fn avx2($($arg: $ty),*) -> $ret {
                    $body($($arg),*)
                }
                #[allow(clippy::too_many_arguments)]
                #[target_feature(
                    enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,avx2,fma,bmi1,bmi2,lzcnt,movbe,popcnt"
                )]
                fn avx512($($arg: $ty),*) -> $ret {
                    $body($($arg),*)
                }
                match isa {
                    // SAFETY: `Isa::detect` found every feature the function enables.
                    $crate::dem::isa::Isa::Avx512 => return unsafe { avx512($($arg),*) },
                    // SAFETY: as above.
                    $crate::dem::isa::Isa::Avx2 => return unsafe { avx2($($arg),*) },
                    $crate::dem::isa::Isa::Baseline => {}
                }
            }
            #[cfg(not(target_arch = "x86_64"))]
            let _ = isa;
            $body($($arg),*)
        }
    };
}

pub(crate) use isa_dispatch;
