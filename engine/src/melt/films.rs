//! The lubricated films of a step: neighbour pairs and particle–wall gaps
//! closer than the cutoff h_max, each with its resistance coefficients, and
//! the linear map they define from velocities to forces,
//!
//! (F, T) = −Bᵀ K B (v, ω),  B (v, ω) = the relative surface velocity w of
//! each film, K = c_n n nᵀ + c_t (1 − n nᵀ) per film.
//!
//! Bᵀ K B is symmetric positive semi-definite (the power −F·v − T·ω = wᵀ K w
//! dissipated in the films), which is what the conjugate-gradient solve needs.
//! Films are found from the same neighbour pairs as contacts; each pair's
//! force goes into its own slot, then each particle gathers its pairs in
//! increasing partner order, then its walls — the contact loop's order, so
//! the sums are the same bits for any number of threads.

use rayon::prelude::*;

use super::LubricationModel;
use crate::forces::lubrication::{effective_gap, force, resistance, wall_resistance, PairResistance};
use crate::neighbors::{separation, NeighborList};
use crate::params::Params;
use crate::state::{ParticleState, Vec3, WALL_SLOTS};
use crate::step::wall_gaps;

/// One lubricated film, seen from particle i (for a wall: the particle).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Film {
    pub active: bool,
    /// Unit normal from i to j (from the particle to the wall).
    pub normal: Vec3,
    pub resistance: PairResistance,
}

/// Particles per task of the gather.
const GATHER_CHUNK: usize = 256;

/// Films per task of the pair pass.
const PAIR_CHUNK: usize = 512;

/// An active pair film as the operator streams it: the pair, its radii,
/// normal and coefficients in one cache line.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct PairFilm {
    pub pair: [u32; 2],
    pub radius: [f64; 2],
    pub normal: Vec3,
    pub resistance: PairResistance,
}

/// The films of the current step and the scratch vectors of the solvers.
///
/// `pairs` and `walls` are aligned with the neighbour pairs and the wall
/// slots (the film search and the contact-film rule write them); the operator
/// streams the compact lists [`FilmWork::compact`] builds from them once the
/// step's coefficients are final: the active pair films in pair order, and
/// per particle the films it gathers in the contact loop's order.
#[derive(Debug, Clone, Default)]
pub(crate) struct FilmWork {
    /// Aligned with the neighbour list's pairs.
    pub pairs: Vec<Film>,
    pub walls: Vec<[Film; WALL_SLOTS]>,
    /// Films (pairs + walls) per particle.
    pub count: Vec<u32>,
    /// The active pair films, in pair order (i < j, by i then j).
    pub films: Vec<PairFilm>,
    /// Per particle k, `films[upper[k]..upper[k+1]]` are its films (k, j > k).
    upper: Vec<u32>,
    /// Per particle k, `lower[lower_start[k]..lower_start[k+1]]` index its
    /// films (i < k, k), by increasing i.
    lower_start: Vec<u32>,
    lower: Vec<u32>,
    /// The active wall films, particle by particle in slot order, and each
    /// particle's range `wall_start[k]..wall_start[k+1]`.
    pub wall_films: Vec<Film>,
    wall_start: Vec<u32>,
    /// Per active pair film: the force on i (j gets the opposite).
    pub pair_force: Vec<Vec3>,
}

