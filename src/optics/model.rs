//! The optical models (GUIDE.md §4), each described once: what it accumulates
//! along a ray, how its segments composite, the table a table-based path reads,
//! how a path's stored pixel becomes its values and a person's picture, its
//! shader define and the paths that draw it. Every path, the reference, the
//! viewer, `bench` and `sweep` read a model's [`ModelSpec`]; only the spec
//! table below, the reference's integrand and the table texels name a model.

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

/// How a model's segments combine along a ray (ALGORITHM.md §4). Every one
/// but [`Composite::Over`] commutes: the segments may come in any order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Composite {
    /// Colour summed, alpha the largest: a length, alpha marking coverage.
    SumColorMaxAlpha,
    /// Every channel summed.
    Sum,
    /// Every channel multiplied: transmittances.
    Product,
    /// Every channel's largest value.
    Max,
    /// Front to back, `c + T·c'`: needs a visibility order.
    Over,
    /// The nearest hit wins (an opaque surface): a depth test.
    Nearest,
}

impl Composite {
    /// Whether segments may composite in any order.
    pub fn commutes(self) -> bool {
        self != Composite::Over
    }
}

/// The pre-integrated table a table-based path reads for a model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableKind {
    /// None: the value is the segment's length.
    None,
    /// 2D over `(s_f, s_b)`: the mean of `(k·a·rgb, k·a)`, multiplied by `l` in the shader.
    MeanEmission,
    /// 2D over `(s_f, s_b)`: the TF's largest value between them.
    MaxTf,
    /// 3D over `(s_f, s_b, l)`: the segment's transmittance.
    Transmittance,
    /// 3D over `(s_f, s_b, l)`: emission–absorption (colour and transmittance).
    EmissionAbsorption,
    /// 2D over `(s_f, s_b)`: the isovalue crossed between them (§5.2).
    Iso,
}

impl TableKind {
    /// The table's dimension, `None` where there is no table.
    pub fn dims(self) -> Option<usize> {
        match self {
            TableKind::None => None,
            TableKind::MeanEmission | TableKind::MaxTf | TableKind::Iso => Some(2),
            TableKind::Transmittance | TableKind::EmissionAbsorption => Some(3),
        }
    }
}

/// How a GPU path's stored pixel becomes GUIDE.md §4 values: which scale it
/// was stored under (the framebuffer's `fb`, or the table's) and what alpha holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stored {
    /// Colour × `fb`; alpha as stored (coverage).
    FbColor,
    /// Every channel × `fb`.
    Fb,
    /// Transmittance in every channel; the value's alpha is `1 − T`.
    Transmittance,
    /// Premultiplied colour × the table's scale; alpha (`1 − T`) as stored.
    TableColor,
    /// Every channel × the table's scale.
    Table,
}

/// The largest value a pixel can hold, which sets unit-range storage's scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    /// The longest chord through the mesh (its bounding sphere's diameter).
    Chord,
    /// The longest chord × density × the TF's strongest emission.
    Emission,
    /// Values lie in [0, 1].
    Unit,
}

/// What a person sees of a model's values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Display {
    /// Scaled so that the image's largest colour value is white.
    ToMax,
    /// As they are, clamped to [0, 1].
    Unit,
}

/// How the per-fragment paths weight a segment by the depth cue `exp(−C·z)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cue {
    /// Integrated in closed form along the segment (or at the surface's hit).
    Exact,
    /// `exp(−C·x)` along the segment is in the 3D table, weighted at the entry: exact.
    InTable,
    /// Weighted at the entry: an upper bound.
    AtEntry,
    /// Weighted at the segment's midpoint.
    AtMidpoint,
}

/// A model, described once.
#[derive(Debug, Clone, Copy)]
pub struct ModelSpec {
    pub model: Model,
    /// The `--model` name.
    pub name: &'static str,
    /// What a ray accumulates, in a sentence.
    pub accumulates: &'static str,
    /// Whether it reads the scalar field and the TF (thickness does not).
    pub uses_scalar: bool,
    /// Whether the density scales it (the optical models).
    pub uses_density: bool,
    /// Whether it draws surfaces at isovalues (and needs some).
    pub isosurfaces: bool,
    pub composite: Composite,
    /// An empty pixel's values (before any segment).
    pub background: [f64; 4],
    /// The GPU framebuffer's clear colour (absorption stores T in every channel).
    pub clear: [f32; 4],
    pub table: TableKind,
    pub stored: Stored,
    pub bound: Bound,
    pub display: Display,
    /// The channel an error metric compares (`metrics::compare`).
    pub channel: char,
    pub cue: Cue,
    /// The GLSL define selecting its shader blocks (`#if MODEL_…`).
    pub define: &'static str,
    /// The paths that refuse it, each with the user's sentence.
    pub refused_by: &'static [(&'static str, &'static str)],
}

impl ModelSpec {
    /// Whether the per-fragment paths integrate its segments (`--integration`:
    /// from a table or in closed form); thickness and isosurfaces need neither.
    pub fn integrates(&self) -> bool {
        self.table != TableKind::None && !self.isosurfaces
    }
}

