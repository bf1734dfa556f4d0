//! Discrete element method: spheres with translation and rotation, Hertz-Mindlin contacts with
//! spheres and plane walls, linked-cell neighbour search, velocity-Verlet integration, critical
//! time steps, and failure detection (non-finite state, overlaps beyond the law's valid range).
//!
//! The paper's Eq. (eq:dem_motion): `m_i d^2 r_i / dt^2 = sum_j F_ij + F_i^ext`, with a similar
//! equation for the rotation, `I_i d omega_i / dt = sum_j r_i n_ij x F_ij^t`.

pub mod hertz_mindlin;
pub mod isa;
pub mod kinematic;
pub(crate) mod lanes;
pub mod material;
pub mod neighbors;
mod parallel;
pub mod particles;
pub mod timestep;
pub mod walls;
mod world;

/// 3-vector of f64 used throughout the core (m, m/s, N, ...).
pub type Vec3 = nalgebra::Vector3<f64>;

pub use isa::{Isa, VectorInstructions};
pub use kinematic::{KinematicSphere, SphereLoad, LOAD_BANDS};
pub use material::{
    ContactTable, ContactVariant, Material, MaterialId, MaterialSpec, PairConstants, PairOverride,
};
pub use neighbors::SpatialOrder;
pub use particles::Particles;
pub use timestep::TimeStepLimits;
pub use walls::PlaneWall;
pub use world::{DemSettings, DemWorld, Diagnostics, OverlapEvent, OverlapPolicy, WorldSnapshot};
