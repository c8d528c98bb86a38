//! Typed errors of the library. `main.rs` maps them to exit codes:
//! bad input / bad arguments → 2, everything else (device, I/O of outputs) → 1.

use std::path::{Path, PathBuf};
use thiserror::Error;

/// Where in a file something went wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    Line(usize),
    Byte(u64),
    Point(usize),
    Cell(usize),
    Whole,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Location::Line(l) => write!(f, "line {l}"),
            Location::Byte(b) => write!(f, "byte {b}"),
            Location::Point(p) => write!(f, "point {p}"),
            Location::Cell(c) => write!(f, "cell {c}"),
            Location::Whole => write!(f, "file"),
        }
    }
}

#[derive(Debug, Error)]
pub enum Error {
    /// A malformed, truncated or inconsistent input file.
    #[error("{}: {location}: {message}", file.display())]
    Input {
        file: PathBuf,
        location: Location,
        message: String,
    },
    /// A mesh that is structurally invalid (not tied to a file position).
    #[error("{source_name}: {location}: {message}")]
    Mesh {
        source_name: String,
        location: Location,
        message: String,
    },
    /// Bad command-line arguments or scene settings.
    #[error("{0}")]
    Usage(String),
    /// Reading or writing a file failed at the OS level.
    #[error("{}: {err}", path.display())]
    Io { path: PathBuf, err: std::io::Error },
    /// The Vulkan device or driver failed.
    #[error("device: {0}")]
    Device(String),
    /// A request that does not fit one of the device's limits: `gpu/` names the
    /// Vulkan limit; `render/` adds the sentence a user can act on.
    #[error("{}{}", .0, .1.as_deref().map(|a| format!("; {a}")).unwrap_or_default())]
    Limit(Limit, Option<String>),
}

/// Which device limit a request exceeds, what was asked and what is available.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Limit {
    /// What asked (a buffer's name, "image size", …).
    pub what: String,
    /// The Vulkan limit or capability, e.g. `maxStorageBufferRange`.
    pub limit: &'static str,
    pub asked: u64,
    pub available: u64,
}

impl std::fmt::Display for Limit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} needs {} but this device's {} is {}",
            self.what, self.asked, self.limit, self.available
        )
    }
}

/// A number as a message shows it: as Rust prints it where that is short, in
/// scientific notation where it is not (1e308 is `1e308`, not 309 digits).
pub fn short(x: f64) -> String {
    let plain = format!("{x}");
    if plain.len() <= 12 {
        plain
    } else {
        format!("{x:e}")
    }
}

impl Error {
    pub fn input(file: &Path, location: Location, message: impl Into<String>) -> Self {
        Error::Input {
            file: file.to_path_buf(),
            location,
            message: message.into(),
        }
    }
    pub fn usage(message: impl Into<String>) -> Self {
        Error::Usage(message.into())
    }
    /// A device-limit error (from `gpu/`), without advice yet.
    pub fn limit(what: impl Into<String>, limit: &'static str, asked: u64, available: u64) -> Self {
        Error::Limit(
            Limit {
                what: what.into(),
                limit,
                asked,
                available,
            },
            None,
        )
    }
    /// Adds the user's sentence (which flag to change) to a limit error; other
    /// errors pass unchanged.
    pub fn advise(self, advice: impl FnOnce(&Limit) -> Option<String>) -> Self {
        match self {
            Error::Limit(l, None) => {
                let a = advice(&l);
                Error::Limit(l, a)
            }
            e => e,
        }
    }
    /// Whether the device (not the input) could not run a configuration: the
    /// benchmark records such a configuration's row and goes on.
    pub fn is_device_limit(&self) -> bool {
        matches!(self, Error::Limit(..) | Error::Device(_))
    }
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            err: source,
        }
    }
    /// Exit status per GUIDE.md §7: 2 for bad input or arguments — a file that
    /// cannot be read or written is the user's to fix, whatever the OS said —
    /// and 1 for the device.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } | Error::Mesh { .. } | Error::Usage(_) | Error::Io { .. } => 2,
            // A limit the user's choice ran into, with the flag to change: theirs.
            Error::Limit(_, Some(_)) => 2,
            Error::Device(_) | Error::Limit(_, None) => 1,
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes_follow_the_guide() {
        let l = Error::limit("image width", "maxFramebufferWidth", 9000, 8192);
        assert_eq!(l.exit_code(), 1, "a bare device limit is the device's");
        let advised = l.advise(|_| Some("use a smaller --size".into()));
        assert_eq!(
            advised.exit_code(),
            2,
            "with the flag to change it is the user's"
        );
        assert!(advised
            .to_string()
            .contains("maxFramebufferWidth is 8192; use a smaller --size"));
        assert_eq!(Error::Device("lost".into()).exit_code(), 1);
        let io = Error::io(Path::new("/dev/full"), std::io::Error::other("no space"));
        assert_eq!(io.exit_code(), 2);
        assert_eq!(Error::usage("x").exit_code(), 2);
    }
}
