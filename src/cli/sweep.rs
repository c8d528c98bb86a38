//! `cellproj sweep`: its flags and the grid, printed and written.

use super::counts::{timed_frames, warmup_frames};
use super::{with_progress, write_text, PartialOut};
use anyhow::Result;
use cellproj::scene::{parse2, Scene};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub source: cellproj::bench::Source,
    /// Optical model.
    #[arg(long, default_value = "emission")]
    pub model: String,
    /// Image size WxH.
    #[arg(long, default_value = "256x256")]
    pub size: String,
    /// Default camera turned by AZ,EL degrees (the compared view).
    #[arg(long, allow_hyphen_values = true, value_parser = parse2, default_value = "30,25")]
    pub view: [f64; 2],
    /// Timed frames per configuration (1 to 10000).
    #[arg(long, default_value_t = 5, value_parser = timed_frames)]
    pub frames: usize,
    /// Untimed frames first (0 to 1000).
    #[arg(long, default_value_t = 1, value_parser = warmup_frames)]
    pub warmup: usize,
    /// Write CSV here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the Markdown table here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Plot error against tets/s with the Pareto front (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

pub fn sweep(a: &SweepArgs) -> Result<()> {
    use cellproj::bench::sweep;
    let mut scenes = a.source.settings();
    if scenes.len() > 1 {
        return Err(cellproj::Error::usage(
            "sweep takes one scene (one --synthetic or one --mesh)",
        )
        .into());
    }
    let mut base = scenes.pop().unwrap_or_default();
    base.model = Some(a.model.clone());
    base.size = Some(a.size.clone());
    base.view = Some(a.view);
    let base = Scene::resolve(base)?;
    let grid = sweep::grid_for(base.model);
    let mut partial = PartialOut::new(a.out.as_deref());
    let report = with_progress(|p| {
        sweep::run_reporting(&base, &grid, a.frames, a.warmup, p, |so_far| {
            partial.write(|| so_far.markdown())
        })
    })?;
    let md = report.markdown();
    if let Some(p) = &a.out {
        write_text(p, &md)?;
    }
    if let Some(p) = &a.csv {
        write_text(p, &report.csv())?;
    }
    if let Some(p) = &a.plot {
        report.plot(p)?;
    }
    if a.json {
        eprintln!("{md}");
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{md}");
    }
    Ok(())
}
