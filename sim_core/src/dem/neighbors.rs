//! Linked-cell neighbour search building a two-level half Verlet list.
//!
//! Pairs `(i, j)` with `j > i` are listed under `i` in compressed rows (`start[i]..start[i+1]`),
//! sorted by partner index. Two lists are kept:
//!
//! - the **candidate list**, every pair whose centre distance is below `r_i + r_j + skin`, found
//!   by a linked-cell search (LAMMPS/LIGGGHTS `neighbor bin`);
//! - the **contact list**, the candidates closer than `r_i + r_j + contact_skin`
//!   (`contact_skin <= skin`), filtered from the candidate list. Each of its pairs carries its
//!   tangential contact history, which survives a rebuild when the pair is listed again. The
//!   force kernel walks this list only.
//!
//! The world tracks how far any sphere may have moved as the bound `sum over steps of max |v|
//! dt`, which needs no position copy. The contact list is rebuilt when the bound since its last
//! build exceeds `contact_skin / 2`, so no contact is missed in between (`check yes`). It is
//! filtered from the candidates as long as the bound since the cell search is at most
//! `(skin - contact_skin) / 2`: then every pair that can be within `r_i + r_j + contact_skin` was
//! within `r_i + r_j + skin` at the search. Otherwise a new cell search comes first.
//!
//! A filter pass is one distance test per candidate, far cheaper than a cell search, so a small
//! contact skin lets the kernel skip most listed pairs that do not touch without paying for
//! frequent searches (a two-level or "multiple time-step" Verlet list). The kernel sums the
//! forces of the touching pairs in partner order either way, so the state does not depend on
//! either skin (only on the thread split, through the overflow order).

use serde::{Deserialize, Serialize};
use std::ops::Range;

use super::parallel::Team;
use super::Vec3;

/// Two-level half neighbour list: the candidate pairs of a cell search, and the contact list
/// filtered from them, with per-pair contact history.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct NeighborList {
    /// Skin of the candidate list (the cell search), m.
    pub skin: f64,
    /// Skin of the contact list, m, at most `skin`.
    pub contact_skin: f64,
    /// Candidate row starts: the candidates of `i` are
    /// `candidate_partner[candidate_start[i]..candidate_start[i + 1]]`.
    pub candidate_start: Vec<u32>,
    /// Candidate partner `j > i` of each pair within `r_i + r_j + skin` at the last cell search.
    pub candidate_partner: Vec<u32>,
    /// Contact-list row starts: the partners of `i` are `partner[start[i]..start[i + 1]]`.
    pub start: Vec<u32>,
    /// Partner index `j > i` of each pair of the contact list.
    pub partner: Vec<u32>,
    /// Tangential contact history of each listed pair, m. Meaningful only where `touching`.
    pub history: Vec<Vec3>,
    /// 1 where the pair touched at the last force evaluation, else 0. A contact that starts
    /// resets its history, so separated pairs need no write.
    pub touching: Vec<u8>,
    /// Number of contact-list builds so far (each cell search is followed by one).
    pub builds: u64,
    /// Number of cell searches (candidate-list builds) so far.
    pub searches: u64,
    // Scratch reused by every build (no allocation in steady state; each build fills it before
    // reading it, so a snapshot leaves it out).
    #[serde(skip)]
    old_start: Vec<u32>,
    #[serde(skip)]
    old_partner: Vec<u32>,
    #[serde(skip)]
    old_history: Vec<Vec3>,
    #[serde(skip)]
    old_touching: Vec<u8>,
    #[serde(skip)]
    cell_of: Vec<u32>,
    #[serde(skip)]
    cell_start: Vec<u32>,
    #[serde(skip)]
    cell_items: Vec<u32>,
}

/// Largest number of cells a grid may have per sphere before its cells are enlarged, so one
/// escaped sphere far away cannot make the grid huge.
const MAX_CELLS_PER_SPHERE: usize = 8;

