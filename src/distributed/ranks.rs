//! One image from K processes under `mpirun` (`--features mpi`): rank 0 reads
//! and prepares the scene as one process would, splits the mesh into K bricks
//! (`bricks.rs`) and sends each rank its own; every rank renders its brick on
//! its own device with the scene's path, model, camera, TF and knobs; MPI's
//! reduce composites the images (`composite.rs`: a user-defined operation on
//! whole pixels, non-commutative for `over` and the nearest hit, whose ranks
//! are put front to back by splitting the world communicator with that key),
//! and rank 0 reports.
//!
//! Faults end every rank: each step ends in [`agree`], where every rank learns
//! whether any failed; then all return the lowest failing rank's error (rank 0
//! prints it) and exit with its status, 2 or 1 as one process would. A rank
//! that dies outright is ended by `mpirun`, which stops the others.

use super::bricks::{partition, Node, Split};
use super::clip::Cells;
use super::composite;
use super::wire::{agree, broadcast_bytes, broadcast_tree, Brick};
use crate::camera::{Camera, Projection};
use crate::error::{Error, Result};

use crate::optics::Composite;
use crate::render::{self, RenderOutput, Whole};
use crate::scene::Scene;
use mpi::collective::{SystemOperation, UnsafeUserOperation};
use mpi::datatype::{MutView, UserDatatype, View};
use mpi::topology::{Color, SimpleCommunicator};
use mpi::traits::*;
use std::os::raw::{c_int, c_void};
use std::time::Instant;

/// Whether this process was started by an MPI launcher (Open MPI's `mpirun`,
/// or a PMI/PMIx one), read before MPI is initialized.
pub fn launched() -> bool {
    ["OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"]
        .iter()
        .any(|v| std::env::var_os(v).is_some())
}

/// This process's rank as its launcher set it (0 when not launched, or unknown):
/// before MPI is up, only rank 0 prints an argument error.
pub fn launcher_rank() -> u32 {
    ["OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK"]
        .iter()
        .find_map(|v| std::env::var(v).ok()?.parse().ok())
        .unwrap_or(0)
}

/// What a rank's run came to: rank 0 has the result (a render's scene and
/// image, a benchmark's report).
pub struct Ranked<T> {
    pub root: bool,
    pub result: Result<Option<T>>,
}

/// Runs `report` on rank 0 only, and lets no rank exit before it has run:
/// `mpirun` ends the whole job as soon as one rank exits with a failure, so a
/// rank that left first could cut rank 0's message off. For a failure every
/// rank meets before MPI is up (an argument error); where MPI has already run
/// and finished, rank 0 reports alone.
pub fn report_once(report: impl FnOnce()) {
    match mpi::initialize() {
        Some(universe) => {
            let world = universe.world();
            if world.rank() == 0 {
                report();
            }
            world.barrier();
        }
        None if launcher_rank() == 0 => report(),
        None => {}
    }
}

/// Renders `scene` (as each rank parsed it: a rank whose arguments or files
/// failed fails every rank) across every rank of the world. A failure is
/// `report`ed by rank 0 before any rank returns (see [`report_once`]).
pub fn render(scene: Result<Scene>, report: impl FnOnce(&Error)) -> Ranked<(Scene, RenderOutput)> {
    across(
        scene,
        |world, scene| {
            let out = run(world, &scene).map_err(|e| scene.attribute(e))?;
            Ok(out.map(|o| (scene, o)))
        },
        report,
    )
}