impl FilmWork {
    /// Find every film of the step from the positions at its start.
    pub fn find(&mut self, params: &Params, lub: &LubricationModel, p: &ParticleState, neighbors: &NeighborList) {
        let eta = lub.viscosity;
        self.pairs.resize(neighbors.pairs.len(), Film::default());
        let pair_film = |pair: &[u32; 2]| {
            let (i, j) = (pair[0] as usize, pair[1] as usize);
            let (ri, rj) = (p.radius[i], p.radius[j]);
            let d = separation(params, &p.position[i], &p.position[j]);
            let distance = d.norm();
            let gap = distance - ri - rj;
            let mean_radius = 0.5 * (ri + rj);
            if gap >= lub.cutoff(mean_radius) || distance == 0.0 {
                return Film::default();
            }
            let h = effective_gap(gap, lub.min_gap(ri + rj));
            Film {
                active: true,
                normal: d / distance,
                resistance: resistance(eta, ri * rj / (ri + rj), mean_radius, h),
            }
        };
        self.pairs
            .par_chunks_mut(PAIR_CHUNK)
            .zip(neighbors.pairs.par_chunks(PAIR_CHUNK))
            .for_each(|(films, pairs)| {
                for (film, pair) in films.iter_mut().zip(pairs) {
                    *film = pair_film(pair);
                }
            });
        let n = p.len();
        self.walls.resize(n, [Film::default(); WALL_SLOTS]);
        let wall_films = |k: usize, walls: &mut [Film; WALL_SLOTS]| {
            let r = p.radius[k];
            for (slot, (normal, gap)) in wall_gaps(params, &p.position[k], r).into_iter().enumerate() {
                walls[slot] = if lub.walls && params.wall_active[slot] && gap < lub.cutoff(r) {
                    Film {
                        active: true,
                        normal,
                        resistance: wall_resistance(eta, r, effective_gap(gap, lub.min_gap(2.0 * r))),
                    }
                } else {
                    Film::default()
                };
            }
        };
        self.walls
            .par_chunks_mut(GATHER_CHUNK)
            .enumerate()
            .for_each(|(c, walls)| {
                for (m, walls) in walls.iter_mut().enumerate() {
                    wall_films(c * GATHER_CHUNK + m, walls);
                }
            });
    }

    /// Build the compact film lists and the film count of every particle
    /// from `pairs` and `walls` as they stand (call again after changing a
    /// coefficient there).
    pub fn compact(&mut self, p: &ParticleState, neighbors: &NeighborList) {
        let n = p.len();
        self.films.clear();
        self.count.clear();
        self.count.resize(n, 0);
        // Upper ranges: films come in pair order, i.e. by i.
        self.upper.clear();
        self.upper.resize(n + 1, 0);
        let (films, upper, count) = (&mut self.films, &mut self.upper, &mut self.count);
        films.extend(
            self.pairs
                .iter()
                .zip(&neighbors.pairs)
                .filter(|(film, _)| film.active)
                .map(|(film, pair)| {
                    upper[pair[0] as usize + 1] += 1;
                    count[pair[1] as usize] += 1;
                    PairFilm {
                        pair: *pair,
                        radius: [p.radius[pair[0] as usize], p.radius[pair[1] as usize]],
                        normal: film.normal,
                        resistance: film.resistance,
                    }
                }),
        );
        for k in 0..n {
            self.upper[k + 1] += self.upper[k];
        }
        // Lower lists by a counting sort on j: films come in (i, j) order, so
        // each j receives its partners i in increasing order.
        self.lower_start.clear();
        self.lower_start.push(0);
        let mut total = 0;
        for k in 0..n {
            total += self.count[k];
            self.lower_start.push(total);
        }
        self.lower.clear();
        self.lower.resize(total as usize, 0);
        let mut next = self.lower_start[..n].to_vec();
        for (index, film) in self.films.iter().enumerate() {
            let slot = &mut next[film.pair[1] as usize];
            self.lower[*slot as usize] = index as u32;
            *slot += 1;
        }
        self.wall_films.clear();
        self.wall_start.clear();
        self.wall_start.reserve(n + 1);
        for k in 0..n {
            self.wall_start.push(self.wall_films.len() as u32);
            self.wall_films.extend(self.walls[k].iter().filter(|f| f.active));
            let own = self.upper[k + 1] - self.upper[k] + self.wall_start_len(k);
            self.count[k] += own;
        }
        self.wall_start.push(self.wall_films.len() as u32);
    }

    /// Active wall films of particle k found so far by `compact`.
    #[inline]
    fn wall_start_len(&self, k: usize) -> u32 {
        self.wall_films.len() as u32 - self.wall_start[k]
    }

    /// Number of active films (pairs + walls).
    pub fn films(&self) -> usize {
        self.films.len() + self.wall_films.len()
    }

