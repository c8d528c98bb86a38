//! Images of linear values (GUIDE.md §4): `H × W` RGBA f32, row 0 at the top.
//! `.npy` (`<f4`, shape `(H, W, 4)`, C order) through `npyz`; 32-bit float
//! OpenEXR through `exr`; PNG through `png`.

use crate::error::{Error, Location, Result};
use crate::optics::Model;
use std::io::BufWriter;
use std::path::Path;

#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    /// Row-major, row 0 at the top.
    pub data: Vec<[f32; 4]>,
}

impl Image {
    pub fn new(width: usize, height: usize, fill: [f32; 4]) -> Image {
        Image {
            width,
            height,
            data: vec![fill; width * height],
        }
    }

    pub fn at(&self, i: usize, j: usize) -> [f32; 4] {
        self.data[j * self.width + i]
    }

    pub fn channel(&self, c: usize) -> Vec<f32> {
        self.data.iter().map(|p| p[c]).collect()
    }

    /// Writes the linear values by the file's extension: `.exr` (32-bit float
    /// RGBA OpenEXR, which image tools and ParaView read), else `.npy`.
    pub fn write_raw(&self, path: &Path) -> Result<()> {
        if is_exr(path) {
            self.write_exr(path)
        } else {
            self.write_npy(path)
        }
    }

    /// Reads linear values by the file's extension: `.exr`, else `.npy`.
    pub fn read_raw(path: &Path) -> Result<Image> {
        if is_exr(path) {
            Image::read_exr(path)
        } else {
            Image::read_npy(path)
        }
    }

    /// 32-bit float RGBA OpenEXR, row 0 at the top (EXR's own convention).
    pub fn write_exr(&self, path: &Path) -> Result<()> {
        if let Ok(m) = std::fs::metadata(path) {
            if m.is_dir() {
                return Err(Error::io(path, std::io::Error::other("is a directory")));
            }
        }
        exr::prelude::write_rgba_file(path, self.width, self.height, |x, y| {
            let p = self.data[y * self.width + x];
            (p[0], p[1], p[2], p[3])
        })
        .map_err(|e| Error::io(path, std::io::Error::other(e.to_string())))
    }

