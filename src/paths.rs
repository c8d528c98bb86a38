//! The render paths as a scene, a report and a benchmark name them: each path's
//! `--path` name and whether it draws on the GPU, declared once here, below the
//! scene and the renderers that both use them. `render::registry` gives each its
//! builder; a test checks that every kind here has exactly one.

use crate::error::{Error, Result};

/// A render path, as a scene names it.
#[derive(Debug, PartialEq, Eq)]
pub struct PathKind {
    /// Its `--path` name.
    pub name: &'static str,
    /// Whether it draws on the GPU (else it never opens a device).
    pub gpu: bool,
    /// Whether it rasterizes the footprint hulls of the modern path (its own or
    /// a raster part's), whose ceiling is `ceiling-hull`.
    pub hulls: bool,
}

/// GeForce3-faithful: the paper's vertex program and dependent texture chain.
pub static LEGACY: PathKind = PathKind {
    name: "legacy",
    gpu: true,
    hulls: false,
};
/// The exit point computed per fragment from the tet's planes (Eq. 3).
pub static MODERN: PathKind = PathKind {
    name: "modern",
    gpu: true,
    hulls: true,
};
/// Small tets integrated by compute threads, large ones by the modern raster pass.
pub static COMPUTE: PathKind = PathKind {
    name: "compute",
    gpu: true,
    hulls: true,
};
/// The exact f64 CPU ray integrator.
pub static REFERENCE: PathKind = PathKind {
    name: "reference",
    gpu: false,
    hulls: false,
};

/// Every path, in the order tables and cycles list them.
pub static ALL: [&PathKind; 4] = [&LEGACY, &MODERN, &COMPUTE, &REFERENCE];

/// The path of a `--path` name.
pub fn parse(name: &str) -> Result<&'static PathKind> {
    ALL.iter().copied().find(|p| p.name == name).ok_or_else(|| {
        let names: Vec<&str> = ALL.iter().map(|p| p.name).collect();
        Error::usage(format!("unknown path '{name}' ({})", names.join(", ")))
    })
}

/// The GPU paths, in [`ALL`]'s order.
pub fn gpu() -> impl Iterator<Item = &'static PathKind> {
    ALL.iter().copied().filter(|p| p.gpu)
}

/// The GPU path after `path` in [`ALL`]'s order, the first after the last (the
/// viewer's `p` key).
pub fn next_gpu(path: &PathKind) -> &'static PathKind {
    let gpu: Vec<&'static PathKind> = gpu().collect();
    let at = gpu.iter().position(|p| *p == path);
    gpu[at.map_or(0, |i| (i + 1) % gpu.len())]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gpu_paths_cycle_in_their_order() {
        assert_eq!(next_gpu(&LEGACY), &MODERN);
        assert_eq!(next_gpu(&MODERN), &COMPUTE);
        assert_eq!(next_gpu(&COMPUTE), &LEGACY);
        assert_eq!(next_gpu(&REFERENCE), &LEGACY);
    }
}