impl NeighborList {
    /// Checks that the rows of both lists fit `n` spheres (a restored snapshot's lists).
    pub(crate) fn check(&self, n: usize) -> Result<(), String> {
        for (name, start, partner) in [
            ("contact", &self.start, &self.partner),
            ("candidate", &self.candidate_start, &self.candidate_partner),
        ] {
            if start.len() != n + 1 {
                return Err(format!(
                    "{name} list has {} row starts for {n} spheres",
                    start.len()
                ));
            }
            if start[0] != 0
                || start.windows(2).any(|w| w[0] > w[1])
                || start[n] as usize != partner.len()
            {
                return Err(format!("{name} list rows do not cover its partners"));
            }
            if partner.iter().any(|&j| j as usize >= n) {
                return Err(format!("{name} list names a sphere beyond {n}"));
            }
        }
        if self.history.len() != self.partner.len() || self.touching.len() != self.partner.len() {
            return Err("contact histories do not match the contact list".into());
        }
        Ok(())
    }

    /// An empty one-level list with the given skin (m): the contact skin equals the skin.
    pub fn new(skin: f64) -> Self {
        Self::two_level(skin, skin)
    }

    /// An empty two-level list: candidates within `skin`, contacts within `contact_skin` (m,
    /// clamped to at most `skin`).
    pub fn two_level(skin: f64, contact_skin: f64) -> Self {
        NeighborList {
            skin,
            contact_skin: contact_skin.min(skin),
            ..Default::default()
        }
    }

    /// True when the candidates of the last cell search still hold every pair that can come
    /// within the contact skin, given that no sphere has moved more than `moved` (m) since.
    pub fn candidates_cover(&self, moved: f64) -> bool {
        self.candidate_start.len() > 1 && 2.0 * moved <= self.skin - self.contact_skin
    }

    /// Rebuilds the list for the current positions, keeping the history of pairs that stay listed.
    ///
    /// `old_index`, when the spheres were just renumbered (see [`NeighborList::spatial_order`]),
    /// gives the previous index of each sphere, so histories follow their pairs.
    pub fn rebuild(&mut self, position: &[Vec3], radius: &[f64], old_index: Option<&[u32]>) {
        self.rebuild_on(position, radius, old_index, &Team::solo());
    }

    /// [`NeighborList::rebuild`] with the rows built in `parts` contiguous parts on as many
    /// threads. The list is the same for every `parts`: rows are concatenated in order.
    /// (Spawns the threads for this one call; the world keeps a team and calls `rebuild_on`.)
    pub fn rebuild_in_parts(
        &mut self,
        position: &[Vec3],
        radius: &[f64],
        old_index: Option<&[u32]>,
        parts: usize,
    ) -> std::io::Result<()> {
        let team = Team::new(parts)?;
        self.rebuild_on(position, radius, old_index, &team);
        Ok(())
    }

    /// [`NeighborList::rebuild`] with the rows built in one contiguous part per thread of
    /// `team`, concatenated in order.
    pub(crate) fn rebuild_on(
        &mut self,
        position: &[Vec3],
        radius: &[f64],
        old_index: Option<&[u32]>,
        team: &Team,
    ) {
        self.search_on(position, radius, team);
        self.filter_on(position, radius, old_index, team);
    }

    /// Rebuilds the contact list from the candidates of the last cell search, keeping the
    /// history of pairs that stay listed. Valid only while [`NeighborList::candidates_cover`]
    /// the displacement since that search; the world checks it.
    pub(crate) fn refilter_on(&mut self, position: &[Vec3], radius: &[f64], team: &Team) {
        self.filter_on(position, radius, None, team);
    }

