//! `cellproj bench`: its flags and the run, printed and written.

use super::counts::{cells, in_flight, repetitions, timed_frames, warmup_frames};
use super::{with_progress, write_text, PartialOut};
use anyhow::Result;
use cellproj::scene::{Scene, SceneSettings};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub source: cellproj::bench::Source,
    /// The paper's scaling series instead: cube:12 … cube:88 (≈10K … 4.1M tets),
    /// and with --max-cells on to cube:120, cube:150 and cube:180 (35M tets).
    #[arg(long)]
    pub scaling: bool,
    /// With --scaling: its meshes of at most N cells (cube:n has 6·n³; default
    /// 4,088,832, cube:88; 34992000 reaches cube:180).
    #[arg(long, value_name = "N", value_parser = cells, allow_hyphen_values = true)]
    pub max_cells: Option<u64>,
    /// Paths: legacy-f32, legacy-i16, modern, modern-gathered (the fragment stage reads
    /// the planes from memory), modern-vertex-hulls (the hull's corners computed in the
    /// vertex stage, not by the pre-pass), compute, compute-all (every tet in compute, one
    /// invocation each), compute-group (the large tets in compute work groups).
    /// Bound probes, never a default (rows marked "probe": true; shader variants in
    /// glsl/): probe-hull-constant (the modern hull, a constant fragment),
    /// probe-hull-table (the hull with its table fetch alone, no segment),
    /// probe-legacy-3d (the legacy chain with its 3D fetch alone),
    /// probe-compute-no-table (the compute pass without its table fetch).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "legacy-f32,legacy-i16,modern"
    )]
    pub paths: Vec<String>,
    /// Optical models.
    #[arg(long, value_delimiter = ',', default_value = "emission")]
    pub models: Vec<String>,
    /// Image sizes WxH.
    #[arg(long, value_delimiter = ',', default_value = "512x512")]
    pub sizes: Vec<String>,
    /// Timed frames per configuration (medians are over these; 1 to 10000).
    #[arg(long, default_value_t = 10, value_parser = timed_frames)]
    pub frames: usize,
    /// Untimed frames first (0 to 1000).
    #[arg(long, default_value_t = 2, value_parser = warmup_frames)]
    pub warmup: usize,
    /// Where the vertex data lives: device (device-local), host (host-visible), both.
    #[arg(long, default_value = "device")]
    pub vertex_memory: String,
    /// Skip the rasterization-ceiling measurement.
    #[arg(long)]
    pub no_ceiling: bool,
    /// Take the frames of each scene/model/size's paths and ceiling in turn (one
    /// frame of each, then the next), so that their ratios compare the same
    /// seconds of a noisy machine; every configuration of the group is built first.
    #[arg(long)]
    pub interleave: bool,
    /// Run every group N times, interleaved (implies --interleave; 1 to 1000): each row
    /// gives the medians over the repetitions, and each ratio (of the ceiling, of
    /// emission for sorted volume, of the peer) its median with a 95% interval
    /// (`of_ceiling_lo`/`_hi`…; from six repetitions, below which the interval is the
    /// range and `interval_coverage` says how likely it holds the median).
    #[arg(long, default_value_t = 1, value_parser = repetitions, allow_hyphen_values = true)]
    pub repeat: usize,
    /// Split each row's draw into its geometry and the rest: every timed frame is
    /// drawn again with next to no rasterization (a one-pixel scissor; compute
    /// footprints clipped to one pixel), giving geometry_ms and fragment_ms.
    #[arg(long)]
    pub breakdown: bool,
    /// Sort each frame's cells (sorted `volume`) in its own frame, after the
    /// previous draw; by default the CPU sorts them during the previous frame's
    /// draw (frames in flight), and the frame counts only the wait for that sort.
    #[arg(long)]
    pub no_sort_ahead: bool,
    /// Frames recorded and submitted before the oldest is waited for (1 or 2):
    /// 1 waits for each frame before recording the next. A frame's wall time is
    /// the time since the frame before it finished. Configurations taken in turn
    /// (--interleave, --repeat) and --breakdown take one frame at a time: frames
    /// of different configurations in flight together would share their time.
    #[arg(long, value_name = "N", default_value_t = cellproj::gpu::FRAMES_IN_FLIGHT,
          value_parser = in_flight, allow_hyphen_values = true)]
    pub frames_in_flight: usize,
    /// Time a peer in the same run: vtk (VTK's projected-tetrahedra mapper, through
    /// tools/peer_vtk.py; needs Python 3, `pip install vtk` and an X display).
    #[arg(long)]
    pub peer: Option<String>,
    /// Measure where this device's compute path should hand a tet to the raster
    /// pass (every tet in compute against every tet rasterized, on the given meshes
    /// or cube:6 … cube:56, emission, interleaved) and write it to FILE, for
    /// `--split-profile FILE`.
    #[arg(long, value_name = "FILE")]
    pub calibrate_split: Option<PathBuf>,
    /// For each scene, model and size, benchmark the cheapest configuration of the
    /// --paths' paths predicted to meet this relative RMSE against the exact image
    /// (in (0, 1]; as render's --target-error); rows gain predicted_error and chosen.
    #[arg(long, value_name = "E", allow_hyphen_values = true)]
    pub target_error: Option<f64>,
    /// Also write the Markdown table here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Plot tets/s against tets per path (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Plot tets/s against pixels per tet per path (SVG): the compute/raster crossover.
    #[arg(long)]
    pub plot_footprint: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
    #[arg(long)]
    pub csv: bool,
}

