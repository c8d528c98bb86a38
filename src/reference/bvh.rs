//! A bounding-volume hierarchy over tets: median splits along the longest axis
//! of the centroids' bounds, leaves of at most [`LEAF`] tets.

use glam::DVec3;

pub const LEAF: usize = 4;

#[derive(Debug, Clone, Copy)]
pub struct Node {
    pub lo: DVec3,
    pub hi: DVec3,
    /// Leaf: `count > 0`, tets `first..first+count` of `Bvh::order`.
    /// Inner: `count == 0`, children `first` and `first + 1`.
    pub first: u32,
    pub count: u32,
}

pub struct Bvh {
    pub nodes: Vec<Node>,
    pub order: Vec<u32>,
}

impl Bvh {
    /// Builds over the tets given by their boxes.
    pub fn build(boxes: &[(DVec3, DVec3)]) -> Bvh {
        let mut order: Vec<u32> = (0..boxes.len() as u32).collect();
        let centre = |t: u32| (boxes[t as usize].0 + boxes[t as usize].1) * 0.5;
        let mut nodes = vec![Node {
            lo: DVec3::ZERO,
            hi: DVec3::ZERO,
            first: 0,
            count: 0,
        }];
        // (node index, range of `order`)
        let mut stack = vec![(0usize, 0usize, order.len())];
        while let Some((ni, a, b)) = stack.pop() {
            let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
            let (mut clo, mut chi) = (lo, hi);
            for &t in &order[a..b] {
                lo = lo.min(boxes[t as usize].0);
                hi = hi.max(boxes[t as usize].1);
                let c = centre(t);
                clo = clo.min(c);
                chi = chi.max(c);
            }
            nodes[ni].lo = lo;
            nodes[ni].hi = hi;
            if b - a <= LEAF {
                nodes[ni].first = a as u32;
                nodes[ni].count = (b - a) as u32;
                continue;
            }
            let ext = chi - clo;
            let axis = if ext.x >= ext.y && ext.x >= ext.z {
                0
            } else if ext.y >= ext.z {
                1
            } else {
                2
            };
            let mid = (a + b) / 2;
            order[a..b].select_nth_unstable_by(mid - a, |&p, &q| {
                centre(p)[axis].total_cmp(&centre(q)[axis])
            });
            let left = nodes.len();
            nodes.push(Node {
                lo,
                hi,
                first: 0,
                count: 0,
            });
            nodes.push(Node {
                lo,
                hi,
                first: 0,
                count: 0,
            });
            nodes[ni].first = left as u32;
            nodes[ni].count = 0;
            stack.push((left, a, mid));
            stack.push((left + 1, mid, b));
        }
        Bvh { nodes, order }
    }

    /// Calls `visit` for every tet whose box the ray `o + t·d`, `t ∈ [0, ∞)`, meets.
    pub fn traverse(&self, o: DVec3, d: DVec3, mut visit: impl FnMut(u32)) {
        if self.order.is_empty() {
            return; // no tet: the root is an empty leaf
        }
        let inv = DVec3::ONE / d;
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        stack.push(0);
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            let t0 = (node.lo - o) * inv;
            let t1 = (node.hi - o) * inv;
            let tmin = t0.min(t1);
            let tmax = t0.max(t1);
            // NaN (0·∞ for rays in a slab's plane) must not reject: use f64::max/min semantics.
            let enter = tmin.x.max(tmin.y).max(tmin.z).max(0.0);
            let exit = tmax.x.min(tmax.y).min(tmax.z);
            if !(enter <= exit) {
                continue;
            }
            if node.count > 0 {
                for &t in &self.order[node.first as usize..(node.first + node.count) as usize] {
                    visit(t);
                }
            } else {
                stack.push(node.first);
                stack.push(node.first + 1);
            }
        }
    }
}
