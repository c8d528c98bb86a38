//! What every reader parses with: the bounded file read, and the cursor. The cursor
//! knows the file name, the byte offset and the line, so every error can name the
//! place; it checks each count against the bytes actually left before anything is
//! sized by it. It imports no reader.

use super::TetMesh;
use crate::error::{Error, Location, Result};
use std::path::Path;

/// The largest input file read (64 GiB): a size the machine could not hold is
/// refused before it is read.
pub const MAX_INPUT_BYTES: u64 = 64 << 30;

/// An input file's bytes, mapped from the file rather than copied into the
/// process (an empty file has none to map). A reader's [`Cursor`] over it
/// hands the pages it has passed back to the system as it goes
/// ([`Input::release`]), so the file is never resident whole beside the mesh
/// built from it: a reader holds about [`RELEASE_EVERY`] of it at a time.
///
/// As with any mapped file, a file truncated by another program while it is
/// read ends the process (SIGBUS): inputs are read, not written, while a
/// command runs.
pub struct Input {
    map: Option<memmap2::Mmap>,
}

impl std::ops::Deref for Input {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        self.map.as_deref().unwrap_or(&[])
    }
}

/// How far a cursor goes before it hands the pages behind it back (bytes).
pub const RELEASE_EVERY: usize = 8 << 20;

/// The alignment of what is handed back: a multiple of every page size
/// (4 KiB to 64 KiB).
const RELEASE_ALIGN: usize = 64 << 10;

impl Input {
    /// Hands back the pages wholly inside `range`: the process no longer
    /// holds them; touched again, they are read from the file again.
    pub fn release(&self, range: std::ops::Range<usize>) {
        let Some(map) = &self.map else { return };
        let start = range.start.next_multiple_of(RELEASE_ALIGN);
        let end = range.end.min(map.len()) / RELEASE_ALIGN * RELEASE_ALIGN;
        if end > start {
            // SAFETY: the map is private and read-only, so its pages are the
            // file's: dropping them loses nothing (they are read again if
            // touched). A failure only leaves them held.
            let _ = unsafe {
                map.unchecked_advise_range(memmap2::UncheckedAdvice::DontNeed, start, end - start)
            };
        }
    }
}

/// Opens an input file: a regular file only (a directory, a pipe or a device
/// such as /dev/zero is refused up front, never read or waited on), of at most
/// [`MAX_INPUT_BYTES`]; its bytes are the file's, mapped, never more.
pub fn read_file(path: &Path) -> Result<Input> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    let ft = meta.file_type();
    if !ft.is_file() {
        let what = if ft.is_dir() {
            "a directory"
        } else {
            "not a regular file (a pipe, socket or device)"
        };
        return Err(Error::input(
            path,
            Location::Whole,
            format!("{what}; give a file"),
        ));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(Error::input(
            path,
            Location::Whole,
            format!(
                "{} bytes, more than the {} GiB an input may have",
                meta.len(),
                MAX_INPUT_BYTES >> 30
            ),
        ));
    }
    if meta.len() == 0 {
        return Ok(Input { map: None });
    }
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    // SAFETY: a private, read-only map of a regular file (see `Input` for a
    // file truncated meanwhile).
    let map = unsafe { memmap2::MmapOptions::new().map(&f) }.map_err(|e| Error::io(path, e))?;
    let _ = map.advise(memmap2::Advice::Sequential);
    Ok(Input { map: Some(map) })
}

/// Reads a text input file (scene, TF) with [`read_file`]'s checks.
pub fn read_text(path: &Path) -> Result<String> {
    String::from_utf8(read_file(path)?.to_vec()).map_err(|e| {
        Error::input(
            path,
            Location::Byte(e.utf8_error().valid_up_to() as u64),
            "not UTF-8 text",
        )
    })
}

/// Builds the mesh and turns structural mesh errors into errors naming the file.
pub fn finish_mesh(
    path: &Path,
    points: Vec<glam::DVec3>,
    tets: Vec<[u32; 4]>,
    scalars: Vec<super::ScalarField>,
) -> Result<TetMesh> {
    TetMesh::new(&path.display().to_string(), points, tets, scalars)
}