    /// The cell search: every pair within `r_i + r_j + skin` into the candidate list.
    fn search_on(&mut self, position: &[Vec3], radius: &[f64], team: &Team) {
        let n = position.len();
        self.candidate_start.clear();
        self.candidate_partner.clear();
        self.candidate_start.push(0);
        self.searches += 1;
        if n == 0 {
            return;
        }
        let r_max = radius.iter().cloned().fold(0.0, f64::max);
        let grid = self.bin(position, 2.0 * r_max + self.skin);
        let search = CellSearch {
            list: self,
            grid,
            position,
            radius,
        };
        let built = team.map(parts_of(n, team), &|rows: Range<usize>| search.rows(rows));
        for rows in built {
            let base = self.candidate_partner.len() as u32;
            self.candidate_start
                .extend(rows.end.iter().map(|&e| base + e));
            self.candidate_partner.extend_from_slice(&rows.partner);
        }
    }

    /// The contact list: the candidates within `r_i + r_j + contact_skin`, each with the history
    /// and flag it had in the previous contact list.
    fn filter_on(
        &mut self,
        position: &[Vec3],
        radius: &[f64],
        old_index: Option<&[u32]>,
        team: &Team,
    ) {
        let n = position.len();
        std::mem::swap(&mut self.start, &mut self.old_start);
        std::mem::swap(&mut self.partner, &mut self.old_partner);
        std::mem::swap(&mut self.history, &mut self.old_history);
        std::mem::swap(&mut self.touching, &mut self.old_touching);
        self.start.clear();
        self.partner.clear();
        self.history.clear();
        self.touching.clear();
        self.start.push(0);
        self.builds += 1;
        if n == 0 {
            return;
        }
        let filter = ContactFilter {
            list: self,
            position,
            radius,
            old_index,
            had_old: self.old_start.len() == n + 1,
        };
        let built = team.map(parts_of(n, team), &|rows: Range<usize>| filter.rows(rows));
        for rows in built {
            let base = self.partner.len() as u32;
            self.start.extend(rows.end.iter().map(|&e| base + e));
            self.partner.extend_from_slice(&rows.partner);
            self.history.extend_from_slice(&rows.history);
            self.touching.extend_from_slice(&rows.touching);
        }
    }

    /// A renumbering of the spheres by their neighbour cells, `order[new] = old`, in the order
    /// `kind` ([`SpatialOrder`]). Spheres in the same cell keep their order, so the result is
    /// deterministic.
    pub fn spatial_order(
        &mut self,
        position: &[Vec3],
        radius: &[f64],
        kind: SpatialOrder,
    ) -> Vec<u32> {
        if position.is_empty() {
            return Vec::new();
        }
        let r_max = radius.iter().cloned().fold(0.0, f64::max);
        let grid = self.bin(position, 2.0 * r_max + self.skin);
        // Slabs: the longest axis of the grid slowest, then the shortest, the middle one fastest.
        let mut axes = [0usize, 1, 2];
        axes.sort_by_key(|&a| std::cmp::Reverse(grid.dims[a]));
        let [slab, middle, layer] = axes;
        let d = grid.dims;
        let mut keyed: Vec<(u64, u32)> = self
            .cell_of
            .iter()
            .enumerate()
            .map(|(i, &c)| {
                let (x, y, z) = grid.coords(c as usize);
                let key = match kind {
                    SpatialOrder::Morton => morton3(x as u64, y as u64, z as u64),
                    SpatialOrder::Slabs => {
                        let c = [x, y, z];
                        ((c[slab] * d[layer] + c[layer]) * d[middle] + c[middle]) as u64
                    }
                };
                (key, i as u32)
            })
            .collect();
        keyed.sort_unstable();
        keyed.into_iter().map(|(_, i)| i).collect()
    }