    /// Reads the first RGBA layer of an OpenEXR file (any sample type, as f32;
    /// a missing alpha reads as 1). Its size is checked before pixels are allocated.
    pub fn read_exr(path: &Path) -> Result<Image> {
        use exr::prelude::{read, ReadChannels, ReadLayers};
        let bytes = crate::mesh::cursor::read_file(path)?;
        let bad = |m: String| Error::input(path, Location::Whole, m);
        let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(&bytes[..]), false)
            .map_err(|e| bad(format!("not an OpenEXR file: {e}")))?;
        check_exr_claims(path, &meta, bytes.len() as u64)?;
        let img = read::read()
            .no_deep_data()
            .largest_resolution_level()
            .rgba_channels(
                |res, _| Image::new(res.0, res.1, [0.0, 0.0, 0.0, 1.0]),
                |img: &mut Image, pos, (r, g, b, a): (f32, f32, f32, f32)| {
                    let w = img.width;
                    img.data[pos.1 * w + pos.0] = [r, g, b, a];
                },
            )
            .first_valid_layer()
            .all_attributes()
            .from_buffered(std::io::Cursor::new(&bytes[..]))
            .map_err(|e| bad(format!("OpenEXR: {e}")))?;
        Ok(img.layer_data.channel_data.pixels)
    }

    pub fn write_npy(&self, path: &Path) -> Result<()> {
        let f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
        use npyz::WriterBuilder;
        let mut w = npyz::WriteOptions::<f32>::new()
            .default_dtype()
            .shape(&[self.height as u64, self.width as u64, 4])
            .writer(BufWriter::new(f))
            .begin_nd()
            .map_err(|e| Error::io(path, e))?;
        for p in &self.data {
            for &v in p {
                w.push(&v).map_err(|e| Error::io(path, e))?;
            }
        }
        w.finish().map_err(|e| Error::io(path, e))
    }

    /// Reads an `.npy` of shape `(H, W, 4)` (or `(H, W)`, as the R channel), `<f4` or `<f8`.
    pub fn read_npy(path: &Path) -> Result<Image> {
        let bytes = crate::mesh::cursor::read_file(path)?;
        let len = bytes.len() as u64;
        // The header's length field is checked against the file before the
        // header is parsed (a claim of 4 GB is not allocated).
        let bad = |m: String| Error::input(path, Location::Byte(0), m);
        if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
            return Err(bad("not a .npy file (no \\x93NUMPY magic)".into()));
        }
        let (hlen, start) = match bytes[6] {
            1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as u64, 10u64),
            2 | 3 if bytes.len() >= 12 => (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as u64,
                12,
            ),
            v => return Err(bad(format!("unsupported .npy version {v}"))),
        };
        if start + hlen > len {
            return Err(bad(format!(
                "header of {hlen} bytes claimed, the file has {len}"
            )));
        }
        let npy = npyz::NpyFile::new(std::io::Cursor::new(&bytes[..]))
            .map_err(|e| bad(format!("not a .npy file: {e}")))?;
        let shape = npy.shape().to_vec();
        let (h, w, c) = match shape.as_slice() {
            [h, w, c] if *c == 4 || *c == 3 || *c == 1 => (*h as usize, *w as usize, *c as usize),
            [h, w] => (*h as usize, *w as usize, 1),
            other => {
                return Err(Error::input(
                    path,
                    Location::Byte(0),
                    format!("shape {other:?} is not (H, W, 4)"),
                ))
            }
        };
        check_size(&format!("shape {shape:?}"), w as u64, h as u64)
            .map_err(|m| Error::input(path, Location::Byte(0), m))?;
        let n = h
            .checked_mul(w)
            .and_then(|x| x.checked_mul(c))
            .ok_or_else(|| Error::input(path, Location::Byte(0), "shape overflows"))?;
        if (n as u64).saturating_mul(4) > len {
            return Err(Error::input(
                path,
                Location::Byte(0),
                format!("shape {shape:?} needs more data than the file's {len} bytes"),
            ));
        }
        let vals: Vec<f64> = match npy.dtype() {
            npyz::DType::Plain(t)
                if t.type_char() == npyz::TypeChar::Float && t.size_field() == 8 =>
            {
                npy.into_vec::<f64>()
                    .map_err(|e| Error::input(path, Location::Whole, e.to_string()))?
            }
            _ => npy
                .into_vec::<f32>()
                .map_err(|e| {
                    Error::input(
                        path,
                        Location::Whole,
                        format!("expected float32 or float64 data: {e}"),
                    )
                })?
                .into_iter()
                .map(|v| v as f64)
                .collect(),
        };
        if vals.len() != n {
            return Err(Error::input(
                path,
                Location::Whole,
                format!("{} values for shape {shape:?}", vals.len()),
            ));
        }
        let data = vals
            .chunks_exact(c)
            .map(|p| {
                let mut q = [0.0f32; 4];
                for (k, v) in p.iter().enumerate() {
                    q[k] = *v as f32;
                }
                q
            })
            .collect();
        Ok(Image {
            width: w,
            height: h,
            data,
        })
    }

    /// What a person looks at: 8-bit RGB. Values that are not naturally in
    /// [0, 1] (thickness, emission) are scaled so the image maximum is white.
    /// `meta` goes into tEXt chunks (the camera, the path, the scale).
    pub fn write_png(&self, path: &Path, model: Model, meta: &[(&str, String)]) -> Result<()> {
        let (rgb, scale) = self.display_rgb(model);
        let mut meta: Vec<(&str, String)> = meta.to_vec();
        meta.push(("cellproj-display-scale", format!("{scale}")));
        write_png_with_text(path, self.width, self.height, &rgb, &meta)
    }

    /// The 8-bit RGB a person looks at (what `write_png` writes and the viewer
    /// shows), and the display scale applied.
    pub fn display_rgb(&self, model: Model) -> (Vec<u8>, f32) {
        let scale = match model.spec().display {
            crate::optics::Display::ToMax => {
                let m = self
                    .data
                    .iter()
                    .flat_map(|p| p[..3].iter().copied())
                    .filter(|v| v.is_finite())
                    .fold(0.0f32, f32::max);
                if m > 0.0 {
                    1.0 / m
                } else {
                    1.0
                }
            }
            crate::optics::Display::Unit => 1.0,
        };
        let rgb: Vec<u8> = self
            .data
            .iter()
            .flat_map(|p| [p[0], p[1], p[2]])
            .map(|v| ((v * scale).clamp(0.0, 1.0) * 255.0 + 0.5) as u8)
            .collect();
        (rgb, scale)
    }
}

