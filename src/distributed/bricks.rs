//! The mesh split into K spatial bricks for K ranks (issue 33): a k-d tree
//! balanced by cell count, every cell that crosses a split plane cut exactly at
//! it (`clip.rs`), so the bricks are disjoint; and the bricks' front-to-back
//! order for an eye, from the tree (the child on the eye's side of a split
//! first), which is a visibility order of the bricks whatever the mesh's shape:
//! each brick lies in its own box of the tree.
//!
//! Where the model's images composite in any order (sums, products, maxima),
//! no cell need be cut: a crossing cell goes whole to the side its centroid is
//! on ([`Split::Whole`]), so every brick draws whole cells as one process
//! does and the image differs from one process's by the summation order only
//! (cut cells would change what a table-based path looks up). Where the order
//! matters (`over`, the nearest hit), they are cut ([`Split::Cut`]).
//!
//! K need not be a power of two: a node of k ranks gives ⌊k/2⌋ to the side
//! below its plane and the rest above, and puts its plane at the matching
//! quantile of its cells' centroids. A node of fewer than two cells is not
//! split: its first rank takes its cells and the others are idle (empty bricks).

use super::clip::{Cells, Cut, Plane};
use glam::DVec3;

/// A node of the tree: a split, or a leaf (one rank's brick).
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    Split {
        plane: Plane,
        below: Box<Node>,
        above: Box<Node>,
    },
    /// The brick of rank `rank`, and the ranks after it that have no cells
    /// (`idle`: a node too small to split).
    Leaf { rank: usize, idle: usize },
}

/// The partition: the tree, and per rank its brick's cells (indices into
/// `cells.tets` of the cut mesh: every brick shares the points and fields).
#[derive(Debug, Clone)]
pub struct Bricks {
    pub tree: Node,
    pub cells: Cells,
    /// Per rank, the tets of its brick (possibly none).
    pub bricks: Vec<Vec<[u32; 4]>>,
}

/// What a split plane does to the cells that cross it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Split {
    /// Cut exactly at it: the bricks are disjoint.
    Cut,
    /// Left whole, on the side of their centroid.
    Whole,
}

impl Split {
    /// Cut where the model's images composite in order, else whole.
    pub fn for_model(model: crate::optics::Model) -> Split {
        if super::composite::ordered(super::composite::rule(model)) {
            Split::Cut
        } else {
            Split::Whole
        }
    }
}

/// Splits `cells` into `ranks` bricks.
pub fn partition(mut cells: Cells, ranks: usize, how: Split) -> Bricks {
    let ranks = ranks.max(1);
    let mut bricks = vec![Vec::new(); ranks];
    let all = std::mem::take(&mut cells.tets);
    let tree = split(&mut cells, all, (0, ranks), how, &mut bricks);
    Bricks {
        tree,
        cells,
        bricks,
    }
}

/// The node for ranks `first .. first + count` and the tets `tets`.
fn split(
    cells: &mut Cells,
    tets: Vec<[u32; 4]>,
    (first, count): (usize, usize),
    how: Split,
    bricks: &mut [Vec<[u32; 4]>],
) -> Node {
    if count == 1 || tets.len() < 2 {
        bricks[first] = tets;
        return Node::Leaf {
            rank: first,
            idle: count - 1,
        };
    }
    let below_ranks = count / 2;
    let centroids: Vec<DVec3> = tets.iter().map(|t| cells.centroid(t)).collect();
    let axis = widest_axis(&centroids);
    // The first k cells by centroid go below.
    let k = (tets.len() * below_ranks / count).clamp(1, tets.len() - 1);
    let mut by_centroid: Vec<usize> = (0..tets.len()).collect();
    by_centroid.select_nth_unstable_by(k, |&a, &b| {
        centroids[a][axis].total_cmp(&centroids[b][axis])
    });
    let at = centroids[by_centroid[k]][axis];
    let plane = Plane {
        axis,
        at: match how {
            Split::Cut => fewest_cut(
                cells,
                &tets,
                axis,
                at,
                window(&centroids, &by_centroid, k, axis),
            ),
            Split::Whole => at,
        },
    };
    let (below, above) = match how {
        Split::Cut => Cut::new(cells, plane).split(&tets),
        Split::Whole => (
            by_centroid[..k].iter().map(|&t| tets[t]).collect(),
            by_centroid[k..].iter().map(|&t| tets[t]).collect(),
        ),
    };
    drop(tets);
    let below = split(cells, below, (first, below_ranks), how, bricks);
    let above = split(
        cells,
        above,
        (first + below_ranks, count - below_ranks),
        how,
        bricks,
    );
    Node::Split {
        plane,
        below: Box::new(below),
        above: Box::new(above),
    }
}

