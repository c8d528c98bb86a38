//! A partitioned mesh under MPI (`--features mpi`): a `.pvtu` whose `.vtu`
//! pieces the ranks read a share each (piece i on rank i mod K), so that no
//! rank ever holds the whole mesh. The globals come from reductions (bounds,
//! the scalar's range, the longest edge); the tree's planes from a sample of
//! every rank's centroids, planned on rank 0 and sent to all; each rank cuts
//! its cells down the tree, and MPI's all-to-all moves every part to the rank
//! of its brick, which merges what it receives into one mesh (repeated points
//! made one: the cut points of a cell that two pieces share come out the same
//! on both ranks, `clip.rs`).

use super::bricks::{plan, route, Node, Split};
use super::clip::Cells;
use super::wire::{agree, broadcast_bytes, broadcast_tree, Brick};
use crate::error::{Error, Result};
use crate::mesh::pvtu;
use crate::render::Whole;
use crate::scene::Scene;
use glam::DVec3;
use mpi::collective::SystemOperation;
use mpi::datatype::{Partition, PartitionMut};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use mpi::Count;
use std::path::Path;

/// Centroids rank 0 plans the tree from, at most (a sample of every rank's).
const SAMPLE: usize = 1 << 16;

/// Every rank's brick, the globals and the tree of bricks, from the pieces
/// of `path`.
pub(super) fn gather(
    world: &SimpleCommunicator,
    scene: &Scene,
    path: &Path,
) -> Result<(Brick, Whole, String, Node)> {
    let (k, rank) = (world.size() as usize, world.rank() as usize);
    let list = agree(world, pvtu::pieces(path))?;
    // This rank's pieces, merged (none where there are fewer pieces than ranks).
    let mine = agree(world, read_share(&list, k, rank))?;
    let name = agree(world, field_name(scene, mine.as_ref()))?;
    let name = String::from_utf8_lossy(&broadcast_bytes(world, 0, name.into_bytes())).into_owned();
    let cells = agree(world, cells_of(mine, scene, &name))?;
    let whole = agree(world, globals(world, scene, &cells))?;
    let tree = tree(world, &cells, k)?;
    let brick = exchange(world, cells, &tree, Split::for_model(scene.model), k);
    Ok((brick, whole, name, tree))
}

fn read_share(
    list: &[std::path::PathBuf],
    k: usize,
    rank: usize,
) -> Result<Option<crate::mesh::TetMesh>> {
    let parts = list
        .iter()
        .skip(rank)
        .step_by(k)
        .map(|p| crate::mesh::vtu::read(p))
        .collect::<Result<Vec<_>>>()?;
    if parts.is_empty() {
        return Ok(None);
    }
    let name = format!("{} (pieces {rank} mod {k})", list[rank].display());
    pvtu::merge(&name, parts).map(Some)
}

/// The scalar's name as rank 0 chooses it (its first piece has every field).
fn field_name(scene: &Scene, mesh: Option<&crate::mesh::TetMesh>) -> Result<String> {
    match (mesh, scene.model.uses_scalar()) {
        (Some(m), true) => Ok(m.scalar_or_default(scene.scalar.as_deref())?.name.clone()),
        _ => Ok(String::new()),
    }
}

/// A rank's drawable cells with the chosen field.
fn cells_of(mesh: Option<crate::mesh::TetMesh>, scene: &Scene, name: &str) -> Result<Cells> {
    let Some(m) = mesh else {
        return Ok(Cells::default());
    };
    let fields = if scene.model.uses_scalar() {
        let f =
            m.scalars.iter().find(|f| f.name == name).ok_or_else(|| {
                m.error(format!("no point field '{name}' (rank 0's pieces have it)"))
            })?;
        vec![f.values.clone()]
    } else {
        Vec::new()
    };
    Ok(Cells {
        tets: m.drawable_tets(),
        points: m.points,
        fields,
    })
}

/// The whole mesh's bounds, scalar range and longest edge by reductions, and
/// the camera for them.
fn globals(world: &SimpleCommunicator, scene: &Scene, cells: &Cells) -> Result<Whole> {
    let used = cells.tets.iter().flatten().map(|&v| v as usize);
    let (mut lo, mut hi) = ([f64::INFINITY; 4], [f64::NEG_INFINITY; 4]);
    for v in used {
        let p = cells.points[v];
        let s = cells.fields.first().map_or(0.0, |f| f[v]);
        for (i, x) in [p.x, p.y, p.z, s].into_iter().enumerate() {
            lo[i] = lo[i].min(x);
            hi[i] = hi[i].max(x);
        }
    }
    let edge = cells
        .tets
        .iter()
        .flat_map(|t| {
            let p = t.map(|v| cells.points[v as usize]);
            [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)].map(|(a, b)| p[a].distance(p[b]))
        })
        .fold(0.0f64, f64::max);
    let (mut glo, mut ghi, mut gedge) = ([0.0; 4], [0.0; 4], 0.0f64);
    world.all_reduce_into(&lo[..], &mut glo[..], SystemOperation::min());
    world.all_reduce_into(&hi[..], &mut ghi[..], SystemOperation::max());
    world.all_reduce_into(&edge, &mut gedge, SystemOperation::max());
    if !(glo[0] <= ghi[0]) {
        return Err(Error::usage(format!(
            "{}: no piece has a cell to draw",
            scene.source.describe()
        )));
    }
    let bounds = [glo[0], glo[1], glo[2], ghi[0], ghi[1], ghi[2]];
    let scalar_range = match scene.model.uses_scalar() {
        true => [glo[3], ghi[3]],
        false => [0.0, 1.0],
    };
    Ok(Whole {
        scalar_range,
        max_edge: gedge,
        camera: scene.camera.resolve_bounds(bounds),
        bounds,
    })
}