pub fn bench(a: &BenchArgs) -> Result<()> {
    use cellproj::bench::{self, BenchPath, BenchSpec};
    use cellproj::gpu::MemoryKind;
    if let Some(f) = &a.calibrate_split {
        writable(f)?;
    }
    let mut scenes = a.source.settings();
    if a.scaling {
        scenes = bench::scaling_series(a.source.scalar.clone(), a.max_cells)?;
    } else if a.max_cells.is_some() {
        return Err(cellproj::Error::usage(
            "--max-cells bounds the --scaling series; give --scaling",
        )
        .into());
    }
    if scenes.is_empty() && a.calibrate_split.is_some() {
        scenes = split_series();
    }
    if scenes.is_empty() {
        scenes.push(SceneSettings::default());
    }
    let memories = match a.vertex_memory.as_str() {
        "device" => vec![MemoryKind::Device],
        "host" => vec![MemoryKind::Host],
        "both" => vec![MemoryKind::Device, MemoryKind::Host],
        other => {
            return Err(cellproj::Error::usage(format!(
                "--vertex-memory '{other}': expected device, host or both"
            ))
            .into())
        }
    };
    let spec = BenchSpec {
        scenes: scenes
            .into_iter()
            .map(Scene::resolve)
            .collect::<cellproj::Result<_>>()?,
        paths: a
            .paths
            .iter()
            .map(|p| BenchPath::parse(p))
            .collect::<cellproj::Result<_>>()?,
        models: a
            .models
            .iter()
            .map(|m| m.parse::<cellproj::optics::Model>())
            .collect::<cellproj::Result<_>>()?,
        sizes: a
            .sizes
            .iter()
            .map(|s| cellproj::scene::parse_size("--sizes", s))
            .collect::<cellproj::Result<_>>()?,
        memories,
        frames: a.frames,
        warmup: a.warmup,
        ceiling: !a.no_ceiling,
        device: a.source.device.clone(),
        peer_vtk: match a.peer.as_deref() {
            None => false,
            Some("vtk") => true,
            Some(other) => {
                return Err(
                    cellproj::Error::usage(format!("--peer '{other}': expected vtk")).into(),
                )
            }
        },
        interleave: a.interleave || a.repeat > 1,
        sort_ahead: !a.no_sort_ahead,
        repeat: a.repeat,
        breakdown: a.breakdown,
        in_flight: a.frames_in_flight,
    };
    let spec = match &a.calibrate_split {
        None => spec,
        Some(_) => BenchSpec {
            paths: bench::split::split_paths()?,
            models: vec![bench::split::SPLIT_MODEL.parse()?],
            ceiling: false,
            interleave: true,
            ..spec
        },
    };
    #[cfg(feature = "mpi")]
    if cellproj::distributed::ranks::launched() {
        return ranked(a, spec);
    }
    let mut partial = PartialOut::new(a.out.as_deref());
    let report = with_progress(|p| run(&spec, a.target_error, p, &mut partial))?;
    print(a, &report)
}