/// The axis the points spread most along.
fn widest_axis(points: &[DVec3]) -> usize {
    let (lo, hi) = points.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let extent = hi - lo;
    (0..3)
        .max_by(|&a, &b| extent[a].total_cmp(&extent[b]))
        .unwrap_or(0)
}

/// A tree planned from centroids alone (a sample of every rank's cells, when
/// no rank holds the mesh): each node's plane at the quantile of its share,
/// on the axis its centroids spread most along.
pub fn plan(centroids: Vec<DVec3>, ranks: usize) -> Node {
    plan_node(centroids, (0, ranks.max(1)))
}

fn plan_node(mut c: Vec<DVec3>, (first, count): (usize, usize)) -> Node {
    if count == 1 || c.len() < 2 {
        return Node::Leaf {
            rank: first,
            idle: count - 1,
        };
    }
    let below_ranks = count / 2;
    let axis = widest_axis(&c);
    let k = (c.len() * below_ranks / count).clamp(1, c.len() - 1);
    c.select_nth_unstable_by(k, |a, b| a[axis].total_cmp(&b[axis]));
    let plane = Plane {
        axis,
        at: c[k][axis],
    };
    let above = c.split_off(k);
    Node::Split {
        plane,
        below: Box::new(plan_node(c, (first, below_ranks))),
        above: Box::new(plan_node(above, (first + below_ranks, count - below_ranks))),
    }
}

/// Tets sent down `tree` into `bricks` (one list a rank): cut at each plane
/// they cross, or kept whole on their centroid's side, as `how` says.
pub fn route(
    tree: &Node,
    cells: &mut Cells,
    tets: Vec<[u32; 4]>,
    how: Split,
    bricks: &mut [Vec<[u32; 4]>],
) {
    match tree {
        Node::Leaf { rank, .. } => bricks[*rank].extend(tets),
        Node::Split {
            plane,
            below,
            above,
        } => {
            let (down, up) = match how {
                Split::Cut => Cut::new(cells, *plane).split(&tets),
                Split::Whole => tets
                    .into_iter()
                    .partition(|t| cells.centroid(t)[plane.axis] < plane.at),
            };
            route(below, cells, down, how, bricks);
            route(above, cells, up, how, bricks);
        }
    }
}

impl Node {
    /// The tree as numbers, preorder (a split: 0, axis, position; a leaf:
    /// 1, rank, idle ranks), to send to every rank.
    pub fn to_numbers(&self, out: &mut Vec<f64>) {
        match self {
            Node::Leaf { rank, idle } => out.extend([1.0, *rank as f64, *idle as f64]),
            Node::Split {
                plane,
                below,
                above,
            } => {
                out.extend([0.0, plane.axis as f64, plane.at]);
                below.to_numbers(out);
                above.to_numbers(out);
            }
        }
    }

    /// The tree [`Node::to_numbers`] wrote (from `at`, which it advances);
    /// `None` for numbers it did not write.
    pub fn from_numbers(v: &[f64], at: &mut usize) -> Option<Node> {
        let head = v.get(*at..*at + 3)?;
        *at += 3;
        Some(if head[0] == 1.0 {
            Node::Leaf {
                rank: head[1] as usize,
                idle: head[2] as usize,
            }
        } else {
            let plane = Plane {
                axis: (head[1] as usize).min(2),
                at: head[2],
            };
            let below = Box::new(Node::from_numbers(v, at)?);
            let above = Box::new(Node::from_numbers(v, at)?);
            Node::Split {
                plane,
                below,
                above,
            }
        })
    }
}