/// Rank 0 plans the tree from every rank's sample of centroids; every rank
/// gets it.
fn tree(world: &SimpleCommunicator, cells: &Cells, k: usize) -> Result<Node> {
    let n = cells.tets.len() as u64;
    let mut total = 0u64;
    world.all_reduce_into(&n, &mut total, SystemOperation::sum());
    let stride = (total as usize).div_ceil(SAMPLE).max(1);
    let mut sample: Vec<f64> = cells
        .tets
        .iter()
        .step_by(stride)
        .flat_map(|t| cells.centroid(t).to_array())
        .collect();
    let count = sample.len() as Count;
    sample.push(0.0); // never an empty buffer (Open MPI refuses its pointer)
    let root = world.process_at_rank(0);
    let mut planned = None;
    if world.rank() == 0 {
        let mut counts = vec![0 as Count; k];
        root.gather_into_root(&count, &mut counts[..]);
        let displs = displacements(&counts);
        let mut all = vec![0.0f64; counts.iter().sum::<Count>() as usize + 1];
        {
            let mut recv = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
            root.gather_varcount_into_root(&sample[..count as usize], &mut recv);
        }
        all.pop();
        let centroids = all
            .chunks_exact(3)
            .map(|c| DVec3::new(c[0], c[1], c[2]))
            .collect();
        planned = Some(plan(centroids, k));
    } else {
        root.gather_into(&count);
        root.gather_varcount_into(&sample[..count as usize]);
    }
    broadcast_tree(world, planned.as_ref())
}

/// Every rank's cells cut down the tree, each part sent to its brick's rank;
/// what this rank receives, merged.
fn exchange(
    world: &SimpleCommunicator,
    mut cells: Cells,
    tree: &Node,
    how: Split,
    k: usize,
) -> Brick {
    let tets = std::mem::take(&mut cells.tets);
    let mut per = vec![Vec::new(); k];
    route(tree, &mut cells, tets, how, &mut per);
    let out: Vec<Brick> = per.iter().map(|t| Brick::of(&cells, t)).collect();
    drop(cells);
    let points = all_to_all(world, out.iter().map(|b| &b.points[..]).collect());
    let tets = all_to_all(world, out.iter().map(|b| &b.tets[..]).collect());
    let field = all_to_all(world, out.iter().map(|b| &b.field[..]).collect());
    let parts = points
        .into_iter()
        .zip(tets)
        .zip(field)
        .map(|((points, tets), field)| Brick {
            points,
            tets,
            field,
        })
        .collect();
    Brick::merged(parts)
}

/// Where each of `counts`' runs starts in one buffer of them all.
fn displacements(counts: &[Count]) -> Vec<Count> {
    counts
        .iter()
        .scan(0, |at, &n| Some(std::mem::replace(at, *at + n)))
        .collect()
}

/// MPI's all-to-all of one array a destination: what every rank sent this one.
fn all_to_all<T: Equivalence + Copy + Default>(
    world: &SimpleCommunicator,
    send: Vec<&[T]>,
) -> Vec<Vec<T>> {
    let counts: Vec<Count> = send.iter().map(|s| s.len() as Count).collect();
    let mut theirs = vec![0 as Count; send.len()];
    world.all_to_all_into(&counts[..], &mut theirs[..]);
    let mut flat: Vec<T> = send.concat();
    flat.push(T::default()); // never an empty buffer
    let mut recv = vec![T::default(); theirs.iter().sum::<Count>() as usize + 1];
    {
        let (sd, rd) = (displacements(&counts), displacements(&theirs));
        let s = Partition::new(&flat[..], &counts[..], &sd[..]);
        let mut r = PartitionMut::new(&mut recv[..], &theirs[..], &rd[..]);
        world.all_to_all_varcount_into(&s, &mut r);
    }
    let mut at = 0;
    theirs
        .iter()
        .map(|&n| {
            let part = recv[at..at + n as usize].to_vec();
            at += n as usize;
            part
        })
        .collect()
}
