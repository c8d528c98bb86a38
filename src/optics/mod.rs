//! Optical models (GUIDE.md §4), transfer functions (§5), the exact integrals of
//! one linear ray segment, and the pre-integration tables built from them.

pub mod model;
pub mod segment;

pub mod tables;
pub mod tf;

pub use model::{Bound, Composite, Cue, Display, Model, ModelSpec, Stored, TableKind, MODELS};
use serde::Serialize;

/// A directional light for `iso` shading: direction towards the light, diffuse colour.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Light {
    pub direction: [f64; 3],
    pub color: [f64; 3],
}

/// An isovalue with its material colour.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Isovalue {
    pub value: f64,
    pub color: [f64; 3],
}

/// Ambient term of the `iso` shading: `c·(AMBIENT + Σ max(0, n·L)·light)`.
pub const ISO_AMBIENT: f64 = 0.2;