/// The centroid coordinates along `axis` a plane may move within and keep the
/// split balanced: those of the cells 10% of the node's cells either side of
/// the `k`-th (`by_centroid` has the `k`-th in place, smaller ones before).
fn window(centroids: &[DVec3], by_centroid: &[usize], k: usize, axis: usize) -> (f64, f64) {
    let n = by_centroid.len();
    let w = (n / 10).max(1);
    let along = |i: usize| centroids[by_centroid[i]][axis];
    let below = by_centroid[..k].iter().map(|&i| centroids[i][axis]);
    let mut lower: Vec<f64> = below.collect();
    let mut upper: Vec<f64> = by_centroid[k + 1..]
        .iter()
        .map(|&i| centroids[i][axis])
        .collect();
    let lo = if lower.len() > w {
        let at = lower.len() - w;
        *lower.select_nth_unstable_by(at, f64::total_cmp).1
    } else {
        along(k)
    };
    let hi = if upper.len() > w {
        *upper.select_nth_unstable_by(w - 1, f64::total_cmp).1
    } else {
        along(k)
    };
    (lo, hi)
}

/// Of the vertex coordinates within `(lo, hi)` (a sample of at most 64, and
/// `at` itself), the plane that cuts the fewest cells, the nearest to `at` on
/// a tie: a mesh aligned with the axis is split between its cells, where
/// nothing is cut, and every cut cell changes what a table-based path looks
/// up (its parts' segments), so fewer cuts keep the image nearer one process's.
fn fewest_cut(cells: &Cells, tets: &[[u32; 4]], axis: usize, at: f64, (lo, hi): (f64, f64)) -> f64 {
    let coordinate = |v: u32| cells.points[v as usize][axis];
    let stride = (tets.len() / 16).max(1);
    let mut candidates: Vec<f64> = tets
        .iter()
        .step_by(stride)
        .flatten()
        .map(|&v| coordinate(v))
        .filter(|&c| c > lo && c < hi)
        .take(64)
        .collect();
    candidates.push(at);
    candidates.sort_by(f64::total_cmp);
    candidates.dedup();
    let cut = |c: f64| {
        tets.iter()
            .filter(|t| {
                let (a, b) = t
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                        (a.min(coordinate(v)), b.max(coordinate(v)))
                    });
                a < c && c < b
            })
            .count()
    };
    candidates
        .into_iter()
        .map(|c| (cut(c), (c - at).abs(), c))
        .min_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)))
        .map_or(at, |x| x.2)
}

/// Where the eye is: a point (perspective) or, orthographic, the direction
/// from the scene towards it.
#[derive(Debug, Clone, Copy)]
pub enum Eye {
    At(DVec3),
    Towards(DVec3),
}

impl Eye {
    pub fn of(camera: &crate::camera::Camera) -> Eye {
        let eye = DVec3::from(camera.eye);
        match camera.projection {
            crate::camera::Projection::Ortho { .. } => {
                Eye::Towards(eye - DVec3::from(camera.target))
            }
            crate::camera::Projection::Perspective { .. } => Eye::At(eye),
        }
    }
}

impl Node {
    /// The ranks front to back for `camera`, as MPI's ranks (`i32`).
    pub fn ranks_front_to_back(&self, camera: &crate::camera::Camera) -> Vec<i32> {
        self.front_to_back(Eye::of(camera))
            .into_iter()
            .map(|r| r as i32)
            .collect()
    }

    /// The ranks' bricks front to back for `eye` (every rank once).
    pub fn front_to_back(&self, eye: Eye) -> Vec<usize> {
        let mut out = Vec::new();
        self.visit(eye, &mut out);
        out
    }