/// Runs `body` on every rank of the world with `input` as each rank made it
/// (a rank whose input failed fails every rank): rank 0's result, the others'
/// `None`; a failure on any rank is every rank's, `report`ed by rank 0 before
/// any rank returns.
pub fn across<I, T>(
    input: Result<I>,
    body: impl FnOnce(&SimpleCommunicator, I) -> Result<Option<T>>,
    report: impl FnOnce(&Error),
) -> Ranked<T> {
    let Some(universe) = mpi::initialize() else {
        return Ranked {
            root: true,
            result: Err(Error::Device(
                "MPI could not be initialized (initialized twice?)".into(),
            )),
        };
    };
    let world = universe.world();
    let root = world.rank() == 0;
    if !root {
        crate::progress::hide(true);
    }
    let result = agree(&world, input).and_then(|i| body(&world, i));
    // Every rank takes part whether or not it failed, so none waits alone.
    let (failed, mut any) = (result.is_err() as c_int, 0);
    world.all_reduce_into(&failed, &mut any, SystemOperation::max());
    if any != 0 {
        if let (true, Err(e)) = (root, &result) {
            report(e);
        }
        world.barrier();
    }
    Ranked { root, result }
}

/// The scene's globals, from rank 0 to every rank: the camera, the scalar's
/// range over the whole mesh and the field's name.
fn broadcast_whole(world: &SimpleCommunicator, whole: Option<(Whole, String)>) -> (Whole, String) {
    let mut v = [0.0f64; 20];
    let mut name = Vec::new();
    if let Some((w, n)) = &whole {
        let c = &w.camera;
        v[0..3].copy_from_slice(&c.eye);
        v[3..6].copy_from_slice(&c.target);
        v[6..9].copy_from_slice(&c.up);
        (v[9], v[10]) = match c.projection {
            Projection::Ortho { height } => (0.0, height),
            Projection::Perspective { fov_deg } => (1.0, fov_deg),
        };
        v[11..13].copy_from_slice(&w.scalar_range);
        v[13] = w.max_edge;
        v[14..20].copy_from_slice(&w.bounds);
        name = n.clone().into_bytes();
    }
    world.process_at_rank(0).broadcast_into(&mut v[..]);
    let name = String::from_utf8_lossy(&broadcast_bytes(world, 0, name)).into_owned();
    let camera = Camera {
        eye: [v[0], v[1], v[2]],
        target: [v[3], v[4], v[5]],
        up: [v[6], v[7], v[8]],
        projection: if v[9] == 0.0 {
            Projection::Ortho { height: v[10] }
        } else {
            Projection::Perspective { fov_deg: v[10] }
        },
    };
    let whole = Whole {
        scalar_range: [v[11], v[12]],
        max_edge: v[13],
        camera,
        bounds: [v[14], v[15], v[16], v[17], v[18], v[19]],
    };
    (whole, name)
}

/// Rank 0's part: the scene prepared whole and split (the bricks are sent
/// once every rank knows it succeeded), and the globals.
fn split(k: usize, scene: &Scene) -> Result<(super::bricks::Bricks, Whole, String)> {
    let (mut prep, whole) = render::prepare_whole(scene)?;
    // The scalar's values, as prepared (taken: the bricks carry them on).
    let values = prep.scalar.take();
    let mesh = &*prep.mesh;
    let name = match values {
        Some(_) => mesh
            .scalar_or_default(scene.scalar.as_deref())?
            .name
            .clone(),
        None => String::new(),
    };
    let cells = Cells {
        points: mesh.points.clone(),
        tets: mesh.drawable_tets(),
        fields: values.into_iter().collect(),
    };
    let bricks = {
        let _step = crate::progress::step(&format!(
            "splitting {} cells into {k} bricks",
            cells.tets.len()
        ));
        partition(cells, k, Split::for_model(scene.model))
    };
    Ok((bricks, whole, name))
}

