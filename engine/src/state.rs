//! The simulation state: plain data (structure of arrays) that can be hashed,
//! written, read back and compared byte for byte.
//!
//! Canonical layout (all little-endian), used for both the hash and the
//! checkpoint bytes, so that a checkpoint *is* what was hashed:
//!
//! ```text
//! "mush-state-v1"  step:u64  time:f64  n:u64
//! id[n]:u32  species[n]:u16  radius[n]:f64
//! position[n]:[f64;3]  velocity[n]:[f64;3]  angular_velocity[n]:[f64;3]
//! n_pair_springs:u64  { i:u32 j:u32 spring:[f64;3] }   (i < j, sorted, spring ≠ 0)
//! n_wall_springs:u64  { i:u32 wall:u8 spring:[f64;3] } (sorted, spring ≠ 0)
//! [ "fluid"  for u, v, w: len:u64 f64[len]   pressure: len:u64 f64[len]
//!   fluid_fraction: len:u64 f64[len] ]        (only in a scene with a fluid grid)
//! [ "films"  n_pair:u64 { i:u32 j:u32 approach:f64 }
//!            n_wall:u64 { i:u32 wall:u8 approach:f64 } ]
//!                                     (only when some film's approach ≠ 0)
//! ```
//!
//! Springs that are zero are left out: a zero spring and an absent one are the
//! same physics, so the hash does not depend on when the neighbour list was
//! last rebuilt. A scene without a fluid grid writes no fluid section, and a
//! scene whose films keep no approach overlaps (`lubrication.contact_film`
//! unset) no films section, so their bytes (and hashes) are what they were
//! before these existed.

use nalgebra::Vector3;

pub type Vec3 = Vector3<f64>;

/// Up to six axis-aligned walls: 2·axis + (0 for the lo face, 1 for hi).
pub const WALL_SLOTS: usize = 6;

pub(crate) const MAGIC: &[u8] = b"mush-state-v1";
const FLUID_TAG: &[u8] = b"fluid";
const FILMS_TAG: &[u8] = b"films";

/// Per-particle data, one entry per particle in every vector.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParticleState {
    /// Global id, counted from 1 in the order the scene creates particles.
    pub id: Vec<u32>,
    /// Index into the scene's species list.
    pub species: Vec<u16>,
    /// Radius (m).
    pub radius: Vec<f64>,
    /// Centre position (m).
    pub position: Vec<Vec3>,
    /// Velocity (m/s).
    pub velocity: Vec<Vec3>,
    /// Angular velocity (rad/s).
    pub angular_velocity: Vec<Vec3>,
}

impl ParticleState {
    pub fn len(&self) -> usize {
        self.id.len()
    }
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }
    pub(crate) fn push(&mut self, species: u16, radius: f64, position: Vec3, velocity: Vec3) {
        self.id.push(self.id.len() as u32 + 1);
        self.species.push(species);
        self.radius.push(radius);
        self.position.push(position);
        self.velocity.push(velocity);
        self.angular_velocity.push(Vec3::zeros());
    }
}

/// What a contact carries from step to step: the tangential spring
/// elongations ξ_t and, for films with a contact-film rule, the approach
/// overlap δ_a (m) — the largest v_n √(m*/k_n) since the film formed
/// (`melt/approach.rs`).
///
/// `pairs` is sorted (i < j) and, during a run, aligned with the neighbour
/// list's candidate pairs; entries for pairs not in contact (not in a film)
/// are zero. `pair_approach` is empty when no film keeps one.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactHistory {
    pub pairs: Vec<[u32; 2]>,
    pub pair_spring: Vec<Vec3>,
    /// One spring per particle and wall slot.
    pub wall_spring: Vec<[Vec3; WALL_SLOTS]>,
    pub pair_approach: Vec<f64>,
    pub wall_approach: Vec<[f64; WALL_SLOTS]>,
}

impl ContactHistory {
    pub(crate) fn empty(n: usize) -> Self {
        ContactHistory {
            pairs: Vec::new(),
            pair_spring: Vec::new(),
            wall_spring: vec![[Vec3::zeros(); WALL_SLOTS]; n],
            pair_approach: Vec::new(),
            wall_approach: Vec::new(),
        }
    }

    /// True when some film keeps an approach overlap.
    pub fn has_approach(&self) -> bool {
        self.pair_approach.iter().any(|&a| a != 0.0) || self.wall_approach.iter().flatten().any(|&a| a != 0.0)
    }

