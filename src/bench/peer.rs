//! The peer in the same run: VTK's projected-tetrahedra mapper
//! (`vtkProjectedTetrahedraMapper`: a CPU centroid sort every frame, the cells
//! projected on OpenGL), timed by tools/peer_vtk.py on the mesh the bench draws,
//! at its size, with its turning cameras. Python and the `vtk` package are
//! optional: without them the row says so.

use super::turning_camera;
use crate::error::{Error, Result};
use crate::render::Prepared;
use crate::scene::Scene;
use std::fmt::Write as _;
use std::process::Command;

/// The script, embedded so the bench finds it wherever it runs.
const SCRIPT: &str = include_str!("../../tools/peer_vtk.py");

/// What the peer measured.
pub struct PeerRun {
    /// The OpenGL renderer and version VTK drew with.
    pub device: String,
    pub cells: usize,
    /// Per timed frame (ms).
    pub ms: Vec<f64>,
    /// Pixels its last frame lit (never 0: a blank peer is an error).
    pub lit: u64,
}

/// A folder of the peer's files under the system's temporary folder, removed
/// when dropped.
struct Scratch(std::path::PathBuf);

impl Scratch {
    fn new() -> Result<Scratch> {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let p = std::env::temp_dir().join(format!(
            "cellproj-peer-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&p)
            .map_err(|e| Error::Device(format!("peer vtk: a temporary folder: {e}")))?;
        Ok(Scratch(p))
    }
    fn path(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The prepared mesh as VTK's legacy ASCII unstructured grid (the drawn tets and
/// the scalar `s`).
fn vtk_text(prep: &Prepared) -> String {
    let m = &prep.mesh;
    let drawn: Vec<&[u32; 4]> = m
        .tets
        .iter()
        .enumerate()
        .filter(|(t, _)| !m.degenerate[*t])
        .map(|(_, c)| c)
        .collect();
    let mut s = String::with_capacity(64 * (m.points.len() + drawn.len()));
    let _ = writeln!(
        s,
        "# vtk DataFile Version 3.0\ncellproj bench peer\nASCII\nDATASET UNSTRUCTURED_GRID"
    );
    let _ = writeln!(s, "POINTS {} double", m.points.len());
    for p in &m.points {
        let _ = writeln!(s, "{} {} {}", p.x, p.y, p.z);
    }
    let _ = writeln!(s, "CELLS {} {}", drawn.len(), 5 * drawn.len());
    for c in &drawn {
        let _ = writeln!(s, "4 {} {} {} {}", c[0], c[1], c[2], c[3]);
    }
    let _ = writeln!(s, "CELL_TYPES {}", drawn.len());
    for _ in &drawn {
        s.push_str("10\n");
    }
    let _ = writeln!(
        s,
        "POINT_DATA {}\nSCALARS s double 1\nLOOKUP_TABLE default",
        m.points.len()
    );
    let zeros = vec![0.0; m.points.len()];
    for v in prep.scalar.as_deref().unwrap_or(&zeros) {
        let _ = writeln!(s, "{v}");
    }
    s
}

/// The Python that runs the peer: `CELLPROJ_PYTHON` if set, else the virtual
/// environment that tools/setup.sh makes (`CELLPROJ_VTK_VENV`, default
/// /var/tmp/cellproj-vtk) where it exists, else `python3` on the PATH.
fn python() -> std::ffi::OsString {
    if let Some(p) = std::env::var_os("CELLPROJ_PYTHON") {
        return p;
    }
    let venv = std::env::var_os("CELLPROJ_VTK_VENV")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| "/var/tmp/cellproj-vtk".into());
    let p = venv.join("bin").join("python3");
    if p.exists() {
        p.into_os_string()
    } else {
        "python3".into()
    }
}

/// Times the peer on `prep` at `scene`'s size: `frames` turning cameras after
/// `warmup`. An error says what is missing (Python, `vtk`, a display).
pub fn run_vtk(scene: &Scene, prep: &Prepared, warmup: usize, frames: usize) -> Result<PeerRun> {
    let dir = Scratch::new()?;
    let io = |e: std::io::Error| Error::Device(format!("peer vtk: {e}"));
    let mesh = dir.path().join("mesh.vtk");
    std::fs::write(&mesh, vtk_text(prep)).map_err(io)?;
    let script = dir.path().join("peer_vtk.py");
    std::fs::write(&script, SCRIPT).map_err(io)?;
    let bounds = prep.mesh.bounds();
    let cameras: Vec<serde_json::Value> = (0..frames)
        .map(|k| {
            let c = turning_camera(bounds, k, frames);
            let h = match c.projection {
                crate::camera::Projection::Ortho { height } => height,
                crate::camera::Projection::Perspective { .. } => 1.0,
            };
            serde_json::json!({"eye": c.eye, "target": c.target, "up": c.up, "ortho_height": h})
        })
        .collect();
    let tf: Vec<[f64; 5]> = prep
        .tf
        .points
        .iter()
        .map(|(s, c)| [*s, c[0], c[1], c[2], c[3]])
        .collect();
    let job = serde_json::json!({
        "mesh": mesh, "scalar": "s", "size": [scene.width, scene.height],
        "warmup": warmup.max(1), "density": scene.density, "tf": tf, "cameras": cameras,
    });
    let job_path = dir.path().join("job.json");
    std::fs::write(&job_path, job.to_string()).map_err(io)?;
    let out = Command::new(python())
        .arg(&script)
        .arg(&job_path)
        .output()
        .map_err(|e| {
            Error::Device(format!(
                "peer vtk: python3 did not run ({e}); install Python 3 and `pip install vtk`"
            ))
        })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.lines().last().unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(line).map_err(|_| {
        let err = String::from_utf8_lossy(&out.stderr);
        let last = err.lines().last().unwrap_or("no output");
        Error::Device(format!(
            "peer vtk: the script failed ({last}); it needs `pip install vtk` (older VTK wheels also an X display: DISPLAY, e.g. Xvfb)"
        ))
    })?;
    if let Some(e) = v.get("error").and_then(|e| e.as_str()) {
        return Err(Error::Device(format!("peer vtk: {e}")));
    }
    let ms: Vec<f64> = v["ms"]
        .as_array()
        .map(|a| a.iter().filter_map(|x| x.as_f64()).collect())
        .unwrap_or_default();
    if ms.is_empty() {
        return Err(Error::Device("peer vtk: no frame timed".into()));
    }
    // A peer that drew nothing is not a fast peer.
    let lit = v["lit"].as_u64().unwrap_or(0);
    if lit == 0 {
        return Err(Error::Device(format!(
            "peer vtk: VTK drew nothing (0 lit pixels of {}×{} in its last frame; renderer {})",
            scene.width,
            scene.height,
            v["renderer"].as_str().unwrap_or("?")
        )));
    }
    Ok(PeerRun {
        device: format!(
            "{} ({})",
            v["renderer"].as_str().unwrap_or("?"),
            v["version"].as_str().unwrap_or("")
        ),
        cells: v["cells"].as_u64().unwrap_or(0) as usize,
        ms,
        lit,
    })
}