/// The rule's MPI operation over whole pixels (`inoutvec = invec ∘ inoutvec`,
/// `invec` from the lower rank: the front brick where order matters).
macro_rules! pixel_op {
    ($name:ident, $rule:expr) => {
        unsafe extern "C" fn $name(
            invec: *mut c_void,
            inoutvec: *mut c_void,
            len: *mut c_int,
            _: *mut mpi::ffi::MPI_Datatype,
        ) {
            let n = 4 * (*len).max(0) as usize;
            let front = std::slice::from_raw_parts(invec as *const f32, n);
            let back = std::slice::from_raw_parts_mut(inoutvec as *mut f32, n);
            composite::combine_into($rule, front, back);
        }
    };
}
pixel_op!(sum, Composite::Sum);
pixel_op!(sum_color_max_alpha, Composite::SumColorMaxAlpha);
pixel_op!(max, Composite::Max);
pixel_op!(product, Composite::Product);
pixel_op!(over, Composite::Over);
pixel_op!(nearest, Composite::Nearest);

fn operation(rule: Composite) -> UnsafeUserOperation {
    let f = match rule {
        Composite::Sum => sum,
        Composite::SumColorMaxAlpha => sum_color_max_alpha,
        Composite::Max => max,
        Composite::Product => product,
        Composite::Over => over,
        Composite::Nearest => nearest,
    };
    // SAFETY: each function reads and writes `len` whole pixels of f32, the
    // datatype every reduce here uses, and cannot panic.
    unsafe { UnsafeUserOperation::new(!composite::ordered(rule), f) }
}

/// How the images are composited: MPI's reduce onto rank 0, or its
/// reduce-scatter (each rank composites a block of the pixels) and a gather
/// of the blocks (`CELLPROJ_COMPOSITE`, a study setting: docs/distributed.md
/// measures both; the default is the faster there).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    Reduce,
    ReduceScatter,
}

/// The study setting naming the strategy.
pub const STRATEGY_VAR: &str = "CELLPROJ_COMPOSITE";

impl Strategy {
    pub fn from_env() -> Result<Strategy> {
        match std::env::var(STRATEGY_VAR).as_deref() {
            Err(_) | Ok("reduce") => Ok(Strategy::Reduce),
            Ok("reduce-scatter") => Ok(Strategy::ReduceScatter),
            Ok(other) => Err(Error::usage(format!(
                "{STRATEGY_VAR}={other:?}: expected reduce or reduce-scatter"
            ))),
        }
    }

    /// The bytes the collectives move between ranks at the least (what
    /// `composite_bytes` reports): a reduce, every image but the root's
    /// once; a reduce-scatter, each rank's image but its own block, then
    /// every block but the root's to it.
    pub fn bytes(self, ranks: usize, pixels: usize) -> u64 {
        let (k, image) = (ranks as u64, 16 * pixels as u64);
        let block = 16 * pixels.div_ceil(ranks) as u64;
        match self {
            Strategy::Reduce => (k - 1) * image,
            Strategy::ReduceScatter => (k - 1) * block * k + (k - 1) * block,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Strategy::Reduce => "MPI_Reduce",
            Strategy::ReduceScatter => "MPI_Reduce_scatter_block and MPI_Gather",
        }
    }
}

/// Every rank's brick image (`None`: an empty brick, the rule's empty
/// pixels) of `pixels` pixels composited onto world rank 0, timed alone: it
/// starts after a barrier, when every rank has drawn. Rank 0's pixels (empty
/// elsewhere) and the composite's ms.
pub(super) fn composite_timed(
    world: &SimpleCommunicator,
    how: (Composite, Strategy),
    order: &[i32],
    (image, pixels): (Option<&crate::image::Image>, usize),
) -> (Vec<f32>, f64) {
    let values: Vec<f32> = match image {
        Some(i) => i.data.iter().flatten().copied().collect(),
        None => composite::empty(how.0).repeat(pixels),
    };
    world.barrier();
    let t = Instant::now();
    let out = composite_all(world, how, order, &values);
    (out, t.elapsed().as_secs_f64() * 1e3)
}