    /// Counting sort of the spheres into cells of edge at least `min_cell` (m).
    fn bin(&mut self, position: &[Vec3], min_cell: f64) -> Grid {
        // Non-finite positions (a diverged state, reported by the world right after) must not
        // break the grid: they are left out of the bounds and clamp into an edge cell.
        let mut finite = position.iter().filter(|p| p.iter().all(|c| c.is_finite()));
        let first = finite.next().copied().unwrap_or_else(Vec3::zeros);
        let (mut lo, mut hi) = (first, first);
        for p in finite {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let extent = hi - lo;
        let mut cell = min_cell.max(f64::MIN_POSITIVE);
        let max_cells = (MAX_CELLS_PER_SPHERE * position.len()).max(27);
        let dims = loop {
            // Capped in floating point: a sphere flung far away (a diverging state, reported
            // by the world) must not overflow the cell count.
            let cells = |e: f64| (e / cell).min(1e12) as usize + 1;
            let d = [cells(extent.x), cells(extent.y), cells(extent.z)];
            if d[0].saturating_mul(d[1]).saturating_mul(d[2]) <= max_cells {
                break d;
            }
            cell *= 1.5;
        };
        let grid = Grid {
            origin: lo,
            inv_cell: 1.0 / cell,
            dims,
        };
        let n_cells = dims[0] * dims[1] * dims[2];
        self.cell_of.clear();
        self.cell_of
            .extend(position.iter().map(|p| grid.cell_of(p) as u32));
        self.cell_start.clear();
        self.cell_start.resize(n_cells + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..n_cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.cell_items.clear();
        self.cell_items.resize(position.len(), 0);
        let mut fill = self.cell_start.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.cell_items[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        grid
    }

    /// Number of listed pairs.
    pub fn len(&self) -> usize {
        self.partner.len()
    }

    /// True when no pair is listed.
    pub fn is_empty(&self) -> bool {
        self.partner.is_empty()
    }

    /// Heap bytes held (capacity), including scratch.
    pub fn heap_bytes(&self) -> usize {
        let u = std::mem::size_of::<u32>();
        let v3 = std::mem::size_of::<Vec3>();
        u * (self.candidate_start.capacity()
            + self.candidate_partner.capacity()
            + self.start.capacity()
            + self.partner.capacity()
            + self.old_start.capacity()
            + self.old_partner.capacity()
            + self.cell_of.capacity()
            + self.cell_start.capacity()
            + self.cell_items.capacity())
            + self.touching.capacity()
            + self.old_touching.capacity()
            + v3 * (self.history.capacity() + self.old_history.capacity())
    }
}

/// `parts` contiguous row ranges of `n` rows, one per thread of `team`.
fn parts_of(n: usize, team: &Team) -> Vec<Range<usize>> {
    let parts = team.size().clamp(1, n.max(1));
    (0..parts)
        .map(|k| k * n / parts..(k + 1) * n / parts)
        .collect()
}

/// Candidate rows found by one part of a cell search: `end[k]` is the end of its k-th row
/// within `partner`.
struct CandidateRows {
    end: Vec<u32>,
    partner: Vec<u32>,
}

/// Everything a part of a cell search reads: the binned spheres.
struct CellSearch<'a> {
    list: &'a NeighborList,
    grid: Grid,
    position: &'a [Vec3],
    radius: &'a [f64],
}

impl CellSearch<'_> {
    /// Candidate rows `rows`: partners `j > i` within `r_i + r_j + skin`, sorted by index.
    fn rows(&self, rows: Range<usize>) -> CandidateRows {
        let (l, g) = (self.list, &self.grid);
        let mut out = CandidateRows {
            end: Vec::with_capacity(rows.len()),
            partner: Vec::new(),
        };
        for i in rows {
            let xi = self.position[i];
            let ri = self.radius[i];
            let row_start = out.partner.len();
            let (cx, cy, cz) = g.coords(l.cell_of[i] as usize);
            for z in cz.saturating_sub(1)..=(cz + 1).min(g.dims[2] - 1) {
                for y in cy.saturating_sub(1)..=(cy + 1).min(g.dims[1] - 1) {
                    for x in cx.saturating_sub(1)..=(cx + 1).min(g.dims[0] - 1) {
                        let c = g.index(x, y, z);
                        let items =
                            &l.cell_items[l.cell_start[c] as usize..l.cell_start[c + 1] as usize];
                        for &j in items {
                            let j = j as usize;
                            if j <= i {
                                continue;
                            }
                            let cut = ri + self.radius[j] + l.skin;
                            if (self.position[j] - xi).norm_squared() < cut * cut {
                                out.partner.push(j as u32);
                            }
                        }
                    }
                }
            }
            // Deterministic row order independent of the cell layout: by partner index.
            out.partner[row_start..].sort_unstable();
            out.end.push(out.partner.len() as u32);
        }
        out
    }
}

/// Contact rows built by one part of a filter pass: `end[k]` is the end of its k-th row within
/// `partner`.
struct ContactRows {
    end: Vec<u32>,
    partner: Vec<u32>,
    history: Vec<Vec3>,
    touching: Vec<u8>,
}

/// Everything a part of a filter pass reads: the candidates and the previous contact list.
struct ContactFilter<'a> {
    list: &'a NeighborList,
    position: &'a [Vec3],
    radius: &'a [f64],
    old_index: Option<&'a [u32]>,
    had_old: bool,
}

