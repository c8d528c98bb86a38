//! The compute path's split measured on a device (`bench --calibrate-split
//! FILE`): the footprint, in covered pixels, above which a tet costs less in
//! the raster pass than in compute, with the device, driver and processor it
//! was measured on and the measurements it came from. `--split-profile FILE`
//! makes its `compute_max_px` the compute path's default.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A calibration file's contents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SplitProfile {
    /// The Vulkan device and driver it was measured on.
    pub device: String,
    pub driver: String,
    /// The processor (under lavapipe it is the device).
    pub host: String,
    /// Tets covering more pixels than this go to the raster pass.
    pub compute_max_px: u32,
    /// How the threshold was found.
    pub how: String,
    pub measured: Vec<SplitPoint>,
}

/// One mesh of the calibration: its covered pixels per tet and each side's
/// frame (median ms), every tet in compute against every tet rasterized.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SplitPoint {
    pub scene: String,
    pub covered_px_per_tet: f64,
    pub compute_ms: f64,
    pub raster_ms: f64,
}

/// A calibration file larger than this is not one.
const MAX_BYTES: u64 = 1 << 20;

impl SplitProfile {
    /// Reads and checks `path` (errors name the file, exit 2).
    pub fn read(path: &Path) -> Result<SplitProfile> {
        let bad = |why: String| Error::usage(format!("--split-profile {}: {why}", path.display()));
        let meta = std::fs::metadata(path).map_err(|e| bad(e.to_string()))?;
        if !meta.is_file() {
            return Err(bad("not a file".into()));
        }
        if meta.len() > MAX_BYTES {
            return Err(bad(format!(
                "{} bytes, more than a calibration file holds ({MAX_BYTES})",
                meta.len()
            )));
        }
        let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
        let p: SplitProfile = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|sp| text[..sp.start.min(text.len())].matches('\n').count() + 1);
            bad(match line {
                Some(l) => format!("line {l}: {}", e.message()),
                None => e.message().to_string(),
            })
        })?;
        if !(1..=crate::knobs::MAX_COMPUTE_MAX_PX).contains(&p.compute_max_px) {
            return Err(bad(format!(
                "compute_max_px {} is out of 1 to {}",
                p.compute_max_px,
                crate::knobs::MAX_COMPUTE_MAX_PX
            )));
        }
        Ok(p)
    }

    /// Writes the profile to `path`.
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = toml::to_string(self)
            .map_err(|e| Error::Device(format!("the calibration as TOML: {e}")))?;
        let head = "# cellproj bench --calibrate-split: the compute path's split on this device\n";
        std::fs::write(path, format!("{head}{text}")).map_err(|e| Error::io(path, e))
    }

    /// An error unless the profile was measured on the device `name` with
    /// driver `driver` (file: how the user named it).
    pub fn check_device(&self, file: &str, name: &str, driver: &str) -> Result<()> {
        if self.device == name && self.driver == driver {
            Ok(())
        } else {
            Err(Error::usage(format!(
                "--split-profile {file}: measured on {} ({}), this device is {name} ({driver}); run bench --calibrate-split on it",
                self.device, self.driver
            )))
        }
    }

    /// The footprint where compute and raster cost the same, from `points`
    /// (covered px per tet, compute ms, raster ms): interpolated in log–log
    /// between the two meshes where the cheaper side changes; the largest
    /// footprint measured where compute wins everywhere, the smallest where the
    /// raster pass does. With the sentence that says which.
    pub fn crossover(points: &[(f64, f64, f64)]) -> Option<(u32, String)> {
        let mut p: Vec<(f64, f64)> = points
            .iter()
            .filter(|(px, c, r)| *px > 0.0 && *c > 0.0 && *r > 0.0)
            .map(|(px, c, r)| (*px, (c / r).ln()))
            .collect();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (first, last) = (*p.first()?, *p.last()?);
        let px = |x: f64| (x.round() as u32).clamp(1, crate::knobs::MAX_COMPUTE_MAX_PX);
        for w in p.windows(2) {
            let ((x0, r0), (x1, r1)) = (w[0], w[1]);
            if r0 <= 0.0 && r1 > 0.0 {
                let f = -r0 / (r1 - r0);
                let x = (x0.ln() + f * (x1.ln() - x0.ln())).exp();
                return Some((
                    px(x),
                    format!("compute and raster cost the same between {x0:.1} and {x1:.1} covered px a tet"),
                ));
            }
        }
        Some(if last.1 <= 0.0 {
            (
                px(last.0),
                format!(
                    "compute was cheaper at every footprint measured, up to {:.1} px",
                    last.0
                ),
            )
        } else {
            (
                px(first.0),
                format!(
                    "the raster pass was cheaper at every footprint measured, down to {:.1} px",
                    first.0
                ),
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_crossover_is_where_the_cheaper_side_changes() {
        // ratio compute/raster 0.5 at 10 px, 2 at 1000 px: equal at 100 px (log–log).
        let (x, why) = SplitProfile::crossover(&[(1000.0, 2.0, 1.0), (10.0, 1.0, 2.0)]).unwrap();
        assert_eq!(x, 100, "{why}");
        let (x, why) = SplitProfile::crossover(&[(10.0, 1.0, 2.0), (50.0, 1.0, 3.0)]).unwrap();
        assert_eq!(x, 50, "{why}");
        assert!(why.contains("compute was cheaper"));
        let (x, _) = SplitProfile::crossover(&[(10.0, 3.0, 2.0), (50.0, 4.0, 3.0)]).unwrap();
        assert_eq!(x, 10);
        assert!(SplitProfile::crossover(&[]).is_none());
    }
}