    /// The springs section of the canonical bytes: the non-zero pair
    /// springs, then the non-zero wall springs, each list after its count.
    fn spring_sections(&self) -> [Sparse; 2] {
        let pairs = sparse(&self.pair_spring, PAIR_ENTRY, |first, springs, out| {
            live_pair_entries(&self.pairs[first..first + springs.len()], springs, out)
        });
        // Few particles touch a wall: no room is set aside for them.
        let walls = sparse(&self.wall_spring, 0, |first, chunk, out| {
            let mut n = 0;
            for (k, springs) in chunk.iter().enumerate() {
                // All six slots tested at once, without a branch per slot;
                // this branch is almost never taken.
                let bits = springs
                    .iter()
                    .fold(0, |acc, s| acc | s.x.to_bits() | s.y.to_bits() | s.z.to_bits());
                if bits << 1 == 0 {
                    continue;
                }
                let i = (first + k) as u32;
                for (w, spring) in springs.iter().enumerate().filter(|(_, s)| nonzero(s)) {
                    let mut entry = [0u8; WALL_ENTRY];
                    entry[..4].copy_from_slice(&i.to_le_bytes());
                    entry[4] = w as u8;
                    entry[5..].copy_from_slice(bytemuck::cast_slice(spring.as_slice()));
                    out.extend_from_slice(&entry);
                    n += 1;
                }
            }
            n
        });
        [pairs, walls]
    }

    /// The films section of the canonical bytes after its tag: the non-zero
    /// pair approach overlaps, then the non-zero wall ones, each after its count.
    fn film_sections(&self) -> [Sparse; 2] {
        let pairs = sparse(&self.pair_approach, 0, |first, chunk, out| {
            let mut n = 0;
            for (k, &a) in chunk.iter().enumerate().filter(|(_, &a)| a != 0.0) {
                let [i, j] = self.pairs[first + k];
                out.extend_from_slice(&i.to_le_bytes());
                out.extend_from_slice(&j.to_le_bytes());
                out.extend_from_slice(&a.to_le_bytes());
                n += 1;
            }
            n
        });
        let walls = sparse(&self.wall_approach, 0, |first, chunk, out| {
            let mut n = 0;
            for (k, approach) in chunk.iter().enumerate() {
                for (w, &a) in approach.iter().enumerate().filter(|(_, &a)| a != 0.0) {
                    out.extend_from_slice(&((first + k) as u32).to_le_bytes());
                    out.push(w as u8);
                    out.extend_from_slice(&a.to_le_bytes());
                    n += 1;
                }
            }
            n
        });
        [pairs, walls]
    }

    /// The history re-aligned to a new sorted list of candidate pairs: springs
    /// of pairs that remain are kept, the others (out of reach, so zero) drop.
    pub(crate) fn realigned(&self, new_pairs: Vec<[u32; 2]>) -> ContactHistory {
        let mut spring = vec![Vec3::zeros(); new_pairs.len()];
        let keeps_approach = !self.pair_approach.is_empty();
        let mut approach = vec![0.0; if keeps_approach { new_pairs.len() } else { 0 }];
        let mut old = 0;
        for (k, pair) in new_pairs.iter().enumerate() {
            while old < self.pairs.len() && self.pairs[old] < *pair {
                old += 1;
            }
            if old < self.pairs.len() && self.pairs[old] == *pair {
                spring[k] = self.pair_spring[old];
                if keeps_approach {
                    approach[k] = self.pair_approach[old];
                }
            }
        }
        ContactHistory {
            pairs: new_pairs,
            pair_spring: spring,
            wall_spring: self.wall_spring.clone(),
            pair_approach: approach,
            wall_approach: self.wall_approach.clone(),
        }
    }
}

/// Everything that determines the future of a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct State {
    pub step: u64,
    /// Simulated time (s) = step · dt, computed, never accumulated.
    pub time: f64,
    pub particles: ParticleState,
    pub contacts: ContactHistory,
    /// The melt's fields on the grid, in a scene with `[fluid.grid]`.
    pub fluid: Option<crate::fluid::FluidState>,
}

/// A blake3 hash of a state's canonical bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct StateHash(pub [u8; 32]);

impl StateHash {
    pub fn to_hex(&self) -> String {
        blake3::Hash::from_bytes(self.0).to_hex().to_string()
    }
    pub fn from_hex(text: &str) -> Option<StateHash> {
        blake3::Hash::from_hex(text).ok().map(|h| StateHash(*h.as_bytes()))
    }
    /// h_n = blake3(h_{n-1} || state_n): one hash proves a whole trajectory.
    pub fn chain(&self, next: &StateHash) -> StateHash {
        let mut h = blake3::Hasher::new();
        h.update(&self.0);
        h.update(&next.0);
        StateHash(*h.finalize().as_bytes())
    }
}

