//! The peer in the same run: VTK's projected-tetrahedra mapper
//! (`vtkProjectedTetrahedraMapper`: a CPU centroid sort every frame, the cells
//! projected on OpenGL), timed by tools/peer_vtk.py on the mesh the bench draws,
//! at its size, with its turning cameras. Python and the `vtk` package are
//! optional: without them the row says so.

use super::frames::{frame_cameras, turning_camera, Frames};
use super::repeat;
use super::row::{failed_row, row, BenchRow};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::gpu::MemoryKind;
use crate::render::Prepared;
use crate::render::{self, PathStats};
use crate::scene::Scene;
use crate::scratch::Scratch;
use std::io::{BufRead, BufReader, Write as _};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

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

/// The prepared mesh as VTK's legacy ASCII unstructured grid (the drawn tets and
/// the scalar `s`).
fn vtk_text(prep: &Prepared) -> String {
    let m = &prep.mesh;
    let drawn: Vec<[u32; 4]> = m
        .tets
        .iter()
        .enumerate()
        .filter(|(t, _)| !m.degenerate[*t])
        .map(|(_, c)| *c)
        .collect();
    let zeros = vec![0.0; m.points.len()];
    let values = prep.scalar.as_deref().unwrap_or(&zeros);
    crate::mesh::vtk::ascii_text("cellproj bench peer", &m.points, &drawn, ("s", values))
}

/// The virtual environment tools/setup.sh installs VTK into
/// (`CELLPROJ_VTK_VENV`, default /var/tmp/cellproj-vtk).
fn venv() -> std::path::PathBuf {
    std::env::var_os("CELLPROJ_VTK_VENV")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| "/var/tmp/cellproj-vtk".into())
}

/// The longest wait for tools/setup.sh's background install of VTK.
const INSTALL_WAIT: std::time::Duration = std::time::Duration::from_secs(900);

/// Waits while tools/setup.sh installs VTK in the background (its marker,
/// `VENV.installing`, names a live process whose command line is the
/// installer's, `vtk-install`), saying so once; returns at once when no
/// install runs.
fn await_vtk_install() -> Result<()> {
    let v = venv();
    let marker = std::path::PathBuf::from(format!("{}.installing", v.display()));
    let running = || {
        std::fs::read_to_string(&marker)
            .ok()
            .and_then(|pid| pid.trim().parse::<u32>().ok())
            .and_then(|pid| std::fs::read(format!("/proc/{pid}/cmdline")).ok())
            .is_some_and(|cmd| cmd.windows(11).any(|w| w == b"vtk-install"))
    };
    let start = std::time::Instant::now();
    let mut said = false;
    while running() {
        if !said {
            eprintln!(
                "peer vtk: waiting for tools/setup.sh's install of VTK into {} (log {}.log)",
                v.display(),
                v.display()
            );
            said = true;
        }
        if start.elapsed() > INSTALL_WAIT {
            return Err(Error::Device(format!(
                "peer vtk: tools/setup.sh's install of VTK into {} has run {} s; see {}.log",
                v.display(),
                INSTALL_WAIT.as_secs(),
                v.display()
            )));
        }
        std::thread::sleep(std::time::Duration::from_millis(250));
    }
    Ok(())
}

/// The Python that runs the peer: `CELLPROJ_PYTHON` if set, else the virtual
/// environment that tools/setup.sh makes ([`venv`]) where it exists, else
/// `python3` on the PATH.
fn python() -> std::ffi::OsString {
    if let Some(p) = std::env::var_os("CELLPROJ_PYTHON") {
        return p;
    }
    let p = venv().join("bin").join("python3");
    if p.exists() {
        p.into_os_string()
    } else {
        "python3".into()
    }
}

