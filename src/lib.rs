//! cellproj — view-independent cell projection of tetrahedral meshes
//! (Weiler, Kraus, Ertl: "Hardware-Based View-Independent Cell Projection", 2002).
//!
//! See `docs/architecture.md` for how the modules fit together.

// `!(x > 0.0)` is deliberate throughout: it is true for NaN as well.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bench;
pub mod camera;
pub mod convexity;
pub mod dial;
pub mod distributed;
pub mod error;
pub mod gpu;
pub mod host;
pub mod image;
pub mod info;
pub mod knobs;
pub mod layout;
pub mod mem;
pub mod mesh;
pub mod metrics;
pub mod optics;
pub mod paths;
pub mod plot;
pub mod progress;
pub mod radix;
pub mod reference;
pub mod render;
pub mod scene;
pub mod scratch;
pub mod stability;
pub mod synth;
pub mod topological;
pub mod viewer;
pub mod visibility;

pub use error::{Error, Result};