/// A position in a file being parsed: bytes, offset, line. Over an [`Input`],
/// it hands the pages it has passed back as it goes (readers only go forward).
pub struct Cursor<'a> {
    pub data: &'a [u8],
    pub pos: usize,
    pub line: usize,
    pub file: &'a Path,
    input: Option<&'a Input>,
    /// Where the pages handed back end.
    released: usize,
    /// The byte that starts a comment running to the end of its line, read
    /// as white space (`#` in TetGen's files).
    comment: Option<u8>,
}

impl<'a> Cursor<'a> {
    /// A cursor over bytes in memory.
    pub fn new(file: &'a Path, data: &'a [u8]) -> Self {
        Cursor {
            data,
            pos: 0,
            line: 1,
            file,
            input: None,
            released: 0,
            comment: None,
        }
    }

    /// The same cursor reading `byte` to the end of its line as white space.
    pub fn with_comments(self, byte: u8) -> Self {
        Cursor {
            comment: Some(byte),
            ..self
        }
    }

    /// A cursor over a file's mapped bytes, handing back what it has passed.
    pub fn over(file: &'a Path, input: &'a Input) -> Self {
        Cursor {
            input: Some(input),
            ..Cursor::new(file, input)
        }
    }

    /// Hands the pages behind the cursor back, every [`RELEASE_EVERY`] bytes.
    #[inline]
    fn passed(&mut self) {
        if self.pos - self.released >= RELEASE_EVERY {
            if let Some(input) = self.input {
                input.release(self.released..self.pos);
            }
            self.released = self.pos;
        }
    }

    pub fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    pub fn at_end(&self) -> bool {
        self.pos >= self.data.len()
    }

    /// An error at the current line (text formats).
    pub fn err_line(&self, msg: impl Into<String>) -> Error {
        Error::input(self.file, Location::Line(self.line), msg)
    }

    /// An error at the current byte offset (binary data).
    pub fn err_byte(&self, msg: impl Into<String>) -> Error {
        Error::input(self.file, Location::Byte(self.pos as u64), msg)
    }

    pub fn skip_space(&mut self) {
        while self.pos < self.data.len() {
            if self.pos.is_multiple_of(RELEASE_ALIGN) {
                self.passed(); // a long run of space hands back as it goes
            }
            match self.data[self.pos] {
                b'\n' => {
                    self.line += 1;
                    self.pos += 1;
                }
                b' ' | b'\t' | b'\r' => self.pos += 1,
                b if Some(b) == self.comment => {
                    while self.pos < self.data.len() && self.data[self.pos] != b'\n' {
                        self.pos += 1;
                        if self.pos.is_multiple_of(RELEASE_ALIGN) {
                            self.passed();
                        }
                    }
                }
                _ => break,
            }
        }
        self.passed();
    }