/// The peer's process, between frames: a frame is drawn when asked, so its
/// frames can take their turn among the bench's paths (`--interleave`).
pub struct Peer {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    size: (usize, usize),
    /// Holds the mesh, the job and the script's error output.
    dir: Scratch,
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A camera as the script takes it.
fn camera_json(c: &Camera) -> serde_json::Value {
    let h = match c.projection {
        crate::camera::Projection::Ortho { height } => height,
        crate::camera::Projection::Perspective { .. } => 1.0,
    };
    serde_json::json!({"eye": c.eye, "target": c.target, "up": c.up, "ortho_height": h})
}

impl Peer {
    /// Starts the peer on `prep` at `scene`'s size: the mesh written, VTK's
    /// pipeline set up and one untimed frame drawn (its OpenGL context and the
    /// mesh's first upload, which any first frame pays), so that no order of
    /// the bench times it, whatever `--warmup`. An error says what is missing
    /// (Python, `vtk`, a display).
    pub fn start(scene: &Scene, prep: &Prepared) -> Result<Peer> {
        if std::env::var_os("CELLPROJ_PYTHON").is_none() {
            await_vtk_install()?;
        }
        let dir = Scratch::new("peer")
            .map_err(|e| Error::Device(format!("peer vtk: a temporary folder: {e}")))?;
        let io = |e: std::io::Error| Error::Device(format!("peer vtk: {e}"));
        let mesh = dir.path().join("mesh.vtk");
        std::fs::write(&mesh, vtk_text(prep)).map_err(io)?;
        let script = dir.path().join("peer_vtk.py");
        std::fs::write(&script, SCRIPT).map_err(io)?;
        let tf: Vec<[f64; 5]> = prep
            .tf
            .points
            .iter()
            .map(|(s, c)| [*s, c[0], c[1], c[2], c[3]])
            .collect();
        let job = serde_json::json!({
            "mesh": mesh, "scalar": "s", "size": [scene.width, scene.height],
            "density": scene.density, "tf": tf,
        });
        let job_path = dir.path().join("job.json");
        std::fs::write(&job_path, job.to_string()).map_err(io)?;
        let errors = std::fs::File::create(dir.path().join("stderr.txt")).map_err(io)?;
        let mut child = Command::new(python())
            .arg(&script)
            .arg(&job_path)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(errors)
            .spawn()
            .map_err(|e| {
                Error::Device(format!(
                    "peer vtk: python3 did not run ({e}); install Python 3 and `pip install vtk`"
                ))
            })?;
        let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
            return Err(Error::Device("peer vtk: no pipes to the script".into()));
        };
        let mut peer = Peer {
            child,
            stdin,
            stdout: BufReader::new(stdout),
            size: (scene.width, scene.height),
            dir,
        };
        peer.answer()?;
        peer.frame(&turning_camera(prep.mesh.bounds(), 0, 1))?;
        Ok(peer)
    }

    /// The script's next line, or what went wrong.
    fn answer(&mut self) -> Result<serde_json::Value> {
        let mut line = String::new();
        let read = self.stdout.read_line(&mut line);
        let v: Option<serde_json::Value> = match read {
            Ok(n) if n > 0 => serde_json::from_str(&line).ok(),
            _ => None,
        };
        let Some(v) = v else {
            let _ = self.child.wait();
            let err =
                std::fs::read_to_string(self.dir.path().join("stderr.txt")).unwrap_or_default();
            let last = err.lines().last().unwrap_or("no output");
            return Err(Error::Device(format!(
                "peer vtk: the script failed ({last}); it needs `pip install vtk` (older VTK wheels also an X display: DISPLAY, e.g. Xvfb)"
            )));
        };
        if let Some(e) = v.get("error").and_then(|e| e.as_str()) {
            return Err(Error::Device(format!("peer vtk: {e}")));
        }
        Ok(v)
    }

    /// Sends `what` and reads the answer. A script that no longer reads has
    /// ended or is ending: it is stopped, and the answer says why from its
    /// error output.
    fn ask(&mut self, what: serde_json::Value) -> Result<serde_json::Value> {
        if writeln!(self.stdin, "{what}")
            .and_then(|_| self.stdin.flush())
            .is_err()
        {
            let _ = self.child.kill();
        }
        self.answer()
    }

