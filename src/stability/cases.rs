//! The extremes (docs/stability.md): each case a small mesh, a camera and the
//! settings that push one part of the arithmetic to its limit, with the knobs that
//! fix a path's failure where one is known.

use crate::error::Result;
use crate::scene::{SceneSettings, TfSetting};
use glam::DVec3;
use std::path::Path;

/// An extreme: a scene pushed to one limit, the models it is run for, and the
/// knobs that fix a path's failure where one is known.
pub struct Case {
    pub name: &'static str,
    pub what: &'static str,
    pub models: &'static [&'static str],
    /// The isovalue of the `iso` model.
    pub iso: Option<f64>,
    /// The scene, its mesh written in the folder given.
    pub scene: fn(&Path) -> Result<SceneSettings>,
    pub fixes: &'static [Fix],
}

/// Knobs (`key`, value; `path` among them) that fix `path`'s `model` ("*": any).
pub struct Fix {
    pub path: &'static str,
    pub model: &'static str,
    pub knobs: &'static [(&'static str, &'static str)],
}

impl Fix {
    pub fn flags(&self) -> String {
        let f: Vec<String> = self
            .knobs
            .iter()
            .map(|(k, v)| format!("--{} {v}", k.replace('_', "-")))
            .collect();
        f.join(" ")
    }
}

/// Every model of the paper and the paths that draw them.
pub const ALL_MODELS: &[&str] = &[
    "thickness",
    "emission",
    "absorption",
    "mip",
    "volume",
    "iso",
];
/// The models with a transfer function's colour and opacity.
const OPTICAL: &[&str] = &["emission", "absorption", "mip", "volume"];

/// Cells along the column of the depth cases: a ray down it crosses more than 10⁴.
pub const COLUMN_BOXES: usize = 5000;

/// `cube:n`'s mesh mapped by `at`, its scalar `value(point, lin)` (`lin` = x + 2y +
/// 3z of the unmapped point), written as `name.vtk` in `dir`.
fn cube_mesh(
    dir: &Path,
    name: &str,
    n: usize,
    at: impl Fn(DVec3) -> DVec3,
    value: impl Fn(DVec3, f64) -> f64,
) -> Result<SceneSettings> {
    let m = crate::synth::build(&format!("cube:{n}"))?;
    let lin = &m.scalar("lin").expect("the cube has lin").values;
    let points: Vec<DVec3> = m.points.iter().map(|p| at(*p)).collect();
    let values: Vec<f64> = m
        .points
        .iter()
        .zip(lin)
        .map(|(p, l)| value(*p, *l))
        .collect();
    written(dir, name, &points, &m.tets, &values)
}

fn written(
    dir: &Path,
    name: &str,
    points: &[DVec3],
    tets: &[[u32; 4]],
    values: &[f64],
) -> Result<SceneSettings> {
    let path = dir.join(format!("{name}.vtk"));
    let text = crate::mesh::vtk::ascii_text(name, points, tets, ("s", values));
    std::fs::write(&path, text).map_err(|e| crate::error::Error::io(&path, e))?;
    Ok(SceneSettings {
        mesh: Some(path),
        view: Some([31.0, 23.0]),
        ..Default::default()
    })
}

/// A column of `boxes` unit boxes along z (cube:1's six tets each, sharing
/// points), its scalar z / boxes, looked at down its axis, tilted by a hair so
/// that no ray runs in a face.
fn column(dir: &Path, name: &str, boxes: usize) -> Result<SceneSettings> {
    let one = crate::synth::build("cube:1")?;
    let mut points = Vec::with_capacity(4 * (boxes + 1));
    for k in 0..=boxes {
        for (x, y) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
            points.push(DVec3::new(x, y, k as f64));
        }
    }
    let index =
        |p: DVec3, k: usize| (p.x as usize + 2 * p.y as usize + 4 * (k + p.z as usize)) as u32;
    let tets: Vec<[u32; 4]> = (0..boxes)
        .flat_map(|k| {
            let one = &one;
            one.tets
                .iter()
                .map(move |t| t.map(|i| index(one.points[i as usize], k)))
        })
        .collect();
    let values: Vec<f64> = points.iter().map(|p| p.z / boxes as f64).collect();
    let mut s = written(dir, name, &points, &tets, &values)?;
    s.view = None;
    s.eye = Some([0.5 + 0.011, 0.5 + 0.007, -10.0]);
    s.target = Some([0.5, 0.5, boxes as f64]);
    s.up = Some([0.0, 1.0, 0.0]);
    s.ortho_height = Some(1.6);
    // τ ≈ 2 over the whole column: each cell's share is below 10⁻³.
    s.density = Some(2.0 / boxes as f64);
    Ok(s)
}