/// Under `mpirun`: every configuration drawn by every rank on its brick and
/// composited (`distributed::bench`); rank 0 prints, a failure once.
#[cfg(feature = "mpi")]
fn ranked(a: &BenchArgs, spec: cellproj::bench::BenchSpec) -> Result<()> {
    let alone = [
        ("--interleave", a.interleave),
        ("--repeat", a.repeat > 1),
        ("--breakdown", a.breakdown),
        ("--peer", a.peer.is_some()),
        ("--calibrate-split", a.calibrate_split.is_some()),
        ("--target-error", a.target_error.is_some()),
        ("--plot-footprint", a.plot_footprint.is_some()),
    ];
    if let Some((flag, _)) = alone.iter().find(|f| f.1) {
        return Err(cellproj::Error::usage(format!(
            "{flag} does not run under mpirun, where bench takes each configuration's frames in a block of their own, one frame at a time (docs/distributed.md); run it as one process"
        ))
        .into());
    }
    if cellproj::distributed::ranks::launcher_rank() != 0 {
        cellproj::progress::hide(true);
    }
    let ranked = with_progress(|p| {
        cellproj::distributed::bench::bench(Ok(spec), p, |e| crate::print_error(e))
    });
    match ranked.result {
        Ok(Some(report)) => print(a, &report),
        Ok(None) => Ok(()),
        Err(e) => Err(crate::Quiet(e.exit_code()).into()),
    }
}

/// The report printed (Markdown, JSON or CSV) and written where asked.
fn print(a: &BenchArgs, report: &cellproj::bench::BenchReport) -> Result<()> {
    use cellproj::bench;
    let md = report.markdown();
    if let Some(file) = &a.calibrate_split {
        let profile = bench::split::split_profile(report)?;
        profile.write(file)?;
        eprintln!(
            "wrote the split measured on this device to {}: --compute-max-px {} ({})",
            file.display(),
            profile.compute_max_px,
            profile.how
        );
    }
    if let Some(p) = &a.out {
        write_text(p, &md)?;
    }
    if let Some(p) = &a.plot {
        report.plot(p)?;
    }
    if let Some(p) = &a.plot_footprint {
        report.plot_footprint(p)?;
    }
    if a.json {
        eprintln!("{md}");
        println!("{}", serde_json::to_string(report)?);
    } else if a.csv {
        eprintln!("{md}");
        print!("{}", report.csv());
    } else {
        println!("{md}");
    }
    Ok(())
}

/// The run: `spec` as it is, or the configuration `--target-error` chooses.
fn run(
    spec: &cellproj::bench::BenchSpec,
    target_error: Option<f64>,
    progress: &mut dyn FnMut(usize, usize, &str),
    partial: &mut PartialOut,
) -> cellproj::Result<cellproj::bench::BenchReport> {
    let partial = |so_far: &cellproj::bench::BenchReport| partial.write(|| so_far.markdown());
    match target_error {
        Some(e) => {
            cellproj::dial::bench(spec, cellproj::scene::target_error(e)?, progress, partial)
        }
        None => cellproj::bench::run_reporting(spec, progress, partial),
    }
}

/// `--calibrate-split FILE` checked before the run: a file that cannot be
/// written would lose it.
fn writable(f: &std::path::Path) -> cellproj::Result<()> {
    let folder = f.parent().filter(|p| !p.as_os_str().is_empty());
    let why = if f.is_dir() {
        "a directory, not a file"
    } else if folder.is_some_and(|p| !p.is_dir()) {
        "its folder does not exist"
    } else {
        return Ok(());
    };
    Err(cellproj::Error::usage(format!(
        "--calibrate-split '{}': {why}",
        f.display()
    )))
}

/// The calibration's meshes when none are given (`bench::split::SPLIT_SERIES`).
fn split_series() -> Vec<SceneSettings> {
    cellproj::bench::split::SPLIT_SERIES
        .iter()
        .map(|s| SceneSettings {
            synthetic: Some(s.to_string()),
            ..Default::default()
        })
        .collect()
}