/// Every rank's image composited onto world rank 0 (its pixels there; empty
/// elsewhere), ranks taken in `order` where the rule needs one.
fn composite_all(
    world: &SimpleCommunicator,
    (rule, strategy): (Composite, Strategy),
    order: &[i32],
    image: &[f32],
) -> Vec<f32> {
    let key = if composite::ordered(rule) {
        order.iter().position(|&r| r == world.rank()).unwrap_or(0) as c_int
    } else {
        world.rank()
    };
    let comm = world
        .split_by_color_with_key(Color::with_value(0), key)
        .expect("every rank takes color 0");
    // World rank 0's place in the ordered communicator.
    let mut root: c_int = if world.rank() == 0 { comm.rank() } else { 0 };
    world.process_at_rank(0).broadcast_into(&mut root);
    let pixel = UserDatatype::contiguous(4, &f32::equivalent_datatype());
    let op = operation(rule);
    let target = comm.process_at_rank(root);
    match strategy {
        Strategy::Reduce => {
            let count = (image.len() / 4) as mpi::Count;
            // SAFETY: the pixel datatype covers exactly four f32 of each buffer.
            let send = unsafe { View::with_count_and_datatype(image, count, &pixel) };
            if comm.rank() == root {
                let mut out = vec![0.0f32; image.len()];
                let mut recv =
                    unsafe { MutView::with_count_and_datatype(&mut out[..], count, &pixel) };
                target.reduce_into_root(&send, &mut recv, &op);
                out
            } else {
                target.reduce_into(&send, &op);
                Vec::new()
            }
        }
        Strategy::ReduceScatter => {
            // Blocks of whole pixels, one a rank; the last padded with the
            // empty brick's pixels (which change nothing).
            let k = comm.size() as usize;
            let pixels = image.len() / 4;
            let block = pixels.div_ceil(k);
            let mut padded = image.to_vec();
            padded.extend(composite::empty(rule).repeat(block * k - pixels));
            let mut mine = vec![0.0f32; block * 4];
            let (b, all) = (block as mpi::Count, (block * k) as mpi::Count);
            unsafe {
                let send = View::with_count_and_datatype(&padded[..], all, &pixel);
                let mut recv = MutView::with_count_and_datatype(&mut mine[..], b, &pixel);
                comm.reduce_scatter_block_into(&send, &mut recv, &op);
            }
            let send = unsafe { View::with_count_and_datatype(&mine[..], b, &pixel) };
            if comm.rank() == root {
                let mut out = vec![0.0f32; block * k * 4];
                let mut recv =
                    unsafe { MutView::with_count_and_datatype(&mut out[..], all, &pixel) };
                target.gather_into_root(&send, &mut recv);
                out.truncate(image.len());
                out
            } else {
                target.gather_into(&send);
                Vec::new()
            }
        }
    }
}

fn run(world: &SimpleCommunicator, scene: &Scene) -> Result<Option<RenderOutput>> {
    let strategy = agree(world, Strategy::from_env())?;
    let share = share(world, scene)?;
    draw_and_composite(world, scene, share, strategy)
}

/// A rank's share of a scene: its brick; and, alike on every rank, the
/// whole's globals, the scalar field's name and the tree of bricks (their
/// order for any eye); the ms it took to read, split and send.
pub(super) struct Share {
    pub brick: Brick,
    pub whole: Whole,
    pub name: String,
    pub tree: Node,
    pub load_ms: f64,
}

