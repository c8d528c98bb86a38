//! The paths as the benchmark names them (`BenchPath`): the registry's paths, their
//! benchmark variants, the bound probes and the second ceiling, and the scene
//! each configures.

use crate::error::{Error, Result};
use crate::gpu::MemoryKind;
use crate::layout::legacy::VertexFormat;
use crate::scene::Scene;
use serde::Serialize;

/// A path as the benchmark names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum BenchPath {
    #[serde(rename = "legacy-f32")]
    LegacyF32,
    #[serde(rename = "legacy-i16")]
    LegacyI16,
    #[serde(rename = "modern")]
    Modern,
    /// The modern path with its fragment stage gathering the planes from memory.
    #[serde(rename = "modern-gathered")]
    ModernGathered,
    #[serde(rename = "compute")]
    Compute,
    /// The compute path with every tet in compute (no raster pass).
    #[serde(rename = "compute-all")]
    ComputeAll,
    /// The compute path with the tets over the limit in work groups (`--large-tets group`).
    #[serde(rename = "compute-group")]
    ComputeGroup,
    /// A bound probe: a path's shader with part of its work left out (`probe-…`).
    #[serde(serialize_with = "probe_name")]
    Probe(crate::knobs::Probe),
    /// The second ceiling (`ceiling-hull`): the modern/compute footprint geometry
    /// (the hull) with a constant fragment, added beside `ceiling` wherever a path
    /// draws hulls.
    #[serde(rename = "ceiling-hull")]
    CeilingHull,
}

pub(crate) fn probe_name<S: serde::Serializer>(
    p: &crate::knobs::Probe,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(p.name())
}

/// The second ceiling's path name.
pub const CEILING_HULL: &str = "ceiling-hull";

impl BenchPath {
    /// Whether the path draws the modern path's footprint hulls (its own or the
    /// compute path's raster part), so that `ceiling-hull` is its own ceiling.
    pub fn draws_hulls(self) -> bool {
        use crate::knobs::Probe;
        matches!(
            self,
            BenchPath::Modern
                | BenchPath::ModernGathered
                | BenchPath::Compute
                | BenchPath::ComputeAll
                | BenchPath::ComputeGroup
                | BenchPath::Probe(Probe::HullConstant | Probe::HullTable | Probe::ComputeNoTable)
        )
    }
}

/// The bound probes, as `bench --paths` names them (never in a default set).
pub const PROBES: [crate::knobs::Probe; 4] = [
    crate::knobs::Probe::HullConstant,
    crate::knobs::Probe::HullTable,
    crate::knobs::Probe::Legacy3d,
    crate::knobs::Probe::ComputeNoTable,
];

impl BenchPath {
    pub fn parse(s: &str) -> Result<BenchPath> {
        match s {
            "legacy-f32" | "legacy" => Ok(BenchPath::LegacyF32),
            "legacy-i16" => Ok(BenchPath::LegacyI16),
            "modern" => Ok(BenchPath::Modern),
            "modern-gathered" => Ok(BenchPath::ModernGathered),
            "compute" => Ok(BenchPath::Compute),
            "compute-all" => Ok(BenchPath::ComputeAll),
            "compute-group" => Ok(BenchPath::ComputeGroup),
            CEILING_HULL => Ok(BenchPath::CeilingHull),
            other => match PROBES.iter().find(|p| p.name() == other) {
                Some(&p) => Ok(BenchPath::Probe(p)),
                None => Err(Error::usage(format!(
                    "--paths: bench path '{other}': expected legacy-f32, legacy-i16, modern, modern-gathered, compute, compute-all, compute-group or a probe ({})",
                    PROBES.map(|p| p.name()).join(", ")
                ))),
            },
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            BenchPath::LegacyF32 => "legacy-f32",
            BenchPath::LegacyI16 => "legacy-i16",
            BenchPath::Modern => "modern",
            BenchPath::ModernGathered => "modern-gathered",
            BenchPath::Compute => "compute",
            BenchPath::ComputeAll => "compute-all",
            BenchPath::ComputeGroup => "compute-group",
            BenchPath::Probe(p) => p.name(),
            BenchPath::CeilingHull => CEILING_HULL,
        }
    }
    /// The scene on this path (typed: the path and its record format).
    pub fn apply(self, s: &mut Scene) {
        match self {
            BenchPath::LegacyF32 | BenchPath::LegacyI16 => {
                s.path = &crate::paths::LEGACY;
                s.knobs.vertex_format = if self == BenchPath::LegacyI16 {
                    VertexFormat::I16
                } else {
                    VertexFormat::F32
                };
            }
            BenchPath::Modern => s.path = &crate::paths::MODERN,
            BenchPath::ModernGathered => {
                s.path = &crate::paths::MODERN;
                s.knobs.segment = Some(crate::knobs::Segment::Gathered);
            }
            BenchPath::Compute => s.path = &crate::paths::COMPUTE,
            BenchPath::ComputeAll => {
                s.path = &crate::paths::COMPUTE;
                s.knobs.compute_max_px = crate::knobs::MAX_COMPUTE_MAX_PX;
            }
            BenchPath::ComputeGroup => {
                s.path = &crate::paths::COMPUTE;
                s.knobs.large_tets = crate::knobs::LargeTets::Group;
            }
            BenchPath::CeilingHull => {
                BenchPath::Probe(crate::knobs::Probe::HullConstant).apply(s);
                // A ceiling draws in any order: no sort in its frame.
                s.knobs.sort = Some(crate::knobs::Sort::None);
            }
            BenchPath::Probe(p) => {
                use crate::knobs::Probe;
                match p {
                    Probe::HullConstant | Probe::HullTable => s.path = &crate::paths::MODERN,
                    // The chain of the default record format.
                    Probe::Legacy3d => {
                        s.path = &crate::paths::LEGACY;
                        s.knobs.vertex_format = VertexFormat::I16;
                    }
                    Probe::ComputeNoTable => s.path = &crate::paths::COMPUTE,
                }
                s.knobs.probe = Some(p);
            }
        }
    }
}

/// `scene0` set up for one configuration: the path, the image size, the memory kind.
pub(crate) fn configured(
    scene0: &Scene,
    path: BenchPath,
    size: (usize, usize),
    memory: MemoryKind,
) -> Scene {
    let mut scene = scene0.clone();
    path.apply(&mut scene);
    (scene.width, scene.height) = size;
    scene.knobs.memory = memory;
    scene
}
