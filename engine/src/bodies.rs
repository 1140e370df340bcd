//! The particle state as the pair loop reads it: one record per particle,
//! position and radius in its first 32 bytes (all a candidate pair that does
//! not touch reads), then velocity, spin and mass. A pair's two reads at
//! scattered indices touch two records, not five arrays.
//!
//! The records are copies of the canonical arrays made at the start of the
//! pair stage, so the pair arithmetic sees the same values and gives the
//! same bits.

use rayon::prelude::*;

use crate::state::{ParticleState, Vec3};

/// One particle, packed for the pair loop (96 bytes, 32-byte aligned so that
/// position and radius never straddle a cache line).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(32))]
pub(crate) struct Body {
    pub x: Vec3,
    pub r: f64,
    pub v: Vec3,
    pub w: Vec3,
    pub m: f64,
}

/// Particles per parallel task of the packing.
const PACK_CHUNK: usize = 2048;

/// Pack `p` (and the per-particle masses) into `out`, one record per particle.
pub(crate) fn pack(p: &ParticleState, mass: &[f64], out: &mut Vec<Body>) {
    out.resize(p.len(), Body::default());
    let c = PACK_CHUNK;
    out.par_chunks_mut(c)
        .zip(p.position.par_chunks(c))
        .zip(p.radius.par_chunks(c))
        .zip(p.velocity.par_chunks(c))
        .zip(p.angular_velocity.par_chunks(c))
        .zip(mass.par_chunks(c))
        .for_each(|(((((bs, xs), rs), vs), ws), ms)| {
            let each = bs.iter_mut().zip(xs).zip(rs).zip(vs).zip(ws).zip(ms);
            for (((((b, x), r), v), w), m) in each {
                *b = Body {
                    x: *x,
                    r: *r,
                    v: *v,
                    w: *w,
                    m: *m,
                };
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn position_and_radius_share_one_aligned_half_line() {
        assert_eq!(std::mem::size_of::<Body>(), 96);
        assert_eq!(std::mem::align_of::<Body>(), 32);
        assert_eq!(std::mem::offset_of!(Body, r), 24);
    }

    #[test]
    fn packs_every_field_of_every_particle() {
        let mut p = ParticleState::default();
        for k in 0..5000 {
            let f = k as f64;
            p.push(
                0,
                1e-3 + f * 1e-7,
                Vec3::new(f, 2.0 * f, 3.0 * f),
                Vec3::new(-f, 0.5, f * f),
            );
            p.angular_velocity[k] = Vec3::new(1.0, f, -f);
        }
        let mass: Vec<f64> = (0..5000).map(|k| 1.0 + k as f64).collect();
        let mut out = Vec::new();
        pack(&p, &mass, &mut out);
        assert_eq!(out.len(), 5000);
        for (k, b) in out.iter().enumerate() {
            assert_eq!(
                (b.x, b.r, b.v, b.w, b.m),
                (
                    p.position[k],
                    p.radius[k],
                    p.velocity[k],
                    p.angular_velocity[k],
                    mass[k]
                )
            );
        }
    }
}
