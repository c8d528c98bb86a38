//! The stable sort of `(key, value)` pairs by key that the centroid order
//! takes (`visibility`): a radix sort of the keys' offsets from the least.
//!
//! Only the bits in which the keys differ are sorted: each key's offset
//! `k − min` has at most `bits` of them. Where the pairs are more than a cache
//! holds, one most-significant-digit pass, on every thread, spreads them into
//! buckets in key order, each about [`IN_CACHE`] pairs; each bucket is then
//! sorted by the bits below that digit while it stays in cache, the buckets on
//! every thread. Fewer pairs are sorted in one go the same way. Every pass is a
//! stable counting sort, so equal keys keep their order: the result is the one
//! stable order, whatever the sizes, and each pair crosses main memory about
//! twice however many bits the keys hold.

use rayon::prelude::*;

type Pair = (u32, u32);

/// Pairs a bucket should hold at most to be sorted in cache: 128K pairs, 1 MiB,
/// and as much again for the scratch it is sorted through.
pub const IN_CACHE: usize = 1 << 17;

/// The widest digit a pass in cache takes (its 2048 counters).
const DIGIT_BITS: u32 = 11;

/// The widest digit of the pass that spreads the pairs into buckets.
const SPREAD_BITS: u32 = 12;

/// An f32's bits as a u32 whose unsigned order is the float's order.
pub fn sortable(f: f32) -> u32 {
    let b = f.to_bits();
    if b & 0x8000_0000 != 0 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// The memory a sort works in, kept from one sort to the next (the centroid
/// sort's, one a `Sorter`): the pairs and the scratch they are sorted through.
/// A page the process has not touched costs a fault and the system's zeroing
/// on first use; at 35M cells, taking the 560 MB fresh each frame cost more
/// than the sort itself.
#[derive(Default)]
pub struct Workspace {
    /// The pairs to sort: refilled by the caller (its room kept), sorted in place.
    pub pairs: Vec<Pair>,
    scratch: Vec<Pair>,
}

impl Workspace {
    /// Room for `n` pairs in both, taken and touched now on every thread
    /// (huge pages where the system gives them).
    pub fn reserve(&mut self, n: usize) {
        if self.pairs.capacity() < n {
            self.pairs = crate::mem::touched_room(n, (0, 0));
        }
        self.pairs.clear();
        scratch_for(&mut self.scratch, n);
    }

    /// Sorts [`Workspace::pairs`] by key, ascending and stable.
    pub fn sort(&mut self) {
        let n = self.pairs.len();
        let scratch = scratch_for(&mut self.scratch, n);
        sort_in_buckets_of(&mut self.pairs, scratch, IN_CACHE);
    }
}

/// The first `n` pairs of `scratch`, grown (and touched) to `n` where shorter.
fn scratch_for(scratch: &mut Vec<Pair>, n: usize) -> &mut [Pair] {
    if scratch.len() < n {
        *scratch = crate::mem::huge_map(n, |_| (0, 0));
    }
    &mut scratch[..n]
}

/// Sorts `pairs` through `scratch` (as long) in buckets of about `in_cache`
/// pairs (the tests' small ones reach the spreading pass with few pairs).
fn sort_in_buckets_of(pairs: &mut [Pair], scratch: &mut [Pair], in_cache: usize) {
    let n = pairs.len();
    if n < 2 {
        return;
    }
    let (lo, hi) = if n <= in_cache {
        key_range(pairs)
    } else {
        pairs
            .par_chunks(1 << 16)
            .map(key_range)
            .reduce(|| (u32::MAX, 0), |a, b| (a.0.min(b.0), a.1.max(b.1)))
    };
    let bits = 32 - (hi - lo).leading_zeros();
    if bits == 0 {
        return; // every key the same: already in stable order
    }
    if n <= in_cache {
        if sort_low_bits(pairs, scratch, lo, bits) {
            pairs.copy_from_slice(scratch);
        }
        return;
    }
    // The spreading digit: the top `width` of the `bits`, enough buckets for
    // each to be about `in_cache` pairs.
    let width = n.div_ceil(in_cache).next_power_of_two().trailing_zeros();
    let width = width.clamp(1, SPREAD_BITS).min(bits);
    let below = bits - width;
    let sizes = spread(pairs, scratch, lo, below, width);
    // Bucket by bucket: its pairs in `scratch`, the same range of `pairs` its
    // scratch, and the sorted bucket left in `pairs`.
    let mut buckets = Vec::with_capacity(sizes.len());
    let (mut from, mut to) = (scratch, pairs);
    for &size in &sizes {
        let (f, f_rest) = std::mem::take(&mut from).split_at_mut(size);
        let (t, t_rest) = std::mem::take(&mut to).split_at_mut(size);
        (from, to) = (f_rest, t_rest);
        if size > 0 {
            buckets.push((f, t));
        }
    }
    buckets.into_par_iter().for_each(|(from, to)| {
        if below == 0 || !sort_low_bits(from, to, lo, below) {
            to.copy_from_slice(from);
        }
    });
}

/// The least and the greatest key of `pairs`.
fn key_range(pairs: &[Pair]) -> (u32, u32) {
    pairs
        .iter()
        .fold((u32::MAX, 0), |(a, b), p| (a.min(p.0), b.max(p.0)))
}

/// One stable counting pass of all `pairs` into `out` by the digit of
/// `width` bits at `shift` of each key's offset from `lo`, on every thread:
/// each chunk's digits counted, the chunks' runs of a digit placed one after
/// another in chunk order, the chunks scattered at once. Returns how many
/// pairs each digit holds (the buckets, in order, in `out`).
fn spread(pairs: &[Pair], out: &mut [Pair], lo: u32, shift: u32, width: u32) -> Vec<usize> {
    let n = pairs.len();
    let radix = 1usize << width;
    let digit = move |k: u32| ((k - lo) >> shift) as usize & (radix - 1);
    // A chunk a thread, and none so small that its counts cost more than it.
    let chunk = n.div_ceil(rayon::current_num_threads().max(1)).max(1 << 16);
    let counts: Vec<Vec<usize>> = pairs
        .par_chunks(chunk)
        .map(|c| {
            let mut count = vec![0usize; radix];
            for &(k, _) in c {
                count[digit(k)] += 1;
            }
            count
        })
        .collect();
    let (starts, sizes) = runs(&counts);
    let dst = Scatter::new(out.as_mut_ptr());
    pairs
        .par_chunks(chunk)
        .zip(starts.into_par_iter())
        .for_each(|(c, mut next)| {
            for &p in c {
                let d = digit(p.0);
                // SAFETY: chunk c writes its run of digit d, indices
                // starts[c][d] .. starts[c][d] + counts[c][d]: the runs are
                // disjoint and cover 0..n, the length of `out`.
                unsafe { dst.write(next[d], p) };
                next[d] += 1;
            }
        });
    sizes
}

/// Where each chunk of a counting pass writes each digit's run, from each
/// chunk's counts of the digits: the runs of a digit one after another in
/// chunk order, the digits in order (so the pass is stable). Returns each
/// chunk's starts and how many items each digit holds.
pub(crate) fn runs(counts: &[Vec<usize>]) -> (Vec<Vec<usize>>, Vec<usize>) {
    let radix = counts.first().map_or(0, Vec::len);
    let mut starts = vec![vec![0usize; radix]; counts.len()];
    let mut sizes = vec![0usize; radix];
    let mut at = 0;
    for d in 0..radix {
        for (c, count) in counts.iter().enumerate() {
            starts[c][d] = at;
            at += count[d];
            sizes[d] += count[d];
        }
    }
    (starts, sizes)
}

/// Sorts `a` by the low `bits` of each key's offset from `lo` on this thread,
/// in the fewest counting passes of at most [`DIGIT_BITS`], through `b`
/// (the same length). Returns whether the sorted pairs ended in `b`.
fn sort_low_bits(a: &mut [Pair], b: &mut [Pair], lo: u32, bits: u32) -> bool {
    let passes = bits.div_ceil(DIGIT_BITS);
    let width = bits.div_ceil(passes);
    let mask = (1usize << width) - 1;
    let mut count = vec![0usize; mask + 1];
    let (mut src, mut dst) = (a, b);
    let mut in_b = false;
    for pass in 0..passes {
        let shift = pass * width;
        let digit = |k: u32| ((k - lo) >> shift) as usize & mask;
        count.fill(0);
        for &(k, _) in src.iter() {
            count[digit(k)] += 1;
        }
        if count.contains(&src.len()) {
            continue; // every key has this digit: the pass changes nothing
        }
        let mut at = 0;
        for c in count.iter_mut() {
            (*c, at) = (at, at + *c);
        }
        for &p in src.iter() {
            let d = digit(p.0);
            dst[count[d]] = p;
            count[d] += 1;
        }
        std::mem::swap(&mut src, &mut dst);
        in_b = !in_b;
    }
    in_b
}

/// Where a counting pass's chunks write, shared by the threads: each writes
/// only its own runs ([`runs`]).
pub(crate) struct Scatter<T>(*mut T);
// SAFETY: the threads write disjoint indices and none reads until all are done.
unsafe impl<T: Send> Sync for Scatter<T> {}

impl<T> Scatter<T> {
    pub(crate) fn new(at: *mut T) -> Scatter<T> {
        Scatter(at)
    }

    /// # Safety
    /// `i` is in bounds and written by this thread alone.
    pub(crate) unsafe fn write(&self, i: usize, v: T) {
        self.0.add(i).write(v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `pairs` sorted by [`sort_in_buckets_of`] equal the standard library's
    /// stable sort by key.
    fn check(mut pairs: Vec<Pair>, in_cache: usize) {
        let mut want = pairs.clone();
        want.sort_by_key(|p| p.0);
        let mut scratch = vec![(0, 0); pairs.len()];
        sort_in_buckets_of(&mut pairs, &mut scratch, in_cache);
        assert_eq!(pairs, want, "{} pairs in buckets of {in_cache}", want.len());
    }

    #[test]
    fn radix_sort_is_a_stable_sort() {
        let hashed = |n: u32, m: u32| -> Vec<Pair> {
            (0..n)
                .map(|i| (i.wrapping_mul(2654435761) % m, i))
                .collect()
        };
        // In one go, and spread into buckets (small ones, so that few pairs
        // reach the spreading pass): few distinct keys, many, all 32 bits.
        for in_cache in [IN_CACHE, 64, 1000] {
            check(hashed(5000, 977), in_cache);
            check(hashed(5000, u32::MAX), in_cache);
            check(hashed(20_000, 3), in_cache);
        }
        // Keys of one value, of two far apart, and near u32::MAX (offsets, not
        // keys, are sorted).
        check(vec![(7, 1), (7, 0), (7, 2)], 1);
        check(
            (0..3000)
                .map(|i| (if i % 3 == 0 { 5 } else { u32::MAX }, i))
                .collect(),
            100,
        );
        check(
            (0..3000)
                .map(|i| (u32::MAX - (i * 7919) % 1024, i))
                .collect(),
            100,
        );
        // Most keys in one bucket: a bucket larger than the cache still sorts.
        check(
            (0..50_000)
                .map(|i| (if i % 100 == 0 { i * 40_000 } else { i % 50 }, i))
                .collect(),
            1000,
        );
        // Floats by their sortable bits: the float order, -0 before +0.
        let mut f: Vec<f32> = vec![-3.5, 2.0, -0.0, 0.0, 1e-30, -1e30, 7.25];
        let keyed: Vec<Pair> = f
            .iter()
            .enumerate()
            .map(|(i, &x)| (sortable(x), i as u32))
            .collect();
        let mut ws = Workspace {
            pairs: keyed,
            ..Workspace::default()
        };
        ws.sort();
        let sorted: Vec<f32> = ws.pairs.iter().map(|p| f[p.1 as usize]).collect();
        f.sort_by(f32::total_cmp);
        assert_eq!(sorted, f);
        // Enough pairs for a chunk a thread and buckets of the real size.
        check(
            (0..300_000u32)
                .map(|i| ((i % 5000).wrapping_mul(2654435761), i))
                .collect(),
            IN_CACHE,
        );
    }

    #[test]
    fn a_workspace_sorts_again_in_the_room_it_kept() {
        let mut ws = Workspace::default();
        ws.reserve(1000);
        let room = ws.pairs.capacity();
        for m in [7u32, 977, u32::MAX] {
            ws.pairs.clear();
            ws.pairs
                .extend((0..1000u32).map(|i| (i.wrapping_mul(2654435761) % m, i)));
            let mut want = ws.pairs.clone();
            want.sort_by_key(|p| p.0);
            ws.sort();
            assert_eq!(ws.pairs, want, "keys mod {m}");
            assert_eq!(ws.pairs.capacity(), room, "no fresh room");
        }
        // More pairs than reserved: still sorted (the scratch grown).
        ws.pairs.clear();
        ws.pairs.extend((0..5000u32).rev().map(|i| (i, i)));
        ws.sort();
        assert!(ws.pairs.windows(2).all(|w| w[0].0 <= w[1].0));
    }
}