impl ContactFilter<'_> {
    /// Contact rows `rows`: the candidates within `r_i + r_j + contact_skin`, in candidate
    /// (partner) order, each with the history and touching flag it had in the previous contact
    /// list (zero if it was not listed).
    fn rows(&self, rows: Range<usize>) -> ContactRows {
        let l = self.list;
        let mut out = ContactRows {
            end: Vec::with_capacity(rows.len()),
            partner: Vec::new(),
            history: Vec::new(),
            touching: Vec::new(),
        };
        for i in rows {
            let xi = self.position[i];
            let ri = self.radius[i];
            let candidates = l.candidate_start[i] as usize..l.candidate_start[i + 1] as usize;
            for &j in &l.candidate_partner[candidates] {
                let cut = ri + self.radius[j as usize] + l.contact_skin;
                if (self.position[j as usize] - xi).norm_squared() < cut * cut {
                    let (h, t) = self.previous(i, j as usize);
                    out.partner.push(j);
                    out.history.push(h);
                    out.touching.push(t);
                }
            }
            out.end.push(out.partner.len() as u32);
        }
        out
    }

    /// History and touching flag of the pair (i, j) in the previous contact list.
    fn previous(&self, i: usize, j: usize) -> (Vec3, u8) {
        if !self.had_old {
            return (Vec3::zeros(), 0);
        }
        let l = self.list;
        // The pair was listed under the smaller of its previous indices.
        let (oi, oj) = match self.old_index {
            Some(map) => (map[i], map[j]),
            None => (i as u32, j as u32),
        };
        let (row, partner) = (oi.min(oj) as usize, oi.max(oj));
        // The history is the displacement of the row's partner relative to the row's sphere:
        // it changes sign when the renumbering swaps the two roles.
        let sign = if oi < oj { 1.0 } else { -1.0 };
        let old = l.old_start[row] as usize..l.old_start[row + 1] as usize;
        l.old_partner[old.clone()]
            .binary_search(&partner)
            .map(|pos| {
                (
                    l.old_history[old.start + pos] * sign,
                    l.old_touching[old.start + pos],
                )
            })
            .unwrap_or((Vec3::zeros(), 0))
    }
}

/// The order in which [`NeighborList::spatial_order`] renumbers the spheres.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpatialOrder {
    /// Along a Morton (Z-order) curve through the cells: spheres close in space get close
    /// indices, so the force loop's working set no longer grows with the extent of the packing
    /// (LAMMPS sorts atoms for the same reason). Pays for randomly ordered packings.
    #[default]
    Morton,
    /// In slabs across the longest extent of the packing (cells along the longest axis
    /// slowest, then along the shortest, the middle axis fastest), so that the contiguous
    /// thread chunks are slabs cut where the packing's cross-section is smallest, and the
    /// threads share the fewest spheres, as LAMMPS's processor grid is chosen for the least
    /// surface between sub-domains. Only with two or more threads (the world keeps the order
    /// at one thread). On the bench box, whose lattice order cuts its chunks across the
    /// horizontal 0.1 m x 0.1 m section, this lifted 2 threads by 11 % while the host's two
    /// vCPUs were 370-450 ns apart for a cache-line round trip, and by 8-13 % while they were
    /// 45-50 ns apart (README, "Against LIGGGHTS").
    Slabs,
}