/// Every model, in the order the viewer cycles through them.
#[rustfmt::skip]
pub const MODELS: [ModelSpec; 6] = [
    ModelSpec {
        model: Model::Thickness, name: "thickness",
        accumulates: "the ray's length inside the mesh",
        uses_scalar: false, uses_density: false, isosurfaces: false,
        composite: Composite::SumColorMaxAlpha,
        background: [0.0; 4], clear: [0.0; 4],
        table: TableKind::None, stored: Stored::FbColor, bound: Bound::Chord,
        display: Display::ToMax, channel: 'r', cue: Cue::Exact, define: "MODEL_THICKNESS",
        refused_by: &[],
    },
    ModelSpec {
        model: Model::Emission, name: "emission",
        accumulates: "emitted light, unattenuated: ∫ k·a·rgb and the optical depth ∫ k·a",
        uses_scalar: true, uses_density: true, isosurfaces: false,
        composite: Composite::Sum,
        background: [0.0; 4], clear: [0.0; 4],
        table: TableKind::MeanEmission, stored: Stored::Fb, bound: Bound::Emission,
        display: Display::ToMax, channel: 'r', cue: Cue::AtMidpoint, define: "MODEL_EMISSION",
        refused_by: &[],
    },
    ModelSpec {
        model: Model::Absorption, name: "absorption",
        accumulates: "the transmittance exp(−∫ k·a)",
        uses_scalar: true, uses_density: true, isosurfaces: false,
        composite: Composite::Product,
        background: [1.0, 1.0, 1.0, 0.0], clear: [1.0; 4],
        table: TableKind::Transmittance, stored: Stored::Transmittance, bound: Bound::Unit,
        display: Display::Unit, channel: 'a', cue: Cue::AtMidpoint, define: "MODEL_ABSORPTION",
        refused_by: &[],
    },
    ModelSpec {
        model: Model::Mip, name: "mip",
        accumulates: "the TF's largest value along the ray",
        uses_scalar: true, uses_density: false, isosurfaces: false,
        composite: Composite::Max,
        background: [0.0; 4], clear: [0.0; 4],
        table: TableKind::MaxTf, stored: Stored::Table, bound: Bound::Unit,
        display: Display::Unit, channel: 'r', cue: Cue::AtEntry, define: "MODEL_MIP",
        refused_by: &[],
    },
    ModelSpec {
        model: Model::Volume, name: "volume",
        accumulates: "emission–absorption, front to back: colour over opacity 1 − T",
        uses_scalar: true, uses_density: true, isosurfaces: false,
        composite: Composite::Over,
        background: [0.0; 4], clear: [0.0; 4],
        table: TableKind::EmissionAbsorption, stored: Stored::TableColor, bound: Bound::Unit,
        display: Display::Unit, channel: 'r', cue: Cue::InTable, define: "MODEL_VOLUME",
        refused_by: &[(
            "compute",
            "the compute path accumulates in any order (atomics), so it draws the commutative models and iso; sorted volume needs --path modern or legacy",
        )],
    },
    ModelSpec {
        model: Model::Iso, name: "iso",
        accumulates: "the shaded colour of the nearest isosurface",
        uses_scalar: true, uses_density: false, isosurfaces: true,
        composite: Composite::Nearest,
        background: [0.0; 4], clear: [0.0; 4],
        table: TableKind::Iso, stored: Stored::Table, bound: Bound::Unit,
        display: Display::Unit, channel: 'r', cue: Cue::Exact, define: "MODEL_ISO",
        refused_by: &[],
    },
];

impl Model {
    /// Every model, in [`MODELS`]' order.
    pub fn all() -> impl Iterator<Item = Model> {
        MODELS.iter().map(|s| s.model)
    }

    /// The model's description.
    pub fn spec(self) -> &'static ModelSpec {
        MODELS
            .iter()
            .find(|s| s.model == self)
            .expect("every model has a spec")
    }

    /// The models' names, for messages.
    pub fn names() -> String {
        MODELS.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
    }

    pub fn parse(s: &str) -> Result<Model> {
        MODELS
            .iter()
            .find(|m| m.name == s)
            .map(|m| m.model)
            .ok_or_else(|| Error::usage(format!("unknown model '{s}' (known: {})", Model::names())))
    }

    pub fn name(self) -> &'static str {
        self.spec().name
    }

    /// An error where a model that draws isosurfaces has no isovalue to draw.
    pub fn require_isovalues(self, isovalues: usize) -> Result<()> {
        if self.spec().isosurfaces && isovalues == 0 {
            return Err(Error::usage(
                "--iso: the iso model needs isovalues (--iso V[:R,G,B]; scene file: isovalues = [[value, r, g, b], …])",
            ));
        }
        Ok(())
    }

    /// Whether the model needs a scalar field and a transfer function.
    pub fn uses_scalar(self) -> bool {
        self.spec().uses_scalar
    }

    /// The background of an empty pixel (before any segment).
    pub fn background(self) -> [f64; 4] {
        self.spec().background
    }

    /// Whether its segments must be drawn in visibility order.
    pub fn needs_order(self) -> bool {
        !self.spec().composite.commutes()
    }

    /// The user's sentence where `path` refuses the model, per its spec.
    pub fn refusal(self, path: &str) -> Option<&'static str> {
        self.spec()
            .refused_by
            .iter()
            .find(|(p, _)| *p == path)
            .map(|(_, why)| *why)
    }
}

impl std::str::FromStr for Model {
    type Err = Error;
    fn from_str(s: &str) -> Result<Model> {
        Model::parse(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_model_has_one_spec_and_its_name_parses_back() {
        for (i, s) in MODELS.iter().enumerate() {
            assert_eq!(MODELS.iter().filter(|t| t.model == s.model).count(), 1);
            assert_eq!(Model::parse(s.name).unwrap(), s.model);
            assert_eq!(s.model.spec().name, s.name, "spec {i}");
            assert_eq!(s.define, format!("MODEL_{}", s.name.to_uppercase()));
        }
        assert!(Model::parse("nope")
            .unwrap_err()
            .to_string()
            .contains("known: thickness"));
    }
}
