//! The contact figures of the per-step summary — the smallest surface gap
//! and the number of contacts — reduced while the step computes its pair
//! and wall forces, so that the summary does not read the pair forces again.
//! The step counts only what touches (a compare and a move per contact,
//! nothing for the many candidates apart): when something touches, the
//! smallest gap among contacts (negative) is the smallest of all.
//!
//! A minimum and a count are exact in any order, so the reduction gives the
//! same result for any split of the work over threads.

/// Smallest gap and contacts over some pairs and walls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GapExtremes {
    /// Smallest surface gap (m), negative when overlapping; +∞ over nothing.
    pub min_gap: f64,
    /// Pairs and walls in contact.
    pub contacts: usize,
}

impl GapExtremes {
    /// Over no pair and no wall.
    pub const NONE: GapExtremes = GapExtremes {
        min_gap: f64::INFINITY,
        contacts: 0,
    };

    /// With one more gap, in contact or not. A NaN gap is never the
    /// smallest (as with `f64::min`); the comparison alone keeps this to a
    /// compare and a move in the step's pair loop.
    #[inline]
    pub fn with(self, gap: f64, in_contact: bool) -> GapExtremes {
        GapExtremes {
            min_gap: if gap < self.min_gap { gap } else { self.min_gap },
            contacts: self.contacts + in_contact as usize,
        }
    }

    /// Over the pairs and walls of both.
    #[inline]
    pub fn merge(self, other: GapExtremes) -> GapExtremes {
        self.with(other.min_gap, false).counting(other.contacts)
    }

    #[inline]
    fn counting(self, more: usize) -> GapExtremes {
        GapExtremes {
            contacts: self.contacts + more,
            ..self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merges_to_the_minimum_and_the_count_in_any_order() {
        let gaps = [3e-4, -2e-5, 1e-3, -7e-5, 0.0];
        let one_by_one = gaps.iter().fold(GapExtremes::NONE, |e, &g| e.with(g, g < 0.0));
        assert_eq!(
            one_by_one,
            GapExtremes {
                min_gap: -7e-5,
                contacts: 2
            }
        );
        let (a, b) = gaps.split_at(2);
        let halves = b
            .iter()
            .fold(GapExtremes::NONE, |e, &g| e.with(g, g < 0.0))
            .merge(a.iter().fold(GapExtremes::NONE, |e, &g| e.with(g, g < 0.0)));
        assert_eq!(halves, one_by_one);
        assert_eq!(GapExtremes::NONE.merge(GapExtremes::NONE), GapExtremes::NONE);
        // A NaN gap counts as a contact if said so, but is never the minimum.
        assert_eq!(
            one_by_one.with(f64::NAN, true),
            GapExtremes {
                min_gap: -7e-5,
                contacts: 3
            }
        );
    }
}
