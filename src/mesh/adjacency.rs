//! Face adjacency: the tet across each face of each tet, found by grouping the
//! faces' vertex triples, in time linear in the cells.
//!
//! A face is its three vertices, least first, and the face's own number
//! (`4·tet + i`). One counting pass over the tets, on every thread, spreads
//! the faces into buckets by the range of indices their least vertex lies in,
//! each range a power of two wide and the ranges as many as make a bucket
//! about [`IN_CACHE`] faces where the vertices are used about evenly. Each
//! bucket is then sorted while it stays in cache and its equal triples are
//! paired, the buckets on every thread. The buckets come in the order of their
//! least vertices, so the faces are met in the order of one sort of them all,
//! and a face shared by more than two cells is the one that sort finds first.
//! A mesh whose faces all share one vertex makes one bucket, sorted in
//! `n log n` as one sort of them all would be.

use crate::radix::{runs, Scatter};
use rayon::prelude::*;

/// Marks "no neighbour": the face lies on the boundary.
pub const BOUNDARY: u32 = u32::MAX;

/// The three vertex slots of face `i` (opposite vertex `i`), ordered so that the
/// face is counter-clockwise seen from outside a positively oriented tet.
pub const FACE_VERTS: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// The most tets a mesh may have: each face's number `4·tet + i` is a u32.
pub const MOST_TETS: usize = (u32::MAX / 4) as usize;

/// Faces a bucket should hold to be sorted in cache: 128K, 2 MiB.
pub const IN_CACHE: usize = 1 << 17;

/// The most buckets the faces are spread into (each chunk of the pass keeps a
/// count of each).
const MOST_BUCKETS: usize = 1 << 16;

/// Tets a chunk of the counting pass takes at least: fewer cost more to wake
/// a thread for than to count.
const CHUNK_TETS: usize = 1 << 12;

/// Faces a bucket holds at least where the buckets are more than the cache
/// asks for (so that every thread has some).
const FEW_FACES: usize = 1 << 12;

/// A face as one number whose order is the faces' order: its vertices, least
/// first, in the top 96 bits, and its own number `4·tet + i` in the low 32.
/// Two faces are the same face where the top 96 bits are equal.
type Face = u128;

fn face(vertices: [u32; 3], number: u32) -> Face {
    let mut v = vertices;
    v.sort_unstable();
    (v[0] as u128) << 96 | (v[1] as u128) << 64 | (v[2] as u128) << 32 | number as u128
}

fn vertices(f: Face) -> [u32; 3] {
    [(f >> 96) as u32, (f >> 64) as u32, (f >> 32) as u32]
}

/// The tet whose face `f` is.
fn cell(f: Face) -> u32 {
    f as u32 / 4
}

/// Whether a vertex of `tv` repeats: a collapsed cell, with no faces to share.
pub fn collapsed(tv: &[u32; 4]) -> bool {
    (0..4).any(|i| (i + 1..4).any(|j| tv[i] == tv[j]))
}

/// The four faces of tet `t` with vertices `tv`, none where a vertex repeats
/// ([`collapsed`]).
fn faces_of(t: usize, tv: &[u32; 4]) -> impl Iterator<Item = Face> + '_ {
    let skip = collapsed(tv);
    let first = (t as u32) * 4;
    FACE_VERTS
        .iter()
        .enumerate()
        .filter(move |_| !skip)
        .map(move |(i, fv)| face(fv.map(|k| tv[k]), first + i as u32))
}

/// `neighbors[t][i]`: the tet across face `i` of tet `t`, or [`BOUNDARY`],
/// for at most [`MOST_TETS`] tets whose vertices are below `points`. A face shared by more than two tets is an
/// error naming the first of them and all of them.
pub fn face_adjacency(
    tets: &[[u32; 4]],
    points: usize,
) -> std::result::Result<Vec<[u32; 4]>, (usize, String)> {
    adjacency_in_buckets_of(tets, points, IN_CACHE)
}