impl std::fmt::Display for StateHash {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.to_hex())
    }
}

/// Items per task when a sparse section is gathered.
const GATHER_CHUNK: usize = 4096;
/// Bytes of a pair spring's entry: i, j (u32) and the spring ([f64; 3]).
const PAIR_ENTRY: usize = 4 + 4 + 24;
/// Bytes of a wall spring's entry: i (u32), the wall slot (u8), the spring.
const WALL_ENTRY: usize = 4 + 1 + 24;

/// A sparse section of the canonical bytes: its entry count (u64), then the
/// entries, gathered chunk by chunk in item order.
struct Sparse {
    count: [u8; 8],
    parts: Vec<Vec<u8>>,
}

impl Sparse {
    fn pieces(&self) -> impl Iterator<Item = &[u8]> {
        std::iter::once(&self.count[..]).chain(self.parts.iter().map(|p| p.as_slice()))
    }
}

/// The entries `entries(first_index, chunk, out)` writes (returning how
/// many) for fixed chunks of `items`, in parallel: the same bytes for any
/// thread count. Each chunk's buffer starts with room for `bytes_per_item`
/// per item.
fn sparse<T: Sync>(
    items: &[T],
    bytes_per_item: usize,
    entries: impl Fn(usize, &[T], &mut Vec<u8>) -> u64 + Sync,
) -> Sparse {
    use rayon::prelude::*;
    let parts: Vec<(u64, Vec<u8>)> = items
        .par_chunks(GATHER_CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut out = Vec::with_capacity(chunk.len() * bytes_per_item);
            let n = entries(c * GATHER_CHUNK, chunk, &mut out);
            (n, out)
        })
        .collect();
    Sparse {
        count: parts.iter().map(|p| p.0).sum::<u64>().to_le_bytes(),
        parts: parts.into_iter().map(|p| p.1).filter(|p| !p.is_empty()).collect(),
    }
}

/// Candidate pairs per block of [`live_pair_entries`].
const ENTRY_BLOCK: usize = 64;

/// Append the entries (i, j, spring) of the candidate pairs whose spring is
/// not zero; returns how many. Every candidate's entry is written into the
/// next free slot of a block on the stack and the slot is kept only when
/// the spring is live, so the loop does not branch on liveness: in a bed,
/// which candidates touch follows no pattern a branch predictor can learn,
/// and a mispredicted branch per candidate cost more than the hash of the
/// entry. Each block's kept entries are appended at once.
fn live_pair_entries(pairs: &[[u32; 2]], springs: &[Vec3], out: &mut Vec<u8>) -> u64 {
    let mut block = [[0u8; PAIR_ENTRY]; ENTRY_BLOCK];
    let mut live = 0;
    for (pairs, springs) in pairs.chunks(ENTRY_BLOCK).zip(springs.chunks(ENTRY_BLOCK)) {
        let mut kept = 0;
        for (pair, spring) in pairs.iter().zip(springs) {
            let entry = &mut block[kept];
            entry[..4].copy_from_slice(&pair[0].to_le_bytes());
            entry[4..8].copy_from_slice(&pair[1].to_le_bytes());
            entry[8..].copy_from_slice(bytemuck::cast_slice(spring.as_slice()));
            kept += usize::from(nonzero(spring));
        }
        out.extend_from_slice(block[..kept].as_flattened());
        live += kept as u64;
    }
    live
}

/// The canonical byte layout is little-endian; on a big-endian machine the
/// bulk casts below would be wrong, so refuse to build there.
#[cfg(not(target_endian = "little"))]
compile_error!("mush's canonical state layout assumes a little-endian target");

/// Some component is not ±0 (a NaN counts as non-zero).
fn nonzero(v: &Vec3) -> bool {
    // The sign bit shifted out: −0.0 is zero, like `!= 0.0` says.
    ((v.x.to_bits() | v.y.to_bits() | v.z.to_bits()) << 1) != 0
}