    /// Next whitespace-separated token, or `None` at the end of the file.
    pub fn token(&mut self) -> Option<&'a str> {
        self.skip_space();
        let start = self.pos;
        while self.pos < self.data.len()
            && !self.data[self.pos].is_ascii_whitespace()
            && Some(self.data[self.pos]) != self.comment
        {
            self.pos += 1;
        }
        if start == self.pos {
            return None;
        }
        std::str::from_utf8(&self.data[start..self.pos])
            .ok()
            .or(Some("\u{fffd}"))
    }

    pub fn expect_token(&mut self, what: &str) -> Result<&'a str> {
        match self.token() {
            Some(t) => Ok(t),
            None => Err(self.err_line(format!("unexpected end of file, expected {what}"))),
        }
    }

    pub fn expect_usize(&mut self, what: &str) -> Result<usize> {
        let t = self.expect_token(what)?;
        t.parse::<usize>().map_err(|_| {
            self.err_line(format!(
                "expected {what} (a non-negative integer), found '{t}'"
            ))
        })
    }

    pub fn expect_i64(&mut self, what: &str) -> Result<i64> {
        let t = self.expect_token(what)?;
        t.parse::<i64>()
            .map_err(|_| self.err_line(format!("expected {what} (an integer), found '{t}'")))
    }

    pub fn expect_f64(&mut self, what: &str) -> Result<f64> {
        let t = self.expect_token(what)?;
        parse_f64(t)
            .ok_or_else(|| self.err_line(format!("expected {what} (a number), found '{t}'")))
    }

    /// The rest of the current line (without the newline), advancing past it.
    pub fn rest_of_line(&mut self) -> &'a str {
        self.passed();
        let start = self.pos;
        while self.pos < self.data.len() && self.data[self.pos] != b'\n' {
            self.pos += 1;
        }
        let s = std::str::from_utf8(&self.data[start..self.pos]).unwrap_or("");
        if self.pos < self.data.len() {
            self.pos += 1;
            self.line += 1;
        }
        s.trim_end_matches('\r')
    }

    /// Skips to just after the next newline (binary blocks follow their header line).
    pub fn skip_line_end(&mut self) {
        self.rest_of_line();
    }

    /// Checks that `count` items of `size` bytes fit in what is left.
    pub fn need(&self, count: usize, size: usize, what: &str) -> Result<()> {
        match count.checked_mul(size) {
            Some(n) if n <= self.remaining() => Ok(()),
            _ => Err(self.err_byte(format!(
                "truncated: {what} needs {count} × {size} bytes, only {} left",
                self.remaining()
            ))),
        }
    }

    pub fn bytes(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        self.passed();
        self.need(n, 1, what)?;
        let s = &self.data[self.pos..self.pos + n];
        // Binary blocks may contain newlines; keep the line count honest.
        self.line += s.iter().filter(|&&b| b == b'\n').count();
        self.pos += n;
        Ok(s)
    }

    pub fn u32_at(&mut self, big_endian: bool, what: &str) -> Result<u32> {
        let b: [u8; 4] = self.bytes(4, what)?.try_into().unwrap_or([0; 4]);
        Ok(if big_endian {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        })
    }

    pub fn i32_at(&mut self, big_endian: bool, what: &str) -> Result<i32> {
        Ok(self.u32_at(big_endian, what)? as i32)
    }

    pub fn u64_at(&mut self, big_endian: bool, what: &str) -> Result<u64> {
        let b: [u8; 8] = self.bytes(8, what)?.try_into().unwrap_or([0; 8]);
        Ok(if big_endian {
            u64::from_be_bytes(b)
        } else {
            u64::from_le_bytes(b)
        })
    }

    pub fn f32_at(&mut self, big_endian: bool, what: &str) -> Result<f32> {
        Ok(f32::from_bits(self.u32_at(big_endian, what)?))
    }

    pub fn f64_at(&mut self, big_endian: bool, what: &str) -> Result<f64> {
        Ok(f64::from_bits(self.u64_at(big_endian, what)?))
    }
}

/// Parses a number as written by Fortran/C programs (`1.5`, `1e3`, `1.5D+02`, `nan`).
pub fn parse_f64(t: &str) -> Option<f64> {
    t.parse::<f64>()
        .ok()
        .or_else(|| t.replace(['D', 'd'], "e").parse::<f64>().ok())
}

/// Checks that a count read from a file is at most what the remaining bytes can
/// hold at `min_bytes` each (ASCII: at least 2 bytes a number, "0 ").
pub fn plausible_count(c: &Cursor, count: usize, min_bytes: usize, what: &str) -> Result<()> {
    if count.saturating_mul(min_bytes) > c.remaining() + min_bytes {
        return Err(c.err_line(format!(
            "{what} count {count} is larger than the rest of the file can hold ({} bytes left)",
            c.remaining()
        )));
    }
    Ok(())
}

/// Checks a vertex index against the number of points; names the cell on failure.
pub fn check_index(file: &Path, cell: usize, v: i64, npoints: usize) -> Result<u32> {
    if v < 0 || v as u64 >= npoints as u64 {
        return Err(Error::input(
            file,
            Location::Cell(cell),
            format!("vertex index {v} out of range (file has {npoints} points)"),
        ));
    }
    Ok(v as u32)
}