/// [`face_adjacency`] with buckets of about `in_cache` faces (the tests' small
/// ones spread small meshes into many).
fn adjacency_in_buckets_of(
    tets: &[[u32; 4]],
    points: usize,
    in_cache: usize,
) -> std::result::Result<Vec<[u32; 4]>, (usize, String)> {
    let most_faces = 4 * tets.len();
    // The least vertex's index shifted right by `shift` is a face's bucket.
    // As many buckets as keep each in cache, and no fewer than a few a thread
    // while each still holds a few thousand faces: a small mesh is paired on
    // every thread too.
    let threads = rayon::current_num_threads().max(1);
    let wanted = most_faces
        .div_ceil(in_cache)
        .max((4 * threads).min(most_faces / FEW_FACES))
        .clamp(1, MOST_BUCKETS);
    let index_bits = usize::BITS - points.max(1).leading_zeros();
    let shift = index_bits.saturating_sub(wanted.next_power_of_two().trailing_zeros());
    let buckets = ((points.max(1) - 1) >> shift) + 1;
    let bucket = move |f: Face| (f >> 96) as usize >> shift;
    let chunk = tets.len().div_ceil(threads).max(CHUNK_TETS);
    let counts: Vec<Vec<usize>> = tets
        .par_chunks(chunk)
        .enumerate()
        .map(|(c, part)| {
            let mut count = vec![0usize; buckets];
            for (t, tv) in part.iter().enumerate() {
                faces_of(c * chunk + t, tv).for_each(|f| count[bucket(f)] += 1);
            }
            count
        })
        .collect();
    let (starts, sizes) = runs(&counts);
    let faces: usize = sizes.iter().sum();
    let mut spread: Vec<Face> = crate::mem::backed_room(faces);
    let dst = Scatter::new(spread.as_mut_ptr());
    tets.par_chunks(chunk)
        .enumerate()
        .zip(starts.into_par_iter())
        .for_each(|((c, part), mut next)| {
            for (t, tv) in part.iter().enumerate() {
                for f in faces_of(c * chunk + t, tv) {
                    let b = bucket(f);
                    // SAFETY: chunk c writes its run of bucket b, which the
                    // counts placed apart from every other run, inside the
                    // `faces` the vector has room for.
                    unsafe { dst.write(next[b], f) };
                    next[b] += 1;
                }
            }
        });
    // SAFETY: the runs cover 0..faces, every one written above.
    unsafe { spread.set_len(faces) };
    // Huge pages: the visibility sort reads the neighbours at random each frame.
    let mut neighbors = crate::mem::huge_backed_vec(tets.len(), [BOUNDARY; 4]);
    let across = Scatter::new(neighbors.as_mut_ptr() as *mut u32);
    let mut parts = Vec::with_capacity(sizes.len());
    let mut rest = spread.as_mut_slice();
    for &size in sizes.iter().filter(|&&s| s > 0) {
        let (part, after) = std::mem::take(&mut rest).split_at_mut(size);
        parts.push(part);
        rest = after;
    }
    let pair = |part: &mut [Face]| {
        part.sort_unstable();
        // SAFETY: a face's number is a slot of `neighbors` (4 a tet), and each
        // face is in one bucket once, so each slot is written once at most.
        unsafe { pair_bucket(part, &across) }
    };
    let shared = if parts.len() == 1 {
        pair(parts.pop().unwrap_or_default())
    } else {
        parts
            .into_par_iter()
            .map(pair)
            .find_first(Option::is_some)
            .flatten()
    };
    match shared {
        Some(e) => Err(e),
        None => Ok(neighbors),
    }
}

