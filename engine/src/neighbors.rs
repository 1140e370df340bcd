//! Candidate pairs from a cell list, with a skin: a pair is kept while its
//! surfaces are closer than `reach` (the skin plus any interaction cutoff),
//! and the list is rebuilt once any particle has moved more than half the
//! skin. Pairs are sorted (i < j), and each particle's incident pairs are in
//! increasing partner order, so the force gather sums in a fixed order.

use rayon::prelude::*;

use crate::params::Params;
use crate::state::Vec3;

#[derive(Debug, Clone, Default)]
pub(crate) struct NeighborList {
    /// Candidate pairs, sorted, i < j.
    pub pairs: Vec<[u32; 2]>,
    /// CSR over particles: `incident[start[k]..start[k+1]]` are the pairs
    /// that involve particle k, by increasing partner.
    pub start: Vec<u32>,
    pub incident: Vec<u32>,
    /// `pairs[row[k]..row[k+1]]` are the pairs (k, j > k): the tail of
    /// k's incident list, contiguous.
    pub row: Vec<u32>,
    /// Positions when the list was built (for the rebuild test).
    built_at: Vec<Vec3>,
    /// Surface separation out to which pairs are kept (m).
    reach: f64,
    pub rebuilds: u64,
}

/// Minimum-image separation x_j − x_i on periodic axes.
#[inline]
pub(crate) fn separation(params: &Params, xi: &Vec3, xj: &Vec3) -> Vec3 {
    let mut d = xj - xi;
    for a in 0..3 {
        if params.periodic[a] {
            let l = params.hi[a] - params.lo[a];
            d[a] -= l * (d[a] / l).round();
        }
    }
    d
}

/// Cells the grid may have per particle (plus a few): a domain far larger
/// than its particles (a units slip) gets coarser cells, never more memory.
/// Cells at least `cutoff` wide find the same pairs at any size.
const MAX_CELLS_PER_PARTICLE: usize = 4;
const MIN_CELL_BOUND: usize = 64;

/// Particles per task of the staleness test.
const STALE_CHUNK: usize = 2048;

/// The most cells a grid for `n` particles has.
pub(crate) fn grid_cells_bound(n: f64) -> f64 {
    (n * MAX_CELLS_PER_PARTICLE as f64).max(MIN_CELL_BOUND as f64)
}

/// Coarsen `dims` (each ≥ 1) until the grid has at most
/// `grid_cells_bound(n)` cells, every axis by the same factor.
fn bound_grid(dims: &mut [usize; 3], n: usize) {
    let bound = grid_cells_bound(n as f64);
    let cells = |d: &[usize; 3]| d.iter().map(|&x| x as f64).product::<f64>();
    while cells(dims) > bound {
        let axes = dims.iter().filter(|&&x| x > 1).count() as f64;
        let shrink = (cells(dims) / bound).powf(1.0 / axes).max(1.0 + 1e-9);
        for d in dims.iter_mut() {
            *d = ((*d as f64 / shrink).floor() as usize).max(1);
        }
    }
}

impl NeighborList {
    /// `interaction_range`: surface gap beyond which no pair force acts (0
    /// for contact only; the lubrication cutoff when it is on).
    pub fn new(interaction_range: f64, params: &Params) -> Self {
        NeighborList {
            reach: interaction_range + params.skin,
            ..Default::default()
        }
    }

    /// True when some particle has moved more than half the skin since the
    /// last build (or there has been none).
    pub fn is_stale(&self, params: &Params, position: &[Vec3]) -> bool {
        if self.built_at.len() != position.len() {
            return true;
        }
        let limit = 0.5 * params.skin;
        let limit2 = limit * limit;
        let periodic = params.periodic.iter().any(|&p| p);
        position
            .par_chunks(STALE_CHUNK)
            .zip(self.built_at.par_chunks(STALE_CHUNK))
            .any(|(xs, x0s)| {
                if periodic {
                    xs.iter()
                        .zip(x0s)
                        .any(|(x, x0)| separation(params, x0, x).norm_squared() > limit2)
                } else {
                    xs.iter().zip(x0s).any(|(x, x0)| (x - x0).norm_squared() > limit2)
                }
            })
    }