fn depth(dir: &Path, framebuffer: Option<&str>) -> Result<SceneSettings> {
    let mut s = column(dir, "column", COLUMN_BOXES)?;
    s.framebuffer = framebuffer.map(String::from);
    Ok(s)
}

/// A TF whose opacity steps from 0 to 1 within a thousandth of the range, inside
/// the cells of cube:2 (its cells span a quarter of the range each).
const STEP_TF: &str = "0,1,0.5,0.2,0;0.5,1,0.5,0.2,0;0.5005,0.2,0.5,1,1;1,0.2,0.5,1,1";

/// The legacy path's failures that only the exit point per fragment fixes.
const MODERN: &[Fix] = &[Fix {
    path: "legacy",
    model: "*",
    knobs: &[("path", "modern")],
}];

/// Light so faint that the raster paths' framebuffer, which holds the
/// transmittance `T = 1 − 10⁻⁷`, rounds it to 1: the compute path sums `τ`.
const SUMMED: &[Fix] = &[Fix {
    path: "*",
    model: "absorption",
    knobs: &[("path", "compute")],
}];

/// A cell so opaque, or so thin, that the 3D table's first texel along `l`
/// spans its whole opacity (absorption, volume): the per-fragment integration.
const ANALYTIC: &[Fix] = &[
    Fix {
        path: "legacy",
        model: "*",
        knobs: &[("path", "modern"), ("integration", "analytic")],
    },
    Fix {
        path: "modern",
        model: "*",
        knobs: &[("integration", "analytic")],
    },
];

/// The depth column: its thin cells' absorption integrated per fragment, the
/// legacy thickness (the sum of 10⁴ minimum-texture fetches) on the modern path.
const DEPTH_FIXES: &[Fix] = &[
    Fix {
        path: "legacy",
        model: "absorption",
        knobs: &[("path", "modern"), ("integration", "analytic")],
    },
    Fix {
        path: "modern",
        model: "absorption",
        knobs: &[("integration", "analytic")],
    },
    Fix {
        path: "legacy",
        model: "thickness",
        knobs: &[("path", "modern")],
    },
];

/// The same, accumulated in a narrow framebuffer: rgba32f first.
const NARROW_DEPTH_FIXES: &[Fix] = &[
    Fix {
        path: "legacy",
        model: "absorption",
        knobs: &[
            ("framebuffer", "rgba32f"),
            ("path", "modern"),
            ("integration", "analytic"),
        ],
    },
    Fix {
        path: "modern",
        model: "absorption",
        knobs: &[("framebuffer", "rgba32f"), ("integration", "analytic")],
    },
    Fix {
        path: "legacy",
        model: "thickness",
        knobs: &[("framebuffer", "rgba32f"), ("path", "modern")],
    },
    Fix {
        path: "*",
        model: "*",
        knobs: &[("framebuffer", "rgba32f")],
    },
];

/// Every case, in the order the table lists them.
pub fn all() -> Vec<Case> {
    [geometry(), optics(), values()]
        .into_iter()
        .flatten()
        .collect()
}