impl State {
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// The canonical bytes as consecutive pieces, handed to `use_pieces`:
    /// the particle arrays and fluid fields borrowed as they are, the sparse
    /// sections (springs, films) gathered into small buffers.
    fn with_canonical<R>(&self, use_pieces: impl FnOnce(&[&[u8]]) -> R) -> R {
        let p = &self.particles;
        let mut header = Vec::with_capacity(MAGIC.len() + 24);
        header.extend_from_slice(MAGIC);
        header.extend_from_slice(&self.step.to_le_bytes());
        header.extend_from_slice(&self.time.to_le_bytes());
        header.extend_from_slice(&(p.len() as u64).to_le_bytes());
        let springs = self.contacts.spring_sections();
        let fluid_lengths: Vec<[u8; 8]> = self.fluid.as_ref().map_or(Vec::new(), |f| {
            let [u, v, w] = &f.velocity;
            [u, v, w, &f.pressure, &f.fluid_fraction]
                .iter()
                .map(|field| (field.len() as u64).to_le_bytes())
                .collect()
        });
        // No films section when no film keeps an approach overlap.
        let films = Some(self.contacts.film_sections()).filter(|f| f.iter().any(|s| s.count != [0; 8]));

        let mut pieces: Vec<&[u8]> = vec![
            &header,
            bytemuck::cast_slice(&p.id),
            bytemuck::cast_slice(&p.species),
            bytemuck::cast_slice(&p.radius),
            bytemuck::cast_slice(&p.position),
            bytemuck::cast_slice(&p.velocity),
            bytemuck::cast_slice(&p.angular_velocity),
        ];
        pieces.extend(springs.iter().flat_map(Sparse::pieces));
        if let Some(f) = &self.fluid {
            pieces.push(FLUID_TAG);
            let [u, v, w] = &f.velocity;
            for (field, len) in [u, v, w, &f.pressure, &f.fluid_fraction]
                .into_iter()
                .zip(&fluid_lengths)
            {
                pieces.push(len);
                pieces.push(bytemuck::cast_slice(field));
            }
        }
        if let Some(films) = &films {
            pieces.push(FILMS_TAG);
            pieces.extend(films.iter().flat_map(Sparse::pieces));
        }
        use_pieces(&pieces)
    }

    /// blake3 over the canonical little-endian layout; its subtrees are
    /// hashed in parallel on the current rayon pool (the same bytes and the
    /// same hash for any number of threads).
    pub fn hash(&self) -> StateHash {
        StateHash(*self.with_canonical(crate::tree_hash::hash_pieces).as_bytes())
    }

    /// The canonical bytes: a checkpoint, and what `hash` hashes.
    pub fn to_bytes(&self) -> Vec<u8> {
        self.with_canonical(|pieces| pieces.concat())
    }