pub fn write_rgb_png(path: &Path, width: usize, height: usize, rgb: &[u8]) -> Result<()> {
    write_png_with_text(path, width, height, rgb, &[])
}

/// An 8-bit RGB PNG with tEXt chunks (keyword, text).
pub fn write_png_with_text(
    path: &Path,
    width: usize,
    height: usize,
    rgb: &[u8],
    text: &[(&str, String)],
) -> Result<()> {
    let f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let mut enc = png::Encoder::new(BufWriter::new(f), width as u32, height as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let io = |e: png::EncodingError| Error::io(path, std::io::Error::other(e.to_string()));
    for (k, v) in text {
        enc.add_text_chunk(k.to_string(), v.clone()).map_err(io)?;
    }
    let mut w = enc.write_header().map_err(io)?;
    w.write_image_data(rgb).map_err(io)?;
    w.finish().map_err(io)
}

/// The largest side of an image cellproj reads or renders.
pub const MAX_SIZE: usize = 16384;

/// An error unless a `width × height` image is one cellproj can hold: each side in
/// `1..=MAX_SIZE`, and its f32 RGBA pixels within the memory this process may still
/// take (checked before anything is allocated).
pub fn check_size(what: &str, width: u64, height: u64) -> std::result::Result<(), String> {
    let max = MAX_SIZE as u64;
    if width == 0 || height == 0 {
        return Err(format!(
            "{what} is {width}×{height}: an image needs at least one pixel"
        ));
    }
    if width > max || height > max {
        return Err(format!(
            "{what} is {width}×{height}, more than {max} on a side"
        ));
    }
    crate::mem::check(
        &format!("{what} ({width}×{height})"),
        (width * height * 16) as f64,
    )
    .map_err(|e| match e {
        Error::Usage(m) => m,
        other => other.to_string(),
    })
}

/// An OpenEXR header's claims against the file: every part's size, the chunk offset
/// tables the file must hold (8 bytes a chunk), and, where the pixels are stored
/// uncompressed, their bytes — so a header of a few hundred bytes that claims
/// 16384² or a multipart file of 16 TB is refused before anything is allocated.
fn check_exr_claims(path: &Path, meta: &exr::meta::MetaData, file_len: u64) -> Result<()> {
    let bad = |m: String| Error::input(path, Location::Whole, m);
    if meta.headers.is_empty() {
        return Err(bad("no image in the file".into()));
    }
    let mut chunks: u64 = 0;
    for (k, h) in meta.headers.iter().enumerate() {
        let part = if meta.headers.len() > 1 {
            format!("part {}", k + 1)
        } else {
            "the image".to_string()
        };
        if h.deep {
            return Err(bad(format!(
                "{part} holds deep data, which cellproj does not read"
            )));
        }
        let (w, hgt) = (h.layer_size.0 as u64, h.layer_size.1 as u64);
        check_size(&part, w, hgt).map_err(bad)?;
        chunks = chunks.saturating_add(h.chunk_count as u64);
        if h.compression == exr::compression::Compression::Uncompressed {
            let pixel_bytes = h.total_pixel_bytes() as u64;
            if pixel_bytes > file_len {
                return Err(bad(format!(
                    "{part}: {w}×{hgt} uncompressed pixels need {pixel_bytes} bytes, the file has {file_len}"
                )));
            }
        }
    }
    if chunks.saturating_mul(8) > file_len {
        return Err(bad(format!(
            "the header claims {chunks} chunks, whose offset tables alone need {} bytes; the file has {file_len}",
            chunks.saturating_mul(8)
        )));
    }
    Ok(())
}

fn is_exr(path: &Path) -> bool {
    has_extension(path, &["exr"])
}

/// Whether `path`'s extension is one of `exts` (ASCII case ignored).
pub fn has_extension(path: &Path, exts: &[&str]) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| exts.iter().any(|x| e.eq_ignore_ascii_case(x)))
}