/// Interleaves the low 21 bits of x, y and z (Morton / Z-order code).
fn morton3(x: u64, y: u64, z: u64) -> u64 {
    fn spread(mut v: u64) -> u64 {
        v &= 0x1f_ffff;
        v = (v | v << 32) & 0x001f_0000_0000_ffff;
        v = (v | v << 16) & 0x001f_0000_ff00_00ff;
        v = (v | v << 8) & 0x100f_00f0_0f00_f00f;
        v = (v | v << 4) & 0x10c3_0c30_c30c_30c3;
        v = (v | v << 2) & 0x1249_2492_4924_9249;
        v
    }
    spread(x) | spread(y) << 1 | spread(z) << 2
}

#[derive(Debug, Clone, Copy)]
struct Grid {
    origin: Vec3,
    inv_cell: f64,
    dims: [usize; 3],
}

impl Grid {
    fn cell_of(&self, p: &Vec3) -> usize {
        let d = (p - self.origin) * self.inv_cell;
        let x = (d.x as usize).min(self.dims[0] - 1);
        let y = (d.y as usize).min(self.dims[1] - 1);
        let z = (d.z as usize).min(self.dims[2] - 1);
        self.index(x, y, z)
    }

    fn index(&self, x: usize, y: usize, z: usize) -> usize {
        (z * self.dims[1] + y) * self.dims[0] + x
    }