    /// (F, T) = −Bᵀ K B (v, ω): the film forces and torques on every particle
    /// for velocities `v` and angular velocities `w`.
    pub fn forces(
        &mut self,
        p: &ParticleState,
        v: &[Vec3],
        w: &[Vec3],
        force_out: &mut [Vec3],
        torque_out: &mut [Vec3],
    ) {
        self.pair_forces(v, w);
        let this = &*self;
        force_out
            .par_chunks_mut(GATHER_CHUNK)
            .zip(torque_out.par_chunks_mut(GATHER_CHUNK))
            .enumerate()
            .for_each(|(c, (f, t))| {
                let first = c * GATHER_CHUNK;
                for (m, (f, t)) in f.iter_mut().zip(t.iter_mut()).enumerate() {
                    (*f, *t) = this.gather(p, first + m, v, w);
                }
            });
    }

    /// The first half of the operator: each active pair film's force on its
    /// i for velocities `v` and angular velocities `w`, into `pair_force`.
    pub fn pair_forces(&mut self, v: &[Vec3], w: &[Vec3]) {
        self.pair_force.resize(self.films.len(), Vec3::zeros());
        self.pair_force
            .par_chunks_mut(PAIR_CHUNK)
            .zip(self.films.par_chunks(PAIR_CHUNK))
            .for_each(|(slots, films)| {
                for (slot, film) in slots.iter_mut().zip(films) {
                    let (i, j) = (film.pair[0] as usize, film.pair[1] as usize);
                    let n = film.normal;
                    let relative = v[i] - v[j] + (film.radius[0] * w[i] + film.radius[1] * w[j]).cross(&n);
                    let (f_n, f_t) = force(&film.resistance, &n, &relative);
                    *slot = f_n + f_t;
                }
            });
    }

    /// The second half: particle k's film force and torque from the pair
    /// forces [`FilmWork::pair_forces`] left, gathered in the contact loop's
    /// order (its films (i < k, k) by increasing i, then (k, j > k) by
    /// increasing j), then its wall films at `v`, `w`.
    #[inline(always)]
    pub fn gather(&self, p: &ParticleState, k: usize, v: &[Vec3], w: &[Vec3]) -> (Vec3, Vec3) {
        let r = p.radius[k];
        let mut fk = Vec3::zeros();
        let mut tk = Vec3::zeros();
        // i and j both turn by (R n) × F_on_i (j feels −F at −R_j n).
        for &index in &self.lower[self.lower_start[k] as usize..self.lower_start[k + 1] as usize] {
            let index = index as usize;
            let on_i = self.pair_force[index];
            tk += (r * self.films[index].normal).cross(&on_i);
            fk -= on_i;
        }
        let own = self.upper[k] as usize..self.upper[k + 1] as usize;
        for (film, on_i) in self.films[own.clone()].iter().zip(&self.pair_force[own]) {
            tk += (r * film.normal).cross(on_i);
            fk += on_i;
        }
        for film in &self.wall_films[self.wall_start[k] as usize..self.wall_start[k + 1] as usize] {
            let n = film.normal;
            let relative = v[k] + (r * w[k]).cross(&n);
            let (f_n, f_t) = force(&film.resistance, &n, &relative);
            let on_k = f_n + f_t;
            fk += on_k;
            tk += (r * n).cross(&on_k);
        }
        (fk, tk)
    }

    /// Each film of particle k (pairs in gather order, then walls) as its
    /// normal and coefficients.
    pub fn films_of(&self, k: usize) -> impl Iterator<Item = (Vec3, PairResistance)> + '_ {
        let lower = self.lower[self.lower_start[k] as usize..self.lower_start[k + 1] as usize]
            .iter()
            .map(|&f| &self.films[f as usize]);
        let upper = self.films[self.upper[k] as usize..self.upper[k + 1] as usize].iter();
        let walls = self.wall_films[self.wall_start[k] as usize..self.wall_start[k + 1] as usize].iter();
        lower
            .chain(upper)
            .map(|f| (f.normal, f.resistance))
            .chain(walls.map(|f| (f.normal, f.resistance)))
    }
}