/// Every rank's share of `scene`: its pieces read by every rank (`.pvtu`),
/// or the mesh read, prepared and split by rank 0, which sends each rank its
/// brick while the others wait for theirs.
pub(super) fn share(world: &SimpleCommunicator, scene: &Scene) -> Result<Share> {
    let t0 = Instant::now();
    let load_ms = || t0.elapsed().as_secs_f64() * 1e3;
    if let Some(path) = partitioned(scene) {
        let (brick, whole, name, tree) = super::pieces::gather(world, scene, &path)?;
        let load_ms = load_ms();
        return Ok(Share {
            brick,
            whole,
            name,
            tree,
            load_ms,
        });
    }
    let k = world.size() as usize;
    let mine = if world.rank() == 0 {
        agree(world, split(k, scene).map(Some))?
    } else {
        agree(world, Ok(None))?
    };
    let (brick, whole, tree) = match mine {
        Some((bricks, w, n)) => {
            for r in 1..k {
                Brick::of(&bricks.cells, &bricks.bricks[r]).send(world, r as c_int);
            }
            let own = Brick::of(&bricks.cells, &bricks.bricks[0]);
            (own, Some((w, n)), Some(bricks.tree))
        }
        None => (Brick::receive(world), None, None),
    };
    let (whole, name) = broadcast_whole(world, whole);
    let tree = broadcast_tree(world, tree.as_ref())?;
    Ok(Share {
        brick,
        whole,
        name,
        tree,
        load_ms: load_ms(),
    })
}

/// A `.pvtu` mesh file: its ranks read its pieces (`pieces.rs`).
fn partitioned(scene: &Scene) -> Option<std::path::PathBuf> {
    match &scene.source {
        crate::scene::MeshSource::File { path, format, .. } => {
            let pvtu = match format {
                Some(f) => *f == crate::mesh::Format::Pvtu,
                None => {
                    crate::mesh::Format::from_path(path).ok() == Some(crate::mesh::Format::Pvtu)
                }
            };
            pvtu.then(|| path.clone())
        }
        _ => None,
    }
}

/// Every rank draws its brick (an empty brick draws nothing); the images are
/// composited onto rank 0, which reports.
fn draw_and_composite(
    world: &SimpleCommunicator,
    scene: &Scene,
    share: Share,
    strategy: Strategy,
) -> Result<Option<RenderOutput>> {
    let Share {
        brick,
        whole,
        name,
        tree,
        load_ms,
    } = share;
    let order = tree.ranks_front_to_back(&whole.camera);
    let k = world.size() as usize;
    let source = format!(
        "{} (brick {} of {k})",
        scene.source.describe(),
        world.rank()
    );
    let drawn = agree(
        world,
        brick.mesh(&source, &name).and_then(|m| match m {
            None => Ok(None),
            Some(mesh) => {
                let prep = render::prepare_part(scene, mesh, &whole, load_ms)?;
                let session = render::Session::new(scene.knobs.device.clone());
                render::render_with(&session, scene, &prep).map(Some)
            }
        }),
    )?;
    let rule = composite::rule(scene.model);
    let (w, h) = (scene.width, scene.height);
    // The frame as its report counts it (the draw and its passes: tets/s).
    let draw_ms = drawn.as_ref().map_or(0.0, |o| {
        1e3 * o.report.tets as f64 / o.report.tets_per_s.max(1e-300)
    });
    let tets = drawn.as_ref().map_or(0, |o| o.report.tets) as u64;
    let image = drawn.as_ref().map(|o| &o.image);
    let (composited, composite_ms) =
        composite_timed(world, (rule, strategy), &order, (image, w * h));
    let root = world.process_at_rank(0);
    let mut all_tets = 0u64;
    if world.rank() == 0 {
        let mut draws = vec![0.0f64; k];
        root.gather_into_root(&draw_ms, &mut draws[..]);
        root.reduce_into_root(&tets, &mut all_tets, SystemOperation::sum());
        let stats = super::Composited {
            strategy: strategy.name(),
            figures: crate::render::RankFigures {
                ranks: k,
                rank_draw_ms: draws,
                composite_ms,
                composite_bytes: strategy.bytes(k, w * h),
            },
            tets: all_tets as usize,
        };
        let image = crate::image::Image {
            width: w,
            height: h,
            data: composited
                .chunks_exact(4)
                .map(|p| [p[0], p[1], p[2], p[3]])
                .collect(),
        };
        Ok(Some(stats.output(scene, image, drawn)))
    } else {
        root.gather_into(&draw_ms);
        root.reduce_into(&tets, SystemOperation::sum());
        Ok(None)
    }
}
