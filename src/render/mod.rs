//! Rendering a resolved scene on one of the registered paths, and the report
//! every path prints (GUIDE.md §7: `render --json`).
//!
//! A path is a [`RenderPath`] (`path.rs`, the contract): built once from the
//! view-independent data of a scene, then drawn for any camera. The registry
//! (`registry.rs`, above the paths) builds a scene's; adding a path is its kind in
//! `crate::paths`, a new file here and one line in [`PATHS`] (docs/architecture.md
//! has the recipe). GPU paths borrow the one `Gpu` of a [`Session`].

pub mod cell_texels;
pub mod common;
pub mod compute;
pub mod glsl;
pub mod gpu_sort;
pub mod hull_corners;
pub mod hull_prepass;
pub mod in_flight;
pub mod legacy;
pub mod legacy_chunks;
pub mod modern;
pub mod near_pass;
pub mod ordering;
pub mod path;
pub mod prepare;
pub mod reference;
pub mod registry;
pub mod report;
pub mod session;
pub mod tet_chunks;
pub mod tet_data;

pub use path::{
    frame_ms_of, DisplaySource, DisplayValues, Pass, PathEntry, PathStats, RenderPath, Retune,
};
pub use prepare::{prepare, prepare_part, prepare_whole, Prepared, Whole, MAX_OPTICAL};
pub use registry::{block_layouts, build, entry, render, render_with, PATHS};
pub use report::{report, RankFigures, RenderOutput, Report};
pub use session::Session;