/// Where the geometry is extreme: offsets, scales, grazing rays, slivers, the near plane.
fn geometry() -> Vec<Case> {
    vec![
        Case {
            name: "offset-1e6",
            what: "cube:3 translated by (1e6, −2e6, 3e6), orthographic",
            models: ALL_MODELS,
            iso: Some(0.5),
            scene: |d| {
                cube_mesh(
                    d,
                    "offset",
                    3,
                    |p| p + DVec3::new(1e6, -2e6, 3e6),
                    |p, _| p.x,
                )
            },
            fixes: &[],
        },
        Case {
            name: "offset-1e6-perspective",
            what: "the same, perspective (fov 30°)",
            models: ALL_MODELS,
            iso: Some(0.5),
            scene: |d| {
                let off = DVec3::new(1e6, -2e6, 3e6);
                let mut s = cube_mesh(d, "offset", 3, |p| p + off, |p, _| p.x)?;
                let centre = off + DVec3::splat(0.5);
                s.view = None;
                s.eye = Some((centre + DVec3::new(2.1, 1.6, 2.3)).to_array());
                s.target = Some(centre.to_array());
                s.up = Some([0.0, 1.0, 0.0]);
                s.fov = Some(30.0);
                Ok(s)
            },
            fixes: &[],
        },
        Case {
            name: "tiny-cells",
            what: "cube:3 scaled by 1e-6",
            models: ALL_MODELS,
            iso: Some(0.5),
            scene: |d| {
                // The density per unit of this mesh's length: its optical depths
                // are the unit cube's.
                let mut s = cube_mesh(d, "tiny", 3, |p| p * 1e-6, |p, _| p.x)?;
                s.density = Some(1e6);
                Ok(s)
            },
            fixes: &[],
        },
        Case {
            name: "grazing",
            what: "rays 0.01° off cube:4's faces",
            models: ALL_MODELS,
            iso: Some(3.0),
            scene: |d| {
                let mut s = cube_mesh(d, "grazing", 4, |p| p, |_, l| l)?;
                s.view = Some([0.01, 0.01]);
                Ok(s)
            },
            // The minimum texture's l/q along a ray grazing the faces.
            fixes: MODERN,
        },
        Case {
            name: "sliver",
            what: "one tet 1e-4 as high as it is wide",
            models: ALL_MODELS,
            iso: Some(1.5),
            scene: |d| {
                let p = [
                    DVec3::new(0.0, 0.0, 0.0),
                    DVec3::new(1.0, 0.0, 0.0),
                    DVec3::new(0.0, 1.0, 0.0),
                    DVec3::new(0.4, 0.3, 1e-4),
                ];
                written(d, "sliver", &p, &[[0, 1, 2, 3]], &[0.0, 1.0, 2.0, 3.0])
            },
            fixes: &[],
        },
        Case {
            name: "squashed-1000",
            what: "cube:4 squashed 1000:1 (slivers and near-coplanar faces in the MPVO order)",
            models: ALL_MODELS,
            iso: Some(3.0),
            scene: |d| {
                cube_mesh(
                    d,
                    "squashed",
                    4,
                    |p| DVec3::new(p.x, p.y, p.z * 1e-3),
                    |_, l| l,
                )
            },
            // The minimum texture is indexed by l/q, q the longest edge: cells
            // squashed 1000:1 use a thousandth of its range (ALGORITHM.md §3.2).
            fixes: MODERN,
        },
        Case {
            name: "near-plane",
            what: "the eye inside cube:4, perspective (fov 70°): the near plane cuts cells",
            models: ALL_MODELS,
            iso: Some(3.0),
            scene: |d| {
                let mut s = cube_mesh(d, "inside", 4, |p| p, |_, l| l)?;
                s.view = None;
                s.eye = Some([0.52, 0.47, 0.31]);
                s.target = Some([0.5, 0.5, 1.0]);
                s.up = Some([0.0, 1.0, 0.0]);
                s.fov = Some(70.0);
                Ok(s)
            },
            fixes: &[],
        },
    ]
}

