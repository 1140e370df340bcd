//! Choices between two values made on their bits, without a branch.
//!
//! The pair stage decides "touching or not" for every candidate pair, and in
//! a bed the answers alternate at random: a branch there is mispredicted
//! about every other time. A [`Mask`] chooses by masking the bits, so the
//! loop runs straight through; the chosen value is bit for bit the one a
//! branch would have taken.
//!
//! Sums use the identity element of the operation for the choice not taken:
//! x + (−0) = x and x − (+0) = x for every x, including ±0, so skipping a
//! term and adding its identity give the same bits.

use crate::state::Vec3;

const NEGATIVE_ZERO: u64 = 1 << 63;

/// All ones (take) or all zeros (leave). Made opaque to the optimiser
/// (`black_box`): seeing a 0-or-all-ones mask, it would turn the masking
/// back into the branch this is here to avoid.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Mask(u64);

impl Mask {
    #[inline(always)]
    pub fn of(take: bool) -> Mask {
        Mask(std::hint::black_box((take as u64).wrapping_neg()))
    }

    /// `a` when taken, else `b`.
    #[inline(always)]
    pub fn pick(self, a: f64, b: f64) -> f64 {
        f64::from_bits((a.to_bits() & self.0) | (b.to_bits() & !self.0))
    }

    #[inline(always)]
    fn pick_or(self, v: &Vec3, identity: u64) -> Vec3 {
        let other = identity & !self.0;
        let each = |x: f64| f64::from_bits((x.to_bits() & self.0) | other);
        Vec3::new(each(v.x), each(v.y), each(v.z))
    }

    /// `v` when taken, else −0 in every component (the identity of `+`).
    #[inline(always)]
    pub fn term_of_sum(self, v: &Vec3) -> Vec3 {
        self.pick_or(v, NEGATIVE_ZERO)
    }

    /// `v` when taken, else +0 in every component (the identity of `−`).
    #[inline(always)]
    pub fn term_of_difference(self, v: &Vec3) -> Vec3 {
        self.pick_or(v, 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const VALUES: [f64; 7] = [0.0, -0.0, 1.5, -2.25e-300, f64::INFINITY, f64::MIN_POSITIVE, -7.0];

    #[test]
    fn picks_the_bits_of_the_chosen_value() {
        for a in VALUES {
            for b in VALUES {
                assert_eq!(Mask::of(true).pick(a, b).to_bits(), a.to_bits());
                assert_eq!(Mask::of(false).pick(a, b).to_bits(), b.to_bits());
            }
        }
    }

    #[test]
    fn a_term_not_taken_leaves_every_sum_as_it_was() {
        let junk = Vec3::new(f64::NAN, 3.0, -0.0);
        for x in VALUES {
            let acc = Vec3::new(x, -x, x);
            let added = acc + Mask::of(false).term_of_sum(&junk);
            let subtracted = acc - Mask::of(false).term_of_difference(&junk);
            for k in 0..3 {
                assert_eq!(added[k].to_bits(), acc[k].to_bits());
                assert_eq!(subtracted[k].to_bits(), acc[k].to_bits());
            }
            let v = Vec3::new(1.0, -0.0, 3.0);
            assert_eq!(acc + Mask::of(true).term_of_sum(&v), acc + v);
            assert_eq!(acc - Mask::of(true).term_of_difference(&v), acc - v);
        }
    }
}
