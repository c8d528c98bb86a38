//! The subcommands' flags and runs that are more than a call and a print:
//! `bench`, `sweep` and `stability` (main.rs keeps the rest).

pub mod bench;
pub mod counts;
pub mod stability;
pub mod sweep;

/// Runs `f` with a progress callback `(done, total, label)` drawn as a bar on stderr.
pub fn with_progress<T>(f: impl FnOnce(&mut dyn FnMut(usize, usize, &str)) -> T) -> T {
    let bar = cellproj::progress::bar(0, "{bar:30} {pos}/{len} {msg}");
    let out = f(&mut |done, total, label| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(label.to_string());
    });
    bar.finish_and_clear();
    out
}

pub fn write_text(path: &std::path::Path, text: &str) -> cellproj::Result<()> {
    std::fs::write(path, text).map_err(|e| cellproj::Error::io(path, e))
}

/// `--out` while a long run goes on: each report so far, marked partial, so
/// that a run stopped early (a time limit, Ctrl-C) keeps what it measured.
/// Each is written beside the file and renamed over it, so a run stopped
/// mid-write leaves the last whole one; only a regular file (or a new one) is
/// written so, never a device or a pipe. The partial copies are a courtesy: the
/// first that cannot be written ends them, and the final report's own write
/// says what is wrong with the file, if anything.
pub struct PartialOut<'a> {
    path: Option<&'a std::path::Path>,
}

impl<'a> PartialOut<'a> {
    pub fn new(path: Option<&'a std::path::Path>) -> Self {
        let path = path.filter(|p| std::fs::metadata(p).map_or(true, |m| m.is_file()));
        PartialOut { path }
    }
    pub fn write(&mut self, markdown: impl FnOnce() -> String) {
        let Some(path) = self.path else {
            return;
        };
        let md = format!("{}\n\n{}", cellproj::bench::PARTIAL, markdown());
        let mut beside = path.as_os_str().to_owned();
        beside.push(".partial");
        let beside = std::path::PathBuf::from(beside);
        if std::fs::write(&beside, &md)
            .and_then(|()| std::fs::rename(&beside, path))
            .is_err()
        {
            let _ = std::fs::remove_file(&beside);
            self.path = None;
        }
    }
}