    fn coords(&self, c: usize) -> (usize, usize, usize) {
        let x = c % self.dims[0];
        let y = (c / self.dims[0]) % self.dims[1];
        let z = c / (self.dims[0] * self.dims[1]);
        (x, y, z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` positions uniform in a cube of edge `side` (m), from a seeded LCG.
    fn random_positions(n: usize, side: f64, seed: u64) -> Vec<Vec3> {
        let mut state = seed;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * side
        };
        (0..n).map(|_| Vec3::new(rnd(), rnd(), rnd())).collect()
    }

    /// The cell list finds exactly the pairs a brute-force search finds.
    #[test]
    fn matches_brute_force() {
        let pos = random_positions(500, 0.05, 12345);
        let radius = vec![0.002; pos.len()];
        let mut list = NeighborList::new(0.0008);
        list.rebuild(&pos, &radius, None);
        let mut brute = 0;
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                if (pos[i] - pos[j]).norm() < 0.0048 {
                    brute += 1;
                    let row = &list.partner[list.start[i] as usize..list.start[i + 1] as usize];
                    assert!(row.contains(&(j as u32)), "pair ({i},{j}) missing");
                }
            }
        }
        assert_eq!(list.len(), brute);
    }

    /// History of a pair that stays listed survives a rebuild.
    #[test]
    fn history_survives_rebuild() {
        let pos = vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0039, 0.0, 0.0)];
        let radius = vec![0.002; 2];
        let mut list = NeighborList::new(0.0008);
        list.rebuild(&pos, &radius, None);
        list.history[0] = Vec3::new(0.0, 1e-6, 0.0);
        list.touching[0] = 1;
        list.rebuild(&pos, &radius, None);
        assert_eq!(list.history[0], Vec3::new(0.0, 1e-6, 0.0));
        assert_eq!(list.touching[0], 1);
    }

    /// After a renumbering the history follows its pair, whichever index is now the smaller.
    #[test]
    fn history_follows_renumbered_pairs() {
        let pos = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.0039, 0.0, 0.0),
            Vec3::new(0.02, 0.0, 0.0),
        ];
        let radius = vec![0.002; 3];
        let mut list = NeighborList::new(0.0008);
        list.rebuild(&pos, &radius, None);
        assert_eq!(list.partner, vec![1]);
        list.history[0] = Vec3::new(0.0, 2e-6, 0.0);
        list.touching[0] = 1;
        // New order: old 2, old 1, old 0 (the pair is now (1, 2), stored under new index 1).
        let order = vec![2u32, 1, 0];
        let renumbered: Vec<Vec3> = order.iter().map(|&o| pos[o as usize]).collect();
        list.rebuild(&renumbered, &radius, Some(&order));
        assert_eq!(list.start, vec![0, 0, 1, 1]);
        assert_eq!(list.partner, vec![2]);
        // Old sphere 0 is now the partner (index 2) of old sphere 1 (index 1): roles swapped.
        assert_eq!(list.history[0], Vec3::new(0.0, -2e-6, 0.0));
        assert_eq!(list.touching[0], 1);
    }

    /// Building the rows in parts gives exactly the serial list, histories included.
    #[test]
    fn parallel_build_equals_serial() {
        let pos = random_positions(800, 0.04, 99);
        let radius = vec![0.002; pos.len()];
        let mut serial = NeighborList::new(0.0008);
        serial.rebuild(&pos, &radius, None);
        for (k, h) in serial.history.iter_mut().enumerate() {
            *h = Vec3::new(k as f64, 0.0, 0.0);
            serial.touching[k] = (k % 2) as u8;
        }
        let mut parallel = serial.clone();
        let moved: Vec<Vec3> = pos.iter().map(|p| p + Vec3::new(1e-4, 0.0, 0.0)).collect();
        serial.rebuild(&moved, &radius, None);
        parallel
            .rebuild_in_parts(&moved, &radius, None, 3)
            .expect("spawn");
        assert_eq!(serial.start, parallel.start);
        assert_eq!(serial.partner, parallel.partner);
        assert_eq!(serial.history, parallel.history);
        assert_eq!(serial.touching, parallel.touching);
        assert!(
            serial.touching.iter().any(|&t| t == 1),
            "histories were carried"
        );
    }

    /// Pairs `(i, j > i)` closer than `r_i + r_j + skin`, by brute force.
    fn brute_pairs(pos: &[Vec3], r: f64, skin: f64) -> Vec<(u32, u32)> {
        let mut pairs = Vec::new();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                if (pos[i] - pos[j]).norm() < 2.0 * r + skin {
                    pairs.push((i as u32, j as u32));
                }
            }
        }
        pairs
    }

    /// The pairs of compressed rows, in row order.
    fn listed(start: &[u32], partner: &[u32]) -> Vec<(u32, u32)> {
        (0..start.len() - 1)
            .flat_map(|i| {
                partner[start[i] as usize..start[i + 1] as usize]
                    .iter()
                    .map(move |&j| (i as u32, j))
            })
            .collect()
    }

    /// The candidate list holds the pairs within the skin, the contact list those within the
    /// contact skin, both in row and partner order.
    #[test]
    fn two_levels_hold_the_pairs_within_their_skins() {
        let pos = random_positions(600, 0.05, 777);
        let radius = vec![0.002; pos.len()];
        let mut list = NeighborList::two_level(0.0008, 0.0001);
        list.rebuild(&pos, &radius, None);
        let candidates = listed(&list.candidate_start, &list.candidate_partner);
        let contacts = listed(&list.start, &list.partner);
        assert_eq!(candidates, brute_pairs(&pos, 0.002, 0.0008));
        assert_eq!(contacts, brute_pairs(&pos, 0.002, 0.0001));
        println!(
            "{} candidate pairs, {} contact pairs",
            candidates.len(),
            contacts.len()
        );
        assert!(contacts.len() < candidates.len());
        assert_eq!((list.builds, list.searches), (1, 1));
        // The contact skin is clamped to the skin.
        assert_eq!(NeighborList::two_level(0.0008, 0.01).contact_skin, 0.0008);
    }

    /// A filter pass after a small motion gives the contact list a fresh search would give,
    /// with the histories of the pairs that stay listed, and leaves the candidates alone.
    #[test]
    fn refilter_equals_a_fresh_search_while_the_candidates_cover_the_motion() {
        let pos = random_positions(600, 0.05, 4242);
        let radius = vec![0.002; pos.len()];
        let mut list = NeighborList::two_level(0.0008, 0.0001);
        list.rebuild(&pos, &radius, None);
        for (k, h) in list.history.iter_mut().enumerate() {
            *h = Vec3::new(k as f64, 1.0, 0.0);
            list.touching[k] = 1;
        }
        let before = list.clone();
        // Each sphere moves by at most 0.3 mm < (skin - contact_skin) / 2 = 0.35 mm.
        let step = 0.0003 / 3f64.sqrt();
        let moved: Vec<Vec3> = pos
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let s = |b: usize| if (k >> b) & 1 == 0 { step } else { -step };
                p + Vec3::new(s(0), s(1), s(2))
            })
            .collect();
        assert!(list.candidates_cover(0.0003) && !list.candidates_cover(0.00036));
        let mut fresh = before.clone();
        list.refilter_on(&moved, &radius, &Team::solo());
        fresh.rebuild(&moved, &radius, None);
        assert_eq!(list.candidate_partner, before.candidate_partner);
        assert_eq!((list.builds, list.searches), (2, 1));
        assert_eq!(list.start, fresh.start);
        assert_eq!(list.partner, fresh.partner);
        assert_eq!(list.history, fresh.history);
        assert_eq!(list.touching, fresh.touching);
        let old = listed(&before.start, &before.partner);
        let kept = listed(&list.start, &list.partner)
            .iter()
            .enumerate()
            .filter(|(k, pair)| {
                let carried = old.binary_search(pair).map(|o| before.history[o]);
                assert_eq!(carried.unwrap_or_else(|_| Vec3::zeros()), list.history[*k]);
                carried.is_ok()
            })
            .count();
        let new = list.len() - kept;
        println!(
            "{} contact pairs before, {} after: {kept} kept with their history, {new} new",
            before.len(),
            list.len()
        );
        assert!(
            kept > 0 && new > 0,
            "the motion must keep some pairs and add others"
        );
    }

    #[test]
    fn morton_order_interleaves() {
        assert_eq!(morton3(1, 0, 0), 1);
        assert_eq!(morton3(0, 1, 0), 2);
        assert_eq!(morton3(0, 0, 1), 4);
        assert_eq!(morton3(3, 3, 3), 63);
        let mut list = NeighborList::new(0.0008);
        let pos: Vec<Vec3> = (0..64)
            .map(|k| {
                Vec3::new(
                    (k % 4) as f64 * 0.005,
                    ((k / 4) % 4) as f64 * 0.005,
                    (k / 16) as f64 * 0.005,
                )
            })
            .collect();
        let order = list.spatial_order(&pos, &vec![0.002; 64], SpatialOrder::Morton);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..64).collect::<Vec<u32>>(), "a permutation");
    }

    /// Slabs: a cloud three times longer in y than in x and z is renumbered with y slowest
    /// (the thread chunks are then slabs across y), then z (the shortest extent), x (the middle
    /// one) fastest.
    #[test]
    fn slab_order_runs_across_the_longest_axis_slowest() {
        let mut list = NeighborList::new(0.0008);
        // 4 x 12 x 3 sites, 5 mm apart (one per cell of 4.8 mm), in an order mixing the axes.
        let mut pos = Vec::new();
        for k in 0..144 {
            let k = (k * 97) % 144;
            let (x, y, z) = (k % 4, (k / 4) % 12, k / 48);
            pos.push(Vec3::new(x as f64, y as f64, z as f64) * 0.005);
        }
        let order = list.spatial_order(&pos, &vec![0.002; pos.len()], SpatialOrder::Slabs);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..144).collect::<Vec<u32>>(), "a permutation");
        let sorted: Vec<Vec3> = order.iter().map(|&o| pos[o as usize]).collect();
        for w in sorted.windows(2) {
            let key = |p: &Vec3| {
                let c = |v: f64| (v / 0.005).round() as i64;
                (c(p.y), c(p.z), c(p.x))
            };
            assert!(key(&w[0]) < key(&w[1]), "{:?} before {:?}", w[0], w[1]);
        }
    }
}
