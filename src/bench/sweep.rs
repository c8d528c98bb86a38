//! `cellproj sweep`: a grid over the speed/accuracy knobs for one scene, each
//! configuration timed and compared with the exact reference.

use super::{pareto, stats, table, time_frames};
use crate::error::{Error, Result};
use crate::gpu::MemoryKind;
use crate::metrics;
use crate::render;
use crate::scene::{Scene, SceneSettings};
use serde::Serialize;

/// One configuration: knob settings applied on top of the base scene.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Config {
    pub label: String,
    pub knobs: Vec<(&'static str, String)>,
}

/// Sets one knob (named as its CLI flag) in a scene.
pub fn apply(s: &mut SceneSettings, knob: &str, value: &str) -> Result<()> {
    let num = |v: &str| {
        v.parse::<u32>()
            .map_err(|_| Error::usage(format!("{knob}: '{v}' is not a number")))
    };
    match knob {
        "path" => s.path = Some(value.into()),
        "min-texture" => s.min_texture = Some(num(value)?),
        "min-format" => s.min_format = Some(value.into()),
        "table" => s.table = Some(num(value)?),
        "table-format" => s.table_format = Some(value.into()),
        "framebuffer" => s.framebuffer = Some(value.into()),
        "vertex-format" => s.vertex_format = Some(value.into()),
        "edge-fix" => s.edge_fix = Some(value.into()),
        "integration" => s.integration = Some(value.into()),
        "faithful" => s.faithful = Some(value == "true"),
        other => return Err(Error::usage(format!("unknown sweep knob '{other}'"))),
    }
    Ok(())
}

/// The grid: the legacy defaults, then one knob at a time over its values
/// (minimum-texture resolution 16…256 and format, table resolution and format,
/// framebuffer, vertex format, edge fix), the GeForce3's formats together, and
/// the modern path with tables or closed forms. Duplicates are dropped.
pub fn grid() -> Vec<Config> {
    let legacy = |knobs: Vec<(&'static str, String)>| {
        let mut k = vec![("path", "legacy".to_string())];
        k.extend(knobs);
        k
    };
    let mut out: Vec<Config> = Vec::new();
    let mut push = |label: String, knobs: Vec<(&'static str, String)>| {
        if !out.iter().any(|c| c.knobs == knobs) {
            out.push(Config { label, knobs });
        }
    };
    push("legacy defaults".into(), legacy(vec![]));
    for n in [16, 32, 64, 128, 256] {
        push(
            format!("legacy min-texture {n}"),
            legacy(vec![("min-texture", n.to_string())]),
        );
    }
    for f in ["r8", "r16", "r32f"] {
        push(
            format!("legacy min-format {f}"),
            legacy(vec![("min-format", f.into())]),
        );
    }
    push(
        "legacy min 256 r32f".into(),
        legacy(vec![
            ("min-texture", "256".into()),
            ("min-format", "r32f".into()),
        ]),
    );
    for n in [32, 64, 128, 256] {
        push(
            format!("legacy table {n}"),
            legacy(vec![("table", n.to_string())]),
        );
    }
    for f in ["rgba8", "rgba16f", "rgba32f"] {
        push(
            format!("legacy table-format {f}"),
            legacy(vec![("table-format", f.into())]),
        );
    }
    for f in ["rgba8", "rgba16f", "rgba32f"] {
        push(
            format!("legacy framebuffer {f}"),
            legacy(vec![("framebuffer", f.into())]),
        );
    }
    for f in ["f32", "i16"] {
        push(
            format!("legacy vertex-format {f}"),
            legacy(vec![("vertex-format", f.into())]),
        );
    }
    for f in ["off", "on", "full"] {
        push(
            format!("legacy edge-fix {f}"),
            legacy(vec![("edge-fix", f.into())]),
        );
    }
    push(
        "legacy faithful (GeForce3 formats)".into(),
        legacy(vec![("faithful", "true".into())]),
    );
    push(
        "modern table".into(),
        vec![("path", "modern".into()), ("integration", "table".into())],
    );
    push(
        "modern table 256 rgba32f".into(),
        vec![
            ("path", "modern".into()),
            ("integration", "table".into()),
            ("table", "256".into()),
            ("table-format", "rgba32f".into()),
        ],
    );
    push(
        "modern analytic".into(),
        vec![
            ("path", "modern".into()),
            ("integration", "analytic".into()),
        ],
    );
    out
}

