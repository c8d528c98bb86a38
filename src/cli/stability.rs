//! `cellproj stability`: the extremes suite, printed, or written into docs/stability.md.

use super::{with_progress, write_text};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct StabilityArgs {
    /// Only these cases (comma-separated; default: all).
    #[arg(long, value_delimiter = ',')]
    pub cases: Vec<String>,
    /// Write the table and the case list into FILE's generated part (between its
    /// markers), e.g. docs/stability.md.
    #[arg(long, value_name = "FILE")]
    pub update: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

pub fn stability(a: &StabilityArgs) -> Result<()> {
    use cellproj::stability;
    // The file is checked before the suite runs: a bad one would lose it.
    let doc = match &a.update {
        Some(f) => Some(
            std::fs::read_to_string(f)
                .map_err(|e| cellproj::Error::io(f, e))
                .and_then(|d| stability::updated(f, &d, "").map(|_| d))?,
        ),
        None => None,
    };
    let suite = with_progress(|p| stability::run(&a.cases, p))?;
    let md = stability::markdown(&suite);
    if let (Some(f), Some(doc)) = (&a.update, doc) {
        let generated = format!("{md}\nThe cases:\n\n{}", stability::case_list());
        write_text(f, &stability::updated(f, &doc, &generated)?)?;
        eprintln!("wrote the table into {}", f.display());
    }
    if a.json {
        eprintln!("{md}");
        println!("{}", serde_json::to_string(&suite)?);
    } else {
        println!("{md}");
    }
    Ok(())
}