/// Where the optics are: a constant field, 10⁴ cells on a ray, an opaque cell, faint
/// light, a TF step inside a cell.
fn optics() -> Vec<Case> {
    vec![
        Case {
            name: "constant-field",
            what: "a constant field (Δs = 0 in every cell)",
            models: &["emission", "absorption", "mip", "volume"],
            iso: None,
            scene: |d| cube_mesh(d, "constant", 3, |p| p, |_, _| 1.0),
            fixes: &[],
        },
        Case {
            name: "depth-10k",
            what: "a column of 30,000 cells seen down its axis: more than 10⁴ cells along a ray, each below 10⁻³ of its opacity (rgba32f, the default)",
            models: ALL_MODELS,
            iso: Some(0.5),
            scene: |d| depth(d, None),
            fixes: DEPTH_FIXES,
        },
        Case {
            name: "depth-10k-rgba16f",
            what: "the same, accumulated in an rgba16f framebuffer",
            models: ALL_MODELS,
            iso: Some(0.5),
            scene: |d| depth(d, Some("rgba16f")),
            fixes: NARROW_DEPTH_FIXES,
        },
        Case {
            name: "depth-10k-rgba8",
            what: "the same, accumulated in an rgba8 framebuffer",
            models: ALL_MODELS,
            iso: Some(0.5),
            scene: |d| depth(d, Some("rgba8")),
            fixes: NARROW_DEPTH_FIXES,
        },
        Case {
            name: "opaque-cell",
            what: "opacity so high that one cell is opaque (density 1e4 on cube:3)",
            models: &["absorption", "volume", "emission"],
            iso: None,
            scene: |d| {
                let mut s = cube_mesh(d, "opaque", 3, |p| p, |_, l| l)?;
                s.density = Some(1e4);
                Ok(s)
            },
            fixes: ANALYTIC,
        },
        Case {
            name: "faint",
            what: "opacity so low that no cell changes the light by 10⁻⁶ (density 1e-6 on cube:3)",
            models: &["absorption", "volume", "emission"],
            iso: None,
            scene: |d| {
                let mut s = cube_mesh(d, "faint", 3, |p| p, |_, l| l)?;
                s.density = Some(1e-6);
                Ok(s)
            },
            fixes: SUMMED,
        },
        Case {
            name: "tf-step-in-cell",
            what: "the TF's opacity steps from 0 to 1 within 1/2000 of the range, inside cube:2's cells",
            models: OPTICAL,
            iso: None,
            scene: |d| {
                let mut s = cube_mesh(d, "step", 2, |p| p, |_, l| l / 6.0)?;
                s.tf = Some(TfSetting::Spec(STEP_TF.into()));
                s.density = Some(4.0);
                Ok(s)
            },
            fixes: &[
                Fix {
                    path: "modern",
                    model: "*",
                    knobs: &[("integration", "analytic")],
                },
                Fix {
                    path: "compute",
                    model: "*",
                    knobs: &[("integration", "analytic")],
                },
                Fix {
                    path: "legacy",
                    model: "*",
                    knobs: &[("path", "modern"), ("integration", "analytic")],
                },
            ],
        },
    ]
}

/// Where the values are: isovalues at vertices and faces, ±1e30, a range of 1e-30.
fn values() -> Vec<Case> {
    vec![
        Case {
            name: "iso-at-vertex",
            what: "an isovalue equal to vertex values (lin = 3 at cube:4's grid points on x + 2y + 3z = 3)",
            models: &["iso"],
            iso: Some(3.0),
            scene: |d| cube_mesh(d, "isovertex", 4, |p| p, |_, l| l),
            fixes: &[],
        },
        Case {
            name: "iso-at-face",
            what: "an isovalue whose surface lies in cells' faces (s = z, the value 0.5 of a grid plane)",
            models: &["iso"],
            iso: Some(0.5),
            scene: |d| cube_mesh(d, "isoface", 4, |p| p, |p, _| p.z),
            fixes: &[],
        },
        Case {
            name: "scalars-1e30",
            what: "scalars of ±1e30 (cube:3's lin, mapped onto [−1e30, 1e30])",
            models: ALL_MODELS,
            iso: Some(0.0),
            scene: |d| cube_mesh(d, "huge", 3, |p| p, |_, l| (l / 3.0 - 1.0) * 1e30),
            fixes: &[],
        },
        Case {
            name: "range-1e-30",
            what: "a scalar range of 1e-30 (cube:3's lin × 1e-30 / 6)",
            models: ALL_MODELS,
            iso: Some(0.5e-30),
            scene: |d| cube_mesh(d, "narrow", 3, |p| p, |_, l| l * 1e-30 / 6.0),
            fixes: &[],
        },
    ]
}
