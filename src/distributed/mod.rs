//! Sort-last rendering past one machine (issue 33; docs/distributed.md): the
//! mesh split into spatial bricks, one a rank, each rendered on its rank's
//! device with any path and model, and the images composited with MPI's own
//! collectives.
//!
//! - `clip.rs`: a mesh cut exactly at a plane (the bricks are disjoint).
//! - `bricks.rs`: the k-d tree of bricks balanced by cell count, and their
//!   front-to-back order for an eye.
//! - `composite.rs`: two bricks' images as one, by the model's rule.
//! - `ranks.rs` (`--features mpi`): the run under `mpirun`: the bricks sent
//!   out, rendered, reduced, reported by rank 0; a failure on any rank ends
//!   every rank.
//! - `pieces.rs` (`--features mpi`): a `.pvtu` read a share of its pieces a
//!   rank, the cells moved to their bricks by MPI's all-to-all, so that no
//!   rank holds the whole mesh.
//! - `bench.rs` (`--features mpi`): `bench` under `mpirun`, a row per
//!   configuration with every rank's frame and the composite.
//! - `wire.rs` (`--features mpi`): what ranks send each other: a step's
//!   agreement on failure, bytes broadcast, a brick's cells.
//!
//! The first three need no MPI and are tested in the default build.

#[cfg(feature = "mpi")]
pub mod bench;
pub mod bricks;
pub mod clip;
pub mod composite;
#[cfg(feature = "mpi")]
pub mod pieces;
#[cfg(feature = "mpi")]
pub mod ranks;
#[cfg(feature = "mpi")]
mod wire;

use crate::image::Image;
use crate::render::{RankFigures, RenderOutput, Report};
use crate::scene::Scene;

/// What the ranks measured, for rank 0's report.
#[derive(Debug, Clone, PartialEq)]
pub struct Composited {
    /// The MPI collectives that composited.
    pub strategy: &'static str,
    pub figures: RankFigures,
    /// The cells the bricks drew (cut cells counted once a part).
    pub tets: usize,
}

impl Composited {
    /// Rank 0's output: the composited image, and its own brick's report
    /// (`own`; none where its brick was empty) made the whole run's: the
    /// cells of every brick, tets/s over the slowest rank's frame and the
    /// composite, and the ranks' figures.
    pub fn output(self, scene: &Scene, image: Image, own: Option<RenderOutput>) -> RenderOutput {
        let mut report = own.map(|o| o.report).unwrap_or_else(|| Report {
            path: scene.path.name.into(),
            model: scene.model.name().into(),
            mesh: scene.source.describe(),
            size: [scene.width, scene.height],
            host: crate::host::Host::this().clone(),
            peak_rss_bytes: crate::mem::peak_rss_bytes(),
            ..Report::default()
        });
        let f = &self.figures;
        let slowest = f.rank_draw_ms.iter().copied().fold(0.0, f64::max);
        let frame_s = ((slowest + f.composite_ms) / 1e3).max(1e-12);
        report.tets = self.tets;
        report.tets_per_s = self.tets as f64 / frame_s;
        report.notes.push(format!(
            "{} ranks, one brick each (a k-d tree balanced by cell count): {} cells drawn; the slowest rank's frame {slowest:.1} ms, the composite {:.1} ms ({} bytes sent), {} by the {} rule{}",
            f.ranks,
            self.tets,
            f.composite_ms,
            f.composite_bytes,
            self.strategy,
            scene.model.name(),
            if composite::ordered(composite::rule(scene.model)) {
                ", the ranks front to back"
            } else {
                ""
            }
        ));
        report.ranked = Some(self.figures);
        RenderOutput { image, report }
    }
}