    /// Rebuild from the current positions.
    pub fn build(&mut self, params: &Params, position: &[Vec3], radius: &[f64]) {
        let n = position.len();
        let cutoff = 2.0 * params.max_radius + self.reach;
        let length = params.box_length();
        let mut dims = [1usize; 3];
        for a in 0..3 {
            if !(params.dimension == 2 && a == 2) {
                dims[a] = ((length[a] / cutoff).floor() as usize).clamp(1, 1 << 20);
            }
        }
        bound_grid(&mut dims, n);
        let cell_of = |x: &Vec3| -> [usize; 3] {
            let mut c = [0usize; 3];
            for a in 0..3 {
                let f = ((x[a] - params.lo[a]) / length[a] * dims[a] as f64).floor();
                c[a] = (f.max(0.0) as usize).min(dims[a] - 1);
            }
            c
        };
        let flat = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
        let n_cells = dims[0] * dims[1] * dims[2];

        // Counting sort of particles into cells (stable: increasing index).
        let cells: Vec<usize> = position.par_iter().map(|x| flat(cell_of(x))).collect();
        let mut cell_start = vec![0u32; n_cells + 1];
        for &c in &cells {
            cell_start[c + 1] += 1;
        }
        for c in 0..n_cells {
            cell_start[c + 1] += cell_start[c];
        }
        let mut fill = cell_start.clone();
        let mut members = vec![0u32; n];
        for (k, &c) in cells.iter().enumerate() {
            members[fill[c] as usize] = k as u32;
            fill[c] += 1;
        }

        // Neighbour cell offsets per axis, without repeats on short periodic axes.
        let offsets = |a: usize, c: usize| -> Vec<usize> {
            let d = dims[a] as isize;
            let mut out: Vec<usize> = Vec::with_capacity(3);
            for o in -1isize..=1 {
                let m = c as isize + o;
                let m = if params.periodic[a] {
                    m.rem_euclid(d)
                } else if m < 0 || m >= d {
                    continue;
                } else {
                    m
                };
                if !out.contains(&(m as usize)) {
                    out.push(m as usize);
                }
            }
            out
        };
        let reach = self.reach;
        let per_particle: Vec<Vec<u32>> = (0..n)
            .into_par_iter()
            .map(|i| {
                let c = cell_of(&position[i]);
                let mut found = Vec::new();
                for cz in offsets(2, c[2]) {
                    for cy in offsets(1, c[1]) {
                        for cx in offsets(0, c[0]) {
                            let cell = flat([cx, cy, cz]);
                            for &j in &members[cell_start[cell] as usize..cell_start[cell + 1] as usize] {
                                if (j as usize) <= i {
                                    continue;
                                }
                                let d = separation(params, &position[i], &position[j as usize]);
                                let limit = radius[i] + radius[j as usize] + reach;
                                if d.norm_squared() < limit * limit {
                                    found.push(j);
                                }
                            }
                        }
                    }
                }
                found.sort_unstable();
                found
            })
            .collect();

        self.pairs.clear();
        for (i, js) in per_particle.iter().enumerate() {
            self.pairs.extend(js.iter().map(|&j| [i as u32, j]));
        }
        // Incident lists: walking pairs in (i, j) order gives each particle
        // its partners in increasing order (first those below it, then above).
        let mut count = vec![0u32; n + 1];
        for p in &self.pairs {
            count[p[0] as usize + 1] += 1;
            count[p[1] as usize + 1] += 1;
        }
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let mut next = count.clone();
        self.incident = vec![0u32; self.pairs.len() * 2];
        for (index, p) in self.pairs.iter().enumerate() {
            for k in p {
                let slot = &mut next[*k as usize];
                self.incident[*slot as usize] = index as u32;
                *slot += 1;
            }
        }
        self.start = count;
        let mut row = vec![0u32; n + 1];
        for p in &self.pairs {
            row[p[0] as usize + 1] += 1;
        }
        for k in 0..n {
            row[k + 1] += row[k];
        }
        self.row = row;
        self.built_at = position.to_vec();
        self.rebuilds += 1;
    }

    /// k's incident pairs split as its list orders them: those (i < k, k)
    /// by increasing i, then the index range of those (k, j > k).
    #[inline]
    pub fn split_incident(&self, k: usize) -> (&[u32], std::ops::Range<usize>) {
        let own = self.row[k] as usize..self.row[k + 1] as usize;
        let lower_end = self.start[k + 1] as usize - own.len();
        (&self.incident[self.start[k] as usize..lower_end], own)
    }
}
