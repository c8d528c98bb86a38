//! The scenes a `bench` or `sweep` run measures, as its flags give them.

use crate::error::{Error, Result};
use crate::scene::{KnobFlags, SceneSettings, TfSetting};
use std::path::PathBuf;

/// The mesh flags of `bench` and `sweep`: synthetic scenes and/or one mesh file.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct Source {
    /// Synthetic scenes, comma-separated (bench: several; sweep: one).
    #[arg(long, value_delimiter = ',')]
    pub synthetic: Vec<String>,
    /// A mesh file (in addition to or instead of synthetic scenes).
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    #[arg(long)]
    pub solution: Option<PathBuf>,
    #[arg(long)]
    pub format: Option<String>,
    /// Point scalar of the mesh file (synthetic scenes use their first, unless a
    /// single synthetic scene is given alone).
    #[arg(long)]
    pub scalar: Option<String>,
    /// Transfer function (as for render).
    #[arg(long, allow_hyphen_values = true)]
    pub tf: Option<String>,
    #[arg(long, allow_hyphen_values = true)]
    pub density: Option<f64>,
    /// Isovalue V[:R,G,B] of the iso model (repeatable).
    #[arg(long = "iso", allow_hyphen_values = true, value_parser = crate::scene::parse_iso)]
    pub iso: Vec<[f64; 4]>,
    /// Directional light DX,DY,DZ[:R,G,B] of the iso model (repeatable).
    #[arg(long = "light", allow_hyphen_values = true, value_parser = crate::scene::parse_light)]
    pub light: Vec<[f64; 6]>,
    /// Depth cueing C for every model.
    #[arg(long, allow_hyphen_values = true)]
    pub depth_cue: Option<f64>,
    /// The paths' knobs, as for render (each bench path sets its own over them).
    #[command(flatten)]
    pub knobs: KnobFlags,
    /// Vulkan device whose name contains this text.
    #[arg(long)]
    pub device: Option<String>,
}

impl Source {
    /// The scenes: `--scalar` names the mesh file's scalar (or, with a single
    /// synthetic scene and no file, that scene's); otherwise synthetic scenes use
    /// their first scalar.
    pub fn settings(&self) -> Vec<SceneSettings> {
        let base = SceneSettings {
            tf: self.tf.clone().map(TfSetting::Spec),
            density: self.density,
            device: self.device.clone(),
            isovalues: (!self.iso.is_empty()).then(|| self.iso.clone()),
            lights: (!self.light.is_empty()).then(|| self.light.clone()),
            depth_cue: self.depth_cue,
            ..Default::default()
        }
        .with_knobs(&self.knobs);
        let lone_synthetic = self.mesh.is_none() && self.synthetic.len() == 1;
        let mut v: Vec<SceneSettings> = self
            .synthetic
            .iter()
            .map(|n| SceneSettings {
                synthetic: Some(n.clone()),
                scalar: if lone_synthetic {
                    self.scalar.clone()
                } else {
                    None
                },
                ..base.clone()
            })
            .collect();
        if let Some(m) = &self.mesh {
            v.push(SceneSettings {
                mesh: Some(m.clone()),
                solution: self.solution.clone(),
                format: self.format.clone(),
                scalar: self.scalar.clone(),
                ..base.clone()
            });
        }
        v
    }
}

/// The paper's scaling series, cube:12 … cube:88 (≈10K … 4.1M tets), on to
/// cube:180 (35M, the size of the Agulhas ocean mesh): the meshes of at most
/// `max_cells` cells (`cube:n` has 6·n³; by default cube:88's); none is a
/// usage error naming the flag.
pub fn scaling_series(
    scalar: Option<String>,
    max_cells: Option<u64>,
) -> Result<Vec<SceneSettings>> {
    const SERIES: [u64; 11] = [12, 16, 24, 32, 44, 56, 70, 88, 120, 150, 180];
    let cells = |n: u64| 6 * n * n * n;
    let max_cells = max_cells.unwrap_or(cells(88));
    let kept: Vec<SceneSettings> = SERIES
        .iter()
        .filter(|&&n| cells(n) <= max_cells)
        .map(|n| SceneSettings {
            synthetic: Some(format!("cube:{n}")),
            scalar: scalar.clone(),
            ..Default::default()
        })
        .collect();
    if kept.is_empty() {
        return Err(Error::usage(format!(
            "--max-cells {}: the smallest mesh of the --scaling series, cube:{}, has {} cells",
            max_cells,
            SERIES[0],
            cells(SERIES[0])
        )));
    }
    Ok(kept)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(max: Option<u64>) -> Vec<String> {
        scaling_series(None, max)
            .unwrap()
            .into_iter()
            .map(|s| s.synthetic.unwrap())
            .collect()
    }

    #[test]
    fn the_scaling_series_stops_at_cube_88_unless_max_cells_reaches_further() {
        assert_eq!(names(None).last().unwrap(), "cube:88");
        assert_eq!(names(None).len(), 8);
        assert_eq!(names(Some(6 * 180 * 180 * 180)).last().unwrap(), "cube:180");
        assert_eq!(names(Some(6 * 150 * 150 * 150)).last().unwrap(), "cube:150");
        assert!(scaling_series(None, Some(10)).is_err());
    }
}
