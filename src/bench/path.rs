//! The paths as the benchmark names them (`BenchPath`): the registry's paths, the
//! variants their knobs declare (`knobs::KnobSpec::bench`), the bound probes and
//! the second ceiling, and the scene each configures.

use crate::error::{Error, Result};
use crate::gpu::MemoryKind;
use crate::knobs::{bench_variants, BenchVariant, KnobSpec};
use crate::layout::legacy::VertexFormat;
use crate::paths::PathKind;
use crate::scene::Scene;
use serde::Serialize;

/// A path as the benchmark names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BenchPath {
    /// A registered GPU path as it is (`modern`), or with the knob that one of
    /// its bench variants sets (`legacy-i16`, `modern-gathered`, `compute-all`…).
    Path(&'static PathKind, Option<Variant>),
    /// A bound probe: a path's shader with part of its work left out (`probe-…`).
    Probe(crate::knobs::Probe),
    /// The second ceiling (`ceiling-hull`): the modern/compute footprint geometry
    /// (the hull) with a constant fragment, added beside `ceiling` wherever a path
    /// draws hulls.
    CeilingHull,
}

/// A bench variant with the knob that declares it.
pub type Variant = (&'static KnobSpec, &'static BenchVariant);

impl Serialize for BenchPath {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// The second ceiling's path name.
pub const CEILING_HULL: &str = "ceiling-hull";

/// The bound probes, as `bench --paths` names them (never in a default set).
pub const PROBES: [crate::knobs::Probe; 4] = [
    crate::knobs::Probe::HullConstant,
    crate::knobs::Probe::HullTable,
    crate::knobs::Probe::Legacy3d,
    crate::knobs::Probe::ComputeNoTable,
];

impl BenchPath {
    /// The paths the benchmark knows, in the registry's order: each GPU path (by
    /// its own name unless one of its variants is its default, `legacy-f32`),
    /// then its variants from the knobs' declarations.
    pub fn all() -> Vec<BenchPath> {
        let defaults = crate::knobs::Knobs::defaults();
        let mut out = Vec::new();
        for p in crate::paths::gpu() {
            let variants: Vec<_> = bench_variants().filter(|(_, b)| b.path == p.name).collect();
            let is_default = |(k, b): &Variant| k.now(&defaults, false) == b.value;
            if !variants.iter().any(is_default) {
                out.push(BenchPath::Path(p, None));
            }
            out.extend(variants.into_iter().map(|v| BenchPath::Path(p, Some(v))));
        }
        out
    }

    /// Whether the path draws the modern path's footprint hulls (its own or the
    /// compute path's raster part), so that `ceiling-hull` is its own ceiling.
    pub fn draws_hulls(self) -> bool {
        use crate::knobs::Probe;
        match self {
            BenchPath::Path(p, _) => p.hulls,
            BenchPath::Probe(p) => p != Probe::Legacy3d,
            BenchPath::CeilingHull => false,
        }
    }

    pub fn parse(s: &str) -> Result<BenchPath> {
        let all = BenchPath::all();
        if let Some(p) = all.iter().find(|p| p.name() == s) {
            return Ok(*p);
        }
        // A path named only by its variants is also its default variant (`legacy`).
        let plain = crate::paths::gpu().find(|p| p.name == s);
        if let Some(p) = all
            .iter()
            .find(|b| matches!(b, BenchPath::Path(q, _) if Some(*q) == plain))
        {
            return Ok(*p);
        }
        if s == CEILING_HULL {
            return Ok(BenchPath::CeilingHull);
        }
        match PROBES.iter().find(|p| p.name() == s) {
            Some(&p) => Ok(BenchPath::Probe(p)),
            None => {
                let names: Vec<&str> = all.iter().map(|p| p.name()).collect();
                Err(Error::usage(format!(
                    "--paths: bench path '{s}': expected {} or a probe ({})",
                    names.join(", "),
                    PROBES.map(|p| p.name()).join(", ")
                )))
            }
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            BenchPath::Path(p, None) => p.name,
            BenchPath::Path(_, Some((_, b))) => b.name,
            BenchPath::Probe(p) => p.name(),
            BenchPath::CeilingHull => CEILING_HULL,
        }
    }
    /// The scene on this path (the path, and the knob its variant sets).
    pub fn apply(self, s: &mut Scene) {
        match self {
            BenchPath::Path(p, variant) => {
                s.path = p;
                if let Some((k, b)) = variant {
                    k.set(&mut s.knobs, Some(b.value), s.model)
                        .expect("a bench variant's value is one its knob takes (a test sets each)");
                }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bench_paths_are_the_registry_s_and_the_knobs_variants() {
        let names: Vec<&str> = BenchPath::all().iter().map(|p| p.name()).collect();
        assert_eq!(
            names,
            [
                "legacy-f32",
                "legacy-i16",
                "modern",
                "modern-gathered",
                "modern-vertex-hulls",
                "modern-storage-reads",
                "compute",
                "compute-all",
                "compute-group",
                "compute-storage-reads"
            ]
        );
        // A path named only by its variants is its default one.
        assert_eq!(BenchPath::parse("legacy").unwrap().name(), "legacy-f32");
        for p in BenchPath::all() {
            assert_eq!(BenchPath::parse(p.name()).unwrap(), p);
        }
        let e = BenchPath::parse("modern-fast").unwrap_err().to_string();
        assert!(
            e.contains("expected legacy-f32, legacy-i16, modern")
                && e.contains("probe-hull-constant"),
            "{e}"
        );
        assert!(BenchPath::parse("modern-gathered").unwrap().draws_hulls());
        assert!(!BenchPath::parse("legacy-i16").unwrap().draws_hulls());
        // Each variant sets its knob on the scene.
        let mut s = Scene::resolve(crate::scene::SceneSettings::default()).unwrap();
        BenchPath::parse("compute-group").unwrap().apply(&mut s);
        assert_eq!(
            (s.path.name, s.knobs.large_tets),
            ("compute", crate::knobs::LargeTets::Group)
        );
        BenchPath::parse("legacy-i16").unwrap().apply(&mut s);
        assert_eq!(
            (s.path.name, s.knobs.vertex_format),
            ("legacy", VertexFormat::I16)
        );
    }
}
