//! blake3 of a byte string given as consecutive pieces, its subtrees hashed
//! in parallel on the current rayon pool.
//!
//! blake3 is a Merkle tree over 1 KiB chunks: the left subtree of any node
//! holds the largest power-of-two number of chunks that leaves at least one
//! byte for the right. Each subtree's chaining value depends only on its
//! bytes and its offset, so subtrees can be hashed independently (and
//! concurrently) and merged; the result is the same 32 bytes as
//! `blake3::hash` of the concatenation, for any number of threads and any
//! split of the bytes into pieces.

use blake3::hazmat::{left_subtree_len, merge_subtrees_non_root, merge_subtrees_root, ChainingValue, HasherExt, Mode};

/// Subtrees at most this long are hashed by one thread: 64 chunks, enough
/// for blake3's widest SIMD (16 chunks at a time) to run at full width.
const LEAF_BYTES: u64 = 64 * blake3::CHUNK_LEN as u64;

thread_local! {
    /// A leaf's bytes when they span more than one piece.
    static LEAF_SCRATCH: std::cell::RefCell<Vec<u8>> = std::cell::RefCell::new(Vec::with_capacity(LEAF_BYTES as usize));
}

/// The concatenation of `pieces`, read by offset.
struct Pieces<'a> {
    pieces: &'a [&'a [u8]],
    /// Offset of each piece's first byte.
    starts: Vec<u64>,
}

impl<'a> Pieces<'a> {
    fn new(pieces: &'a [&'a [u8]]) -> Self {
        let mut at = 0;
        let starts = pieces
            .iter()
            .map(|p| {
                let start = at;
                at += p.len() as u64;
                start
            })
            .collect();
        Pieces { pieces, starts }
    }

    fn len(&self) -> u64 {
        self.starts
            .last()
            .map_or(0, |s| s + self.pieces.last().map_or(0, |p| p.len() as u64))
    }

    /// Hand bytes `[from, from + len)` to `sink`, piece by piece.
    fn feed(&self, sink: &mut impl FnMut(&[u8]), from: u64, len: u64) {
        let end = from + len;
        // The last piece starting at or before `from`.
        let first = self.starts.partition_point(|&s| s <= from).saturating_sub(1);
        for (piece, &start) in self.pieces[first..].iter().zip(&self.starts[first..]) {
            if start >= end {
                break;
            }
            let lo = from.saturating_sub(start) as usize;
            let hi = ((end - start) as usize).min(piece.len());
            if lo < hi {
                sink(&piece[lo..hi]);
            }
        }
    }

    /// Bytes `[from, from + len)` as one slice: borrowed when one piece
    /// holds them all, else copied into `scratch`.
    fn contiguous<'s>(&'s self, from: u64, len: u64, scratch: &'s mut Vec<u8>) -> &'s [u8] {
        let k = self.starts.partition_point(|&s| s <= from).saturating_sub(1);
        if let Some(piece) = self.pieces.get(k) {
            let lo = (from - self.starts[k]) as usize;
            if lo + len as usize <= piece.len() {
                return &piece[lo..lo + len as usize];
            }
        }
        scratch.clear();
        self.feed(&mut |bytes: &[u8]| scratch.extend_from_slice(bytes), from, len);
        scratch
    }

    /// The chaining value of the subtree `[offset, offset + len)` (not the root).
    fn subtree(&self, offset: u64, len: u64) -> ChainingValue {
        if len <= LEAF_BYTES {
            // One `update` of the whole leaf: blake3 then hashes it at its
            // full SIMD width. Fed piece by piece, each piece boundary
            // would cut it into ever smaller subtrees hashed a few chunks
            // at a time.
            return LEAF_SCRATCH.with(|scratch| {
                let mut scratch = scratch.borrow_mut();
                let mut hasher = blake3::Hasher::new();
                hasher.set_input_offset(offset);
                hasher.update(self.contiguous(offset, len, &mut scratch));
                hasher.finalize_non_root()
            });
        }
        let left = left_subtree_len(len);
        let (l, r) = rayon::join(
            || self.subtree(offset, left),
            || self.subtree(offset + left, len - left),
        );
        merge_subtrees_non_root(&l, &r, Mode::Hash)
    }
}

/// `blake3::hash` of the concatenation of `pieces`.
pub(crate) fn hash_pieces(pieces: &[&[u8]]) -> blake3::Hash {
    let all = Pieces::new(pieces);
    let len = all.len();
    if len <= LEAF_BYTES {
        let mut hasher = blake3::Hasher::new();
        all.feed(
            &mut |bytes: &[u8]| {
                hasher.update(bytes);
            },
            0,
            len,
        );
        return hasher.finalize();
    }
    let left = left_subtree_len(len);
    let (l, r) = rayon::join(|| all.subtree(0, left), || all.subtree(left, len - left));
    merge_subtrees_root(&l, &r, Mode::Hash)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bytes that differ from chunk to chunk.
    fn bytes(n: usize) -> Vec<u8> {
        (0..n).map(|k| (k.wrapping_mul(2654435761) >> 7) as u8).collect()
    }

    #[test]
    fn equals_blake3_of_the_concatenation_for_any_length_and_split() {
        let lengths = [0, 1, 1023, 1024, 1025, 65536, 65537, 131072, 200_000, 1_000_003];
        for &n in &lengths {
            let data = bytes(n);
            let expected = blake3::hash(&data);
            assert_eq!(hash_pieces(&[&data]), expected, "one piece of {n}");
            // Uneven cuts, empty pieces included, some straddling chunk and leaf edges.
            let cuts = [0, 3, 3, 1000, 1030, 70_000, 70_001, 150_000, n];
            let mut pieces: Vec<&[u8]> = Vec::new();
            let mut at = 0;
            for &c in &cuts {
                let c = c.min(n).max(at);
                pieces.push(&data[at..c]);
                at = c;
            }
            pieces.push(&data[at..]);
            assert_eq!(hash_pieces(&pieces), expected, "cut {n}");
        }
    }

    #[test]
    fn is_the_same_on_one_and_two_threads() {
        let data = bytes(900_000);
        let on = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| hash_pieces(&[&data[..12345], &data[12345..]]))
        };
        assert_eq!(on(1), on(2));
        assert_eq!(on(1), blake3::hash(&data));
    }
}