#[derive(Debug, Clone, Serialize)]
pub struct SweepRow {
    pub config: String,
    pub knobs: String,
    pub tets_per_s: f64,
    pub draw_ms_median: f64,
    pub bytes_per_tet: f64,
    pub rel_rmse: f64,
    pub psnr: f64,
    pub max_abs: f64,
    pub wrong_pixels: usize,
    pub pareto: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct SweepReport {
    pub scene: String,
    pub model: String,
    pub size: [usize; 2],
    pub device: String,
    pub driver: String,
    pub reference_ms: f64,
    pub rows: Vec<SweepRow>,
}

/// Runs every configuration of `configs` on `base` (which fixes the mesh, the
/// model, the TF, the size and the camera), compares each with the reference.
pub fn run(
    base: &SceneSettings,
    configs: &[Config],
    frames: usize,
    warmup: usize,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<SweepReport> {
    let mut rs = base.clone();
    rs.path = Some("reference".into());
    let reference_scene = Scene::resolve(rs)?;
    let prep = render::prepare(&reference_scene)?;
    progress(0, configs.len() + 1, "reference");
    let t = std::time::Instant::now();
    let exact = render::render_reference(&reference_scene, &prep)?;
    let reference_ms = t.elapsed().as_secs_f64() * 1e3;
    let channel = if reference_scene.model == crate::optics::Model::Absorption {
        'a'
    } else {
        'r'
    };
    let bounds = prep.mesh.bounds();
    let (mut device, mut driver) = (String::new(), String::new());
    let mut rows = Vec::new();
    for (i, c) in configs.iter().enumerate() {
        progress(i + 1, configs.len() + 1, &c.label);
        let mut s = base.clone();
        for (k, v) in &c.knobs {
            apply(&mut s, k, v)?;
        }
        let scene = Scene::resolve(s)?;
        let mut r = render::gpu_renderer(&scene, &prep, MemoryKind::Device)?;
        device = r.gpu().info.name.clone();
        driver = r.gpu().info.driver.clone();
        let (gpu, _) = time_frames(&mut |cam| r.draw(cam), bounds, warmup, frames)?;
        // The compared image is of the scene's own camera.
        r.draw(&prep.camera)?;
        let (img, _) = r.read()?;
        r.gpu().check_validation()?;
        let m = metrics::compare(&img, &exact.image, channel, 0.05)?;
        let med = stats::median(&gpu);
        rows.push(SweepRow {
            config: c.label.clone(),
            knobs: c
                .knobs
                .iter()
                .map(|(k, v)| format!("--{k} {v}"))
                .collect::<Vec<_>>()
                .join(" "),
            tets_per_s: r.tets() as f64 / (med / 1e3),
            draw_ms_median: med,
            bytes_per_tet: r.bytes_per_tet(),
            rel_rmse: m.rel_rmse,
            psnr: m.psnr,
            max_abs: m.max_abs,
            wrong_pixels: m.wrong_pixels,
            pareto: false,
        });
    }
    let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.tets_per_s, r.rel_rmse)).collect();
    for i in pareto::front(&pts) {
        rows[i].pareto = true;
    }
    Ok(SweepReport {
        scene: reference_scene.source.describe(),
        model: reference_scene.model.name().into(),
        size: [reference_scene.width, reference_scene.height],
        device,
        driver,
        reference_ms,
        rows,
    })
}

pub const HEADER: [&str; 9] = [
    "configuration",
    "flags",
    "tets/sec",
    "draw ms",
    "B/tet",
    "rel. RMSE",
    "PSNR dB",
    "wrong px",
    "Pareto",
];

impl SweepReport {
    pub fn cells(&self) -> Vec<Vec<String>> {
        self.rows
            .iter()
            .map(|r| {
                vec![
                    r.config.clone(),
                    r.knobs.clone(),
                    table::thousands(r.tets_per_s),
                    format!("{:.1}", r.draw_ms_median),
                    format!("{:.0}", r.bytes_per_tet),
                    format!("{:.2e}", r.rel_rmse),
                    format!("{:.1}", r.psnr),
                    r.wrong_pixels.to_string(),
                    if r.pareto {
                        "★".into()
                    } else {
                        String::new()
                    },
                ]
            })
            .collect()
    }
    pub fn markdown(&self) -> String {
        format!(
            "{}, {}, {}×{}; device: {} ({}); reference {:.0} ms\n\n{}",
            self.scene,
            self.model,
            self.size[0],
            self.size[1],
            self.device,
            self.driver,
            self.reference_ms,
            table::markdown(&HEADER, &self.cells())
        )
    }
    pub fn csv(&self) -> String {
        table::csv(&HEADER, &self.cells())
    }
    pub fn plot(&self, path: &std::path::Path) -> Result<()> {
        let pts: Vec<(f64, f64, String)> = self
            .rows
            .iter()
            .map(|r| (r.tets_per_s, r.rel_rmse, r.config.clone()))
            .collect();
        let front: Vec<usize> = pareto::front(&pts.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>());
        super::plot::pareto(
            path,
            &format!(
                "{} — {} {}×{} on {}",
                self.scene, self.model, self.size[0], self.size[1], self.device
            ),
            "relative RMSE vs reference",
            &pts,
            &front,
        )
    }
}