/// Pairs the equal faces of one sorted bucket: each face of a pair gets the
/// other's tet as its neighbour, written through `across` (a slot a face).
/// Returns the first face shared by more than two tets as an error.
///
/// # Safety
/// `across` points at a slot for every face number in `part`, and no other
/// thread writes those slots.
unsafe fn pair_bucket(part: &[Face], across: &Scatter<u32>) -> Option<(usize, String)> {
    for group in part.chunk_by(|a, b| a >> 32 == b >> 32) {
        match *group {
            [_] => {}
            [a, b] => {
                across.write(a as u32 as usize, cell(b));
                across.write(b as u32 as usize, cell(a));
            }
            _ => {
                let [x, y, z] = vertices(group[0]);
                let cells: Vec<String> = group.iter().map(|&f| cell(f).to_string()).collect();
                return Some((
                    cell(group[0]) as usize,
                    format!(
                        "face ({x}, {y}, {z}) is shared by {} cells ({}); a tetrahedral mesh allows two",
                        group.len(),
                        cells.join(", ")
                    ),
                ));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Neighbours by one sort of all the faces (the way adjacency was found
    /// before the buckets).
    fn by_one_sort(tets: &[[u32; 4]]) -> std::result::Result<Vec<[u32; 4]>, (usize, String)> {
        let mut faces: Vec<Face> = tets
            .iter()
            .enumerate()
            .flat_map(|(t, tv)| faces_of(t, tv).collect::<Vec<_>>())
            .collect();
        faces.sort_unstable();
        let mut neighbors = vec![[BOUNDARY; 4]; tets.len()];
        let across = Scatter::new(neighbors.as_mut_ptr() as *mut u32);
        // SAFETY: every face number is a slot of `neighbors`, on this thread.
        match unsafe { pair_bucket(&faces, &across) } {
            Some(e) => Err(e),
            None => Ok(neighbors),
        }
    }

    #[test]
    fn buckets_pair_the_faces_as_one_sort_does() {
        let grid = crate::mesh::cells::structured_grid_tets(9, 7, 6);
        let points = 9 * 7 * 6;
        let want = by_one_sort(&grid).unwrap();
        // Interior faces pair, boundary faces stay open.
        let open = want.iter().flatten().filter(|&&n| n == BOUNDARY).count();
        assert_eq!(open, 2 * 2 * (8 * 6 + 8 * 5 + 6 * 5));
        for in_cache in [IN_CACHE, 1, 7, 100, 1000] {
            assert_eq!(
                adjacency_in_buckets_of(&grid, points, in_cache).unwrap(),
                want,
                "buckets of {in_cache}"
            );
        }
        // Vertices renumbered at random and cells shuffled: the buckets are no
        // longer runs of the grid.
        let perm: Vec<u32> = (0..points as u32)
            .map(|i| i.wrapping_mul(2654435761) % 1_000_003)
            .collect();
        let mut shuffled: Vec<[u32; 4]> =
            grid.iter().map(|t| t.map(|v| perm[v as usize])).collect();
        shuffled.reverse();
        let want = by_one_sort(&shuffled).unwrap();
        for in_cache in [IN_CACHE, 3, 50] {
            assert_eq!(
                adjacency_in_buckets_of(&shuffled, 1_000_003, in_cache).unwrap(),
                want
            );
        }
        // A collapsed cell has no faces; its neighbours' faces stay open.
        let mut collapsed = grid.clone();
        collapsed[10][3] = collapsed[10][0];
        let got = adjacency_in_buckets_of(&collapsed, points, 5).unwrap();
        assert_eq!(got, by_one_sort(&collapsed).unwrap());
        assert_eq!(got[10], [BOUNDARY; 4]);
    }

    #[test]
    fn a_face_of_three_cells_is_the_first_one_sort_finds() {
        // Three tets on face (1, 2, 3), and a later face (5, 6, 7) on three
        // more: the error names the first face and its cells in order.
        let tets = vec![
            [0, 1, 2, 3],
            [4, 5, 6, 7],
            [1, 2, 3, 8],
            [9, 1, 3, 2],
            [5, 6, 7, 10],
            [7, 6, 5, 11],
        ];
        let want = by_one_sort(&tets).unwrap_err();
        assert_eq!(want.0, 0);
        assert!(
            want.1
                .contains("face (1, 2, 3) is shared by 3 cells (0, 2, 3)"),
            "{}",
            want.1
        );
        for in_cache in [IN_CACHE, 1, 2] {
            assert_eq!(
                adjacency_in_buckets_of(&tets, 12, in_cache).unwrap_err(),
                want
            );
        }
    }
}