    /// One frame at camera `c`, drawn and finished: its ms, timed by the script.
    pub fn frame(&mut self, c: &Camera) -> Result<f64> {
        let v = self.ask(serde_json::json!({ "camera": camera_json(c) }))?;
        v["ms"]
            .as_f64()
            .ok_or_else(|| Error::Device(format!("peer vtk: a frame without its time ({v})")))
    }

    /// The run's end: the renderer, the cells and the last frame's lit pixels,
    /// with `ms` the timed frames. A peer that drew nothing is an error.
    pub fn finish(mut self, ms: Vec<f64>) -> Result<PeerRun> {
        let v = self.ask(serde_json::json!({ "finish": true }))?;
        if ms.is_empty() {
            return Err(Error::Device("peer vtk: no frame timed".into()));
        }
        // A peer that drew nothing is not a fast peer.
        let lit = v["lit"].as_u64().unwrap_or(0);
        if lit == 0 {
            return Err(Error::Device(format!(
                "peer vtk: VTK drew nothing (0 lit pixels of {}×{} in its last frame; renderer {})",
                self.size.0,
                self.size.1,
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
}

/// Times the peer on `prep` at `scene`'s size on its own: `frames` turning
/// cameras after `warmup`, the bench's cameras.
pub fn run_vtk(scene: &Scene, prep: &Prepared, warmup: usize, frames: usize) -> Result<PeerRun> {
    let mut peer = Peer::start(scene, prep)?;
    let mut ms = Vec::with_capacity(frames);
    for (timed, cam, _) in frame_cameras(prep.mesh.bounds(), warmup, frames) {
        let t = peer.frame(&cam)?;
        if timed {
            ms.push(t);
        }
    }
    peer.finish(ms)
}

/// The peer's row: VTK's projected tetrahedra on the same mesh, size and
/// cameras (its own emission–absorption model), or why it could not run.
/// `interleaved`: its frames took their turn among the paths' (else a block of their own).
pub(crate) fn peer_row(
    scene: &Scene,
    prep: &render::Prepared,
    run: Result<PeerRun>,
    interleaved: bool,
) -> BenchRow {
    let tets = prep.mesh.tets.len() - prep.mesh.report.degenerate;
    match run {
        Ok(p) => {
            let stats = PathStats {
                device: crate::gpu::DeviceInfo {
                    name: p.device.clone(),
                    driver: String::new(),
                    api_version: String::new(),
                    validation: false,
                    device_type: String::new(),
                },
                tets: p.cells.max(1),
                bytes_per_tet: f64::NAN,
                buffer_bytes: 0,
                device_bytes: 0,
                device_local: false,
                memory_flags: String::new(),
                preprocess: Vec::new(),
                notes: Vec::new(),
            };
            let f = Frames {
                draw: p.ms.clone(),
                wall: p.ms,
                ..Default::default()
            };
            let mut x = row(scene, repeat::PEER, MemoryKind::Device, &stats, &f);
            x.hulls = false;
            x.model = "volume (VTK PT)".into();
            x.vertex_memory = "–".into();
            x.preprocess_ms = 0.0;
            x.note = Some(format!(
                "VTK vtkProjectedTetrahedraMapper on {} (frames timed on the CPU: its centroid sort and OpenGL draw, to completion; density {}, no multisampling; {} pixels lit; {})",
                p.device,
                scene.density,
                p.lit,
                if interleaved {
                    "its frames in turn with the paths'"
                } else {
                    "its frames in a block of their own"
                }
            ));
            x
        }
        Err(e) => {
            let why = match e {
                Error::Device(m) => m,
                other => other.to_string(),
            };
            let mut x = failed_row(scene, repeat::PEER, MemoryKind::Device, tets, why);
            x.hulls = false;
            x.model = "volume (VTK PT)".into();
            x
        }
    }
}
