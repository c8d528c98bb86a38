//! Optical models (GUIDE.md §4), transfer functions (§5), the exact integrals of
//! one linear ray segment, and the pre-integration tables built from them.

pub mod segment;

pub mod tables;
pub mod tf;

use crate::error::{Error, Result};
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    Thickness,
    Emission,
    Absorption,
    Mip,
    Volume,
    Iso,
}

impl Model {
    pub const NAMES: &'static str = "thickness, emission, absorption, mip, volume, iso";
    pub fn parse(s: &str) -> Result<Model> {
        Ok(match s {
            "thickness" => Model::Thickness,
            "emission" => Model::Emission,
            "absorption" => Model::Absorption,
            "mip" => Model::Mip,
            "volume" => Model::Volume,
            "iso" => Model::Iso,
            other => {
                return Err(Error::usage(format!(
                    "unknown model '{other}' (known: {})",
                    Model::NAMES
                )))
            }
        })
    }
    pub fn name(self) -> &'static str {
        match self {
            Model::Thickness => "thickness",
            Model::Emission => "emission",
            Model::Absorption => "absorption",
            Model::Mip => "mip",
            Model::Volume => "volume",
            Model::Iso => "iso",
        }
    }
    /// An error where the `iso` model has no isovalue to draw.
    pub fn require_isovalues(self, isovalues: usize) -> crate::error::Result<()> {
        if self == Model::Iso && isovalues == 0 {
            return Err(crate::error::Error::usage(
                "--iso: the iso model needs isovalues (--iso V[:R,G,B]; scene file: isovalues = [[value, r, g, b], …])",
            ));
        }
        Ok(())
    }
    /// Whether the model needs a scalar field and a transfer function.
    pub fn uses_scalar(self) -> bool {
        self != Model::Thickness
    }
    /// The background of an empty pixel (before any segment).
    pub fn background(self) -> [f64; 4] {
        match self {
            Model::Absorption => [1.0, 1.0, 1.0, 0.0],
            _ => [0.0; 4],
        }
    }
}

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
