//! The sphere-sphere and sphere-wall contacts of a chunk of rows, in batches.
//!
//! The rows' listed pairs are filtered for touching ones, which are collected into a batch;
//! a full batch is evaluated [`LANES`] pairs at a time by [`hertz_mindlin_lanes`] (the law
//! as vector arithmetic), and its forces are then added to the spheres in the order of the
//! rows and their pairs. Every sum therefore runs in the order of a pair-by-pair walk and every
//! pair's force is the per-pair law's to the bit, so the state is the same, bit for bit, as
//! with [`hertz_mindlin`] called pair by pair (tests `the_lanes_are_the_per_pair_law_bit_for_bit`
//! for the law, and the states recorded with the pair-by-pair kernel in
//! `tests/dem_determinism.rs` and `tests/gripper.rs` for the whole step).
//!
//! The three passes:
//! 1. filter (per listed pair): distance test, touching flag, and the pair appended to the
//!    batch without a branch (its slot is written and the batch grows by the test's 0 or 1);
//! 2. gather and evaluate (per touching pair): both spheres' state and the pair's constants
//!    into lanes, then the law on whole lanes;
//! 3. scatter (per touching pair, in order): forces and torques onto the two spheres, the
//!    history back, the statistics; at each row's end its walls and its own sums.

use std::ops::Range;

use super::{ChunkState, KernelInput, KernelStats};
use crate::dem::hertz_mindlin::{
    hertz_mindlin, hertz_mindlin_lanes, ContactGeometry, ContactLanes,
};
use crate::dem::isa::isa_dispatch;
use crate::dem::lanes::LANES;
use crate::dem::Vec3;

/// Touching pairs per batch: a whole number of lane blocks, about 12 KB with the lanes, so a
/// batch stays in the L1 cache between its passes (16 lane blocks ran 15-20 % slower, 2 about
/// the same as 4).
const BATCH: usize = 4 * LANES;
/// Row ends per batch.
const BATCH_ROWS: usize = 64;

/// The touching pairs collected for one evaluation, and where their rows end.
struct Batch {
    /// Touching pairs collected. The filter writes every listed pair into slot `len` and counts
    /// it only if it touches (so `len < BATCH` whenever it writes: a full batch is evaluated at
    /// once).
    len: usize,
    /// Index of the pair in the chunk's history and flags.
    slot: [u32; BATCH],
    /// The two spheres.
    i: [u32; BATCH],
    j: [u32; BATCH],
    /// The pair did not touch at the last evaluation: its history starts at zero.
    fresh: [bool; BATCH],
    /// The pairs as lanes, `lanes[p / LANES]` lane `p % LANES`.
    lanes: [ContactLanes; BATCH / LANES],
    /// Rows whose last pair has been collected: (row, number of collected pairs at its end).
    row_end: [(u32, u16); BATCH_ROWS],
    rows: usize,
}

/// Sums of the row in progress, carried from one batch to the next.
#[derive(Default)]
struct RowSums {
    force: Vec3,
    torque: Vec3,
}

isa_dispatch! {
    /// Contacts of rows `rows`: every listed pair `(i, j > i)` and every wall against `i`,
    /// compiled for `isa`. `state` holds these rows' histories, flags and force slots, which are
    /// overwritten; forces on spheres beyond the rows go to the chunk's overflow list.
    pub(super) fn contact_kernel = contact_kernel_body(
        inp: &KernelInput, rows: Range<usize>, state: ChunkState
    ) -> KernelStats
}