    /// Read canonical bytes back; `None` if they are not a whole state.
    pub fn from_bytes(bytes: &[u8]) -> Option<State> {
        let mut r = Reader { bytes, at: 0 };
        if r.take(MAGIC.len())? != MAGIC {
            return None;
        }
        let step = r.u64()?;
        let time = r.f64()?;
        let n = usize::try_from(r.u64()?).ok()?;
        let mut p = ParticleState {
            id: (0..n).map(|_| r.u32()).collect::<Option<_>>()?,
            species: (0..n).map(|_| r.u16()).collect::<Option<_>>()?,
            radius: (0..n).map(|_| r.f64()).collect::<Option<_>>()?,
            ..Default::default()
        };
        p.position = (0..n).map(|_| r.vec3()).collect::<Option<_>>()?;
        p.velocity = (0..n).map(|_| r.vec3()).collect::<Option<_>>()?;
        p.angular_velocity = (0..n).map(|_| r.vec3()).collect::<Option<_>>()?;
        let mut contacts = ContactHistory::empty(n);
        let pairs = r.u64()?;
        for _ in 0..pairs {
            let (i, j) = (r.u32()?, r.u32()?);
            contacts.pairs.push([i, j]);
            contacts.pair_spring.push(r.vec3()?);
        }
        let walls = r.u64()?;
        for _ in 0..walls {
            let i = r.u32()? as usize;
            let w = r.take(1)?[0] as usize;
            let spring = r.vec3()?;
            *contacts.wall_spring.get_mut(i)?.get_mut(w)? = spring;
        }
        let fluid = if !r.next_is(FLUID_TAG) {
            None
        } else {
            r.take(FLUID_TAG.len())?;
            let mut field = || -> Option<Vec<f64>> {
                let len = usize::try_from(r.u64()?).ok()?;
                (0..len).map(|_| r.f64()).collect()
            };
            let velocity = [field()?, field()?, field()?];
            Some(crate::fluid::FluidState {
                velocity,
                pressure: field()?,
                fluid_fraction: field()?,
            })
        };
        if r.next_is(FILMS_TAG) {
            r.take(FILMS_TAG.len())?;
            // Approach overlaps align with the springs' pairs (every film's
            // pair is a candidate pair, written whether or not its spring is zero).
            let pairs = r.u64()?;
            let mut approach: Vec<([u32; 2], f64)> = Vec::new();
            for _ in 0..pairs {
                let pair = [r.u32()?, r.u32()?];
                approach.push((pair, r.f64()?));
            }
            let mut merged: Vec<[u32; 2]> = contacts
                .pairs
                .iter()
                .copied()
                .chain(approach.iter().map(|a| a.0))
                .collect();
            merged.sort_unstable();
            merged.dedup();
            let spring: Vec<Vec3> = merged
                .iter()
                .map(|pair| match contacts.pairs.binary_search(pair) {
                    Ok(k) => contacts.pair_spring[k],
                    Err(_) => Vec3::zeros(),
                })
                .collect();
            let mut pair_approach = vec![0.0; merged.len()];
            for (pair, a) in approach {
                pair_approach[merged.binary_search(&pair).ok()?] = a;
            }
            contacts.pairs = merged;
            contacts.pair_spring = spring;
            contacts.pair_approach = pair_approach;
            contacts.wall_approach = vec![[0.0; WALL_SLOTS]; n];
            let walls = r.u64()?;
            for _ in 0..walls {
                let i = r.u32()? as usize;
                let w = r.take(1)?[0] as usize;
                *contacts.wall_approach.get_mut(i)?.get_mut(w)? = r.f64()?;
            }
        }
        if r.at != bytes.len() {
            return None;
        }
        Some(State {
            step,
            time,
            particles: p,
            contacts,
            fluid,
        })
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// True when the unread bytes start with `tag`.
    fn next_is(&self, tag: &[u8]) -> bool {
        self.bytes.get(self.at..).is_some_and(|rest| rest.starts_with(tag))
    }
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let out = self.bytes.get(self.at..self.at.checked_add(n)?)?;
        self.at += n;
        Some(out)
    }
    fn u16(&mut self) -> Option<u16> {
        Some(u16::from_le_bytes(self.take(2)?.try_into().ok()?))
    }
    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn f64(&mut self) -> Option<f64> {
        Some(f64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn vec3(&mut self) -> Option<Vec3> {
        Some(Vec3::new(self.f64()?, self.f64()?, self.f64()?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> State {
        let mut p = ParticleState::default();
        p.push(0, 1e-3, Vec3::new(0.1, 0.2, 0.3), Vec3::new(-1.0, 0.0, 2.0));
        p.push(1, 2e-3, Vec3::new(0.4, 0.5, 0.6), Vec3::zeros());
        let mut contacts = ContactHistory::empty(2);
        contacts.pairs = vec![[0, 1]];
        contacts.pair_spring = vec![Vec3::new(1e-9, 0.0, 0.0)];
        contacts.wall_spring[1][3] = Vec3::new(0.0, 2e-9, 0.0);
        State {
            step: 7,
            time: 7e-6,
            particles: p,
            contacts,
            fluid: None,
        }
    }

    #[test]
    fn bytes_round_trip_exactly() {
        let s = sample();
        let back = State::from_bytes(&s.to_bytes()).unwrap();
        assert_eq!(back, s);
        assert_eq!(back.hash(), s.hash());
        assert!(State::from_bytes(&s.to_bytes()[..50]).is_none());
    }

    #[test]
    fn fluid_fields_round_trip_and_change_the_hash() {
        let dry = sample();
        let mut wet = dry.clone();
        wet.fluid = Some(crate::fluid::FluidState {
            velocity: [vec![0.0, 1e-3, 0.0], vec![2e-3, -1e-3], Vec::new()],
            pressure: vec![5.0, -2.5],
            fluid_fraction: vec![0.9, 0.45],
        });
        let bytes = wet.to_bytes();
        // "fluid" + 5 lengths + 3 + 2 + 0 + 2 + 2 values.
        assert_eq!(bytes.len(), dry.to_bytes().len() + 5 + 5 * 8 + 9 * 8);
        assert_eq!(State::from_bytes(&bytes).unwrap(), wet);
        assert_ne!(wet.hash(), dry.hash());
        assert!(State::from_bytes(&bytes[..bytes.len() - 3]).is_none());
    }

    #[test]
    fn approach_overlaps_round_trip_and_only_they_add_bytes() {
        let dry = sample();
        let mut keeps = dry.clone();
        keeps.contacts.pair_approach = vec![0.0];
        keeps.contacts.wall_approach = vec![[0.0; WALL_SLOTS]; 2];
        // All zero: the same bytes as a history without approach overlaps.
        assert_eq!(keeps.to_bytes(), dry.to_bytes());
        // A pair whose spring is zero but whose film keeps δ_a, and a wall film.
        keeps.contacts = keeps.contacts.realigned(vec![[0, 1], [1, 4]]);
        keeps.contacts.pair_approach[1] = 3e-6;
        keeps.contacts.wall_approach[0][2] = 5e-6;
        let bytes = keeps.to_bytes();
        // "films" + 2 counts + one pair (4 + 4 + 8) + one wall (4 + 1 + 8).
        assert_eq!(bytes.len(), dry.to_bytes().len() + 5 + 16 + 16 + 13);
        let back = State::from_bytes(&bytes).unwrap();
        assert_eq!(back.hash(), keeps.hash());
        assert_eq!(back.contacts.pairs, vec![[0, 1], [1, 4]]);
        assert_eq!(back.contacts.pair_approach, vec![0.0, 3e-6]);
        assert_eq!(back.contacts.pair_spring[0], dry.contacts.pair_spring[0]);
        assert_eq!(back.contacts.wall_approach[0][2], 5e-6);
        assert_ne!(keeps.hash(), dry.hash());
        assert!(State::from_bytes(&bytes[..bytes.len() - 3]).is_none());
    }

    #[test]
    fn zero_springs_do_not_change_the_hash() {
        let s = sample();
        let mut padded = s.clone();
        padded.contacts = s.contacts.realigned(vec![[0, 1], [0, 5], [1, 9]]);
        assert_eq!(padded.contacts.pair_spring[1], Vec3::zeros());
        assert_eq!(padded.hash(), s.hash());
    }

    #[test]
    fn hash_is_blake3_of_the_bytes_for_a_state_of_many_chunks() {
        let mut s = sample();
        // More particles and pairs than one gathering chunk holds.
        for k in 0..9000 {
            let x = k as f64 * 1e-3;
            s.particles
                .push(0, 1e-3, Vec3::new(x, -x, 0.5 * x), Vec3::new(0.0, x, 1.0));
        }
        s.contacts.wall_spring.resize(s.len(), [Vec3::zeros(); WALL_SLOTS]);
        s.contacts.wall_spring[2000][5] = Vec3::new(3e-9, 0.0, -1e-9);
        s.contacts.wall_spring[8500][0] = Vec3::new(-0.0, 0.0, 1e-9);
        s.contacts.wall_spring[8500][1] = Vec3::new(-0.0, 0.0, 0.0);
        s.fluid = Some(crate::fluid::FluidState {
            velocity: [vec![1e-3; 5000], vec![-2e-3; 4000], vec![0.0; 10]],
            pressure: vec![7.0; 3000],
            fluid_fraction: vec![0.6; 3000],
        });
        let pairs: Vec<[u32; 2]> = (0..8999).map(|i| [i, i + 1]).collect();
        s.contacts = s.contacts.realigned(pairs);
        for k in (0..8999).step_by(7) {
            s.contacts.pair_spring[k] = Vec3::new(1e-9 * k as f64, 0.0, 0.0);
        }
        s.contacts.pair_approach = vec![0.0; 8999];
        s.contacts.pair_approach[8] = 2e-6;
        s.contacts.pair_approach[6000] = 1e-6;
        s.contacts.wall_approach = vec![[0.0; WALL_SLOTS]; s.len()];
        s.contacts.wall_approach[17][1] = 4e-6;
        let bytes = s.to_bytes();
        assert!(bytes.len() > 800_000);
        // Every 7th pair has a spring, but the first (k = 0) is zero: 1285 live.
        let springs_at = MAGIC.len() + 24 + 9002 * 86;
        assert_eq!(bytes[springs_at..springs_at + 8], 1285u64.to_le_bytes());
        assert_eq!(s.hash().0, *blake3::hash(&bytes).as_bytes());
        // Pairs with neither spring nor approach are not written: the state
        // read back is the same physics, with the same bytes.
        assert!(State::from_bytes(&bytes).unwrap().to_bytes() == bytes);
    }

    #[test]
    fn any_change_changes_the_hash() {
        let s = sample();
        let mut t = s.clone();
        t.particles.velocity[1].y = 1e-300;
        assert_ne!(t.hash(), s.hash());
    }
}