    fn visit(&self, eye: Eye, out: &mut Vec<usize>) {
        match self {
            Node::Leaf { rank, idle } => out.extend(*rank..=*rank + *idle),
            Node::Split {
                plane,
                below,
                above,
            } => {
                let eye_below = match eye {
                    Eye::At(p) => p[plane.axis] < plane.at,
                    Eye::Towards(w) => w[plane.axis] < 0.0,
                };
                let (near, far) = if eye_below {
                    (below, above)
                } else {
                    (above, below)
                };
                near.visit(eye, out);
                far.visit(eye, out);
            }
        }
    }

    /// The ranks under this node, idle ones included.
    pub fn ranks(&self) -> usize {
        match self {
            Node::Leaf { idle, .. } => 1 + idle,
            Node::Split { below, above, .. } => below.ranks() + above.ranks(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(n: usize) -> Cells {
        let m = crate::synth::build(&format!("cube:{n}")).unwrap();
        Cells {
            fields: vec![m.points.iter().map(|p| p.x + 2.0 * p.y - p.z).collect()],
            points: m.points,
            tets: m.tets,
        }
    }

    fn volume(c: &Cells, tets: &[[u32; 4]]) -> f64 {
        tets.iter()
            .map(|t| super::super::clip::volume(t.map(|v| c.points[v as usize])).abs())
            .sum()
    }

    /// K = 1 … 7 bricks of the unit cube: every rank has one, their volumes
    /// add up to the cube's, the cells are balanced to within the cut's
    /// pieces, and the field stays linear at every new point.
    #[test]
    fn bricks_cover_the_mesh_once_balanced() {
        for k in 1..=7 {
            let b = partition(cube(6), k, Split::Cut);
            assert_eq!(b.bricks.len(), k);
            assert_eq!(b.tree.ranks(), k);
            let vols: Vec<f64> = b.bricks.iter().map(|t| volume(&b.cells, t)).collect();
            let total: f64 = vols.iter().sum();
            assert!((total - 1.0).abs() < 1e-12, "K={k}: {total}");
            for v in &vols {
                let share = v * k as f64;
                assert!(share > 0.6 && share < 1.6, "K={k}: volume shares {vols:?}");
            }
            for (v, p) in b.cells.points.iter().enumerate() {
                let want = p.x + 2.0 * p.y - p.z;
                assert!((b.cells.fields[0][v] - want).abs() < 1e-12);
            }
        }
    }

    /// A mesh aligned with the axes is split between its cells: the planes
    /// move to grid planes within the balance window, and nothing is cut.
    #[test]
    fn planes_fall_between_cells_where_they_can() {
        for k in [2, 4] {
            let mesh = cube(6);
            let b = partition(mesh.clone(), k, Split::Cut);
            assert_eq!(
                b.cells.points.len(),
                mesh.points.len(),
                "K={k}: a cell was cut"
            );
            assert_eq!(
                b.bricks.iter().map(Vec::len).sum::<usize>(),
                mesh.tets.len()
            );
        }
    }

    /// A tree planned from centroids alone and sent as numbers routes the
    /// cells as the partition does: every cell's volume once, K bricks.
    #[test]
    fn a_planned_tree_routes_every_cell_once() {
        let mesh = cube(6);
        let centroids: Vec<DVec3> = mesh.tets.iter().map(|t| mesh.centroid(t)).collect();
        for k in [1, 3, 7] {
            let tree = plan(centroids.clone(), k);
            let mut numbers = Vec::new();
            tree.to_numbers(&mut numbers);
            let back = Node::from_numbers(&numbers, &mut 0).unwrap();
            assert_eq!(back, tree);
            assert_eq!(tree.ranks(), k);
            for how in [Split::Cut, Split::Whole] {
                let mut cells = mesh.clone();
                let tets = std::mem::take(&mut cells.tets);
                let mut bricks = vec![Vec::new(); k];
                route(&tree, &mut cells, tets, how, &mut bricks);
                let total: f64 = bricks.iter().map(|t| volume(&cells, t)).sum();
                assert!((total - 1.0).abs() < 1e-12, "K={k} {how:?}: {total}");
                assert!(bricks.iter().all(|b| !b.is_empty()), "K={k} {how:?}");
            }
        }
        assert_eq!(Node::from_numbers(&[0.0, 1.0], &mut 0), None, "cut short");
    }

    /// Whole cells: every cell in exactly one brick, as it was, balanced.
    #[test]
    fn whole_cells_go_to_one_brick_each() {
        let mesh = cube(6);
        let mut want = mesh.tets.clone();
        for k in [2, 3, 7] {
            let b = partition(mesh.clone(), k, Split::Whole);
            assert_eq!(b.cells.points.len(), mesh.points.len(), "no point made");
            let mut got: Vec<[u32; 4]> = b.bricks.concat();
            got.sort_unstable();
            want.sort_unstable();
            assert_eq!(got, want, "K={k}");
            let n = mesh.tets.len() as f64 / k as f64;
            for t in &b.bricks {
                assert!(
                    (t.len() as f64 - n).abs() <= n * 0.2 + 1.0,
                    "K={k}: {}",
                    t.len()
                );
            }
        }
    }

    /// The bricks' order for an eye puts a brick before every brick it could
    /// hide: along any ray from the eye, the bricks' boxes are met in order.
    #[test]
    fn the_order_is_front_to_back_along_rays() {
        let b = partition(cube(5), 7, Split::Cut);
        // Each brick's box: its cells' bounds.
        let boxes: Vec<(DVec3, DVec3)> = b
            .bricks
            .iter()
            .map(|t| {
                t.iter()
                    .flatten()
                    .map(|&v| b.cells.points[v as usize])
                    .fold(
                        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                        |(lo, hi), p| (lo.min(p), hi.max(p)),
                    )
            })
            .collect();
        // Strictly inside (a point on two bricks' common side is in neither).
        let inside = |p: DVec3, (lo, hi): (DVec3, DVec3)| {
            p.cmpgt(lo + 1e-9).all() && p.cmplt(hi - 1e-9).all()
        };
        for eye in [
            DVec3::new(2.0, 0.3, 0.7),
            DVec3::new(-1.0, 1.5, -0.5),
            DVec3::new(0.41, 0.52, 0.37), // inside a brick
        ] {
            let order = b.tree.front_to_back(Eye::At(eye));
            let mut seen = order.clone();
            seen.sort();
            assert_eq!(seen, (0..7).collect::<Vec<_>>());
            let pos = |r: usize| order.iter().position(|&x| x == r).unwrap();
            for target in [DVec3::new(0.1, 0.9, 0.5), DVec3::new(0.7, 0.2, 0.95)] {
                let mut last = 0;
                for s in 0..=400 {
                    let p = eye + (target - eye) * (s as f64 / 400.0) * 3.0;
                    for (r, bx) in boxes.iter().enumerate() {
                        if inside(p, *bx) && !b.bricks[r].is_empty() {
                            assert!(pos(r) >= last, "{eye}: brick {r} met after a farther one");
                            last = last.max(pos(r));
                        }
                    }
                }
            }
        }
    }

    /// One cell and three ranks: a node of one cell is not split, and the
    /// ranks without cells are idle, not an error.
    #[test]
    fn fewer_cells_than_ranks_leave_idle_ranks() {
        let one = Cells {
            points: vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z],
            tets: vec![[0, 1, 2, 3]],
            fields: vec![vec![0.0, 1.0, 2.0, 3.0]],
        };
        let b = partition(one, 3, Split::Cut);
        assert_eq!(b.bricks.len(), 3);
        assert_eq!(b.tree.ranks(), 3);
        let mut order = b.tree.front_to_back(Eye::Towards(DVec3::Z));
        order.sort();
        assert_eq!(order, vec![0, 1, 2], "every rank, idle ones too");
        let total: f64 = b.bricks.iter().map(|t| volume(&b.cells, t)).sum();
        assert!((total - 1.0 / 6.0).abs() < 1e-15);
        assert!(b.bricks.iter().any(|t| t.is_empty()), "an idle rank");
    }
}