#[inline(always)]
fn contact_kernel_body(
    inp: &KernelInput,
    rows: Range<usize>,
    mut state: ChunkState,
) -> KernelStats {
    let mut stats = KernelStats::default();
    let pair_base = inp.start[rows.start] as usize;
    state.force.fill(Vec3::zeros());
    state.torque.fill(Vec3::zeros());
    state.overflow.clear();
    let mut batch = Batch {
        len: 0,
        slot: [0; BATCH],
        i: [0; BATCH],
        j: [0; BATCH],
        fresh: [false; BATCH],
        lanes: [ContactLanes::default(); BATCH / LANES],
        row_end: [(0, 0); BATCH_ROWS],
        rows: 0,
    };
    let mut sums = RowSums::default();
    let first = rows.start;
    // The filter's place: row `i`, its listed pair `k`.
    let mut i = rows.start;
    let mut k = inp.start[i] as usize;
    // One call of `evaluate` in the loop (it is inlined: a second call site would double the
    // kernel's code).
    while i < rows.end {
        'fill: while i < rows.end {
            let xi = inp.position[i];
            let ri = inp.radius[i];
            let row_end = inp.start[i + 1] as usize;
            while k < row_end {
                let j = inp.partner[k] as usize;
                let d = inp.position[j] - xi;
                let rs = ri + inp.radius[j];
                let dist2 = d.norm_squared();
                let slot = k - pair_base;
                k += 1;
                // The per-pair test `dist2 >= rs^2` (a NaN distance counts as touching there too).
                #[allow(clippy::neg_cmp_op_on_partial_ord)]
                let touching = !(dist2 >= rs * rs);
                let was = state.touching[slot];
                state.touching[slot] = touching as u8;
                // Written whether or not it touches; only a touching pair is counted.
                let p = batch.len;
                batch.slot[p] = slot as u32;
                batch.i[p] = i as u32;
                batch.j[p] = j as u32;
                batch.fresh[p] = was == 0;
                let lanes = &mut batch.lanes[p / LANES];
                let l = p % LANES;
                for a in 0..3 {
                    lanes.d[a][l] = d[a];
                }
                lanes.dist2[l] = dist2;
                batch.len += touching as usize;
                if batch.len == BATCH {
                    break 'fill;
                }
            }
            batch.row_end[batch.rows] = (i as u32, batch.len as u16);
            batch.rows += 1;
            i += 1;
            if i < rows.end {
                k = inp.start[i] as usize;
            }
            if batch.rows == BATCH_ROWS {
                break;
            }
        }
        evaluate(inp, &mut batch, &mut state, &mut sums, &mut stats, first);
    }
    stats
}

/// Evaluates the batch's pairs and adds them up in order, closing every row that ends in it;
/// the pairs after the last row end belong to the row in progress, whose sums carry on.
#[inline(always)]
fn evaluate(
    inp: &KernelInput,
    batch: &mut Batch,
    state: &mut ChunkState,
    sums: &mut RowSums,
    stats: &mut KernelStats,
    first: usize,
) {
    let len = batch.len;
    // Gather.
    for p in 0..len {
        let (i, j) = (batch.i[p] as usize, batch.j[p] as usize);
        let lanes = &mut batch.lanes[p / LANES];
        let l = p % LANES;
        let c = inp.table.get(inp.material[i], inp.material[j]);
        let history = if batch.fresh[p] {
            Vec3::zeros()
        } else {
            state.history[batch.slot[p] as usize]
        };
        let (vi, vj) = (inp.velocity[i], inp.velocity[j]);
        let (wi, wj) = (inp.angular_velocity[i], inp.angular_velocity[j]);
        for a in 0..3 {
            lanes.velocity_i[a][l] = vi[a];
            lanes.velocity_j[a][l] = vj[a];
            lanes.angular_i[a][l] = wi[a];
            lanes.angular_j[a][l] = wj[a];
            lanes.history[a][l] = history[a];
        }
        lanes.radius_i[l] = inp.radius[i];
        lanes.radius_j[l] = inp.radius[j];
        lanes.inv_mass_i[l] = inp.inv_mass[i];
        lanes.inv_mass_j[l] = inp.inv_mass[j];
        lanes.set_constants(l, c);
    }
    // Evaluate: whole lane blocks (the lanes past `len` hold stale pairs, computed and unused).
    for lanes in &mut batch.lanes[..len.div_ceil(LANES)] {
        hertz_mindlin_lanes(lanes, inp.dt);
    }
    // Scatter, in the order of the rows and their pairs.
    let end = first + state.force.len();
    let mut p = 0;
    for r in 0..batch.rows {
        let (i, row_end) = batch.row_end[r];
        scatter(batch, p..row_end as usize, state, sums, stats, first, end);
        close_row(inp, i as usize, state, sums, stats, first);
        p = row_end as usize;
    }
    scatter(batch, p..len, state, sums, stats, first, end);
    batch.len = 0;
    batch.rows = 0;
}

/// Adds the evaluated pairs `range` of the batch (all of one row) to its spheres.
#[inline(always)]
fn scatter(
    batch: &Batch,
    range: Range<usize>,
    state: &mut ChunkState,
    sums: &mut RowSums,
    stats: &mut KernelStats,
    first: usize,
    end: usize,
) {
    for p in range {
        let lanes = &batch.lanes[p / LANES];
        let l = p % LANES;
        let v = |x: &[[f64; LANES]; 3]| Vec3::new(x[0][l], x[1][l], x[2][l]);
        let (f, ti, tj) = (v(&lanes.force_i), v(&lanes.torque_i), v(&lanes.torque_j));
        state.history[batch.slot[p] as usize] = v(&lanes.history);
        sums.force += f;
        sums.torque += ti;
        let (i, j) = (batch.i[p] as usize, batch.j[p] as usize);
        if j < end {
            state.force[j - first] -= f;
            state.torque[j - first] += tj;
        } else {
            state.overflow.push((j as u32, -f, tj));
        }
        stats.contacts += 1;
        let ratio = lanes.overlap_ratio[l];
        if ratio > stats.max_ratio {
            stats.max_ratio = ratio;
            stats.max_ratio_particle = i;
        }
    }
}

/// Row `i`'s walls, then its own sums onto its slots.
#[inline(always)]
fn close_row(
    inp: &KernelInput,
    i: usize,
    state: &mut ChunkState,
    sums: &mut RowSums,
    stats: &mut KernelStats,
    first: usize,
) {
    let n_walls = inp.walls.len();
    let (xi, vi, wi) = (inp.position[i], inp.velocity[i], inp.angular_velocity[i]);
    let (ri, inv_mi, mat_i) = (inp.radius[i], inp.inv_mass[i], inp.material[i]);
    let near = inp.wall_near[i];
    let mut touching = state.wall_touching[i - first] & near;
    let mut candidates = near;
    while candidates != 0 {
        let w = candidates.trailing_zeros() as usize;
        candidates &= candidates - 1;
        let wall = &inp.walls[w];
        let overlap = ri - wall.distance(&xi);
        let bit = 1u32 << w;
        if overlap <= 0.0 {
            touching &= !bit;
            continue;
        }
        let xi_t = &mut state.wall_history[(i - first) * n_walls + w];
        if touching & bit == 0 {
            *xi_t = Vec3::zeros();
            touching |= bit;
        }
        let n = -wall.normal;
        let rel = -vi - (wi * ri).cross(&n);
        let geom = ContactGeometry {
            overlap,
            normal: n,
            reduced_radius: ri,
            reduced_mass: 1.0 / inv_mi,
            relative_velocity: rel,
        };
        let c = inp.table.get(mat_i, wall.material);
        let cf = hertz_mindlin(c, &geom, xi_t, inp.dt);
        sums.force += cf.force_on_i;
        sums.torque += n.cross(&cf.tangential_on_i) * ri;
        stats.wall_contacts += 1;
        let ratio = overlap / ri;
        if ratio > stats.max_ratio {
            stats.max_ratio = ratio;
            stats.max_ratio_particle = i;
        }
    }
    state.wall_touching[i - first] = touching;
    let sums = std::mem::take(sums);
    state.force[i - first] += sums.force;
    state.torque[i - first] += sums.torque;
}
