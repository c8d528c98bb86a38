//! VTK XML `.vtu` (UnstructuredGrid): `ascii`, inline base64 `binary` and
//! `appended` data (raw or base64), uncompressed or `vtkZLibDataCompressor`,
//! UInt32/UInt64 headers, either byte order. The XML itself is parsed by
//! `roxmltree`, base64 by `base64`, zlib by `flate2`; see docs/formats.md.

use super::cells::CellSplitter;
use super::cursor::{check_index, finish_mesh, parse_f64, read_file};
use super::{ScalarField, TetMesh};
use crate::error::{Error, Location, Result};
use base64::Engine;
use glam::DVec3;
use std::io::Read;
use std::path::Path;

struct Ctx<'a> {
    path: &'a Path,
    big_endian: bool,
    header_u64: bool,
    compressed: bool,
    appended_raw: Option<(&'a [u8], usize)>, // (bytes after '_', their file offset)
    appended_b64: Option<String>,
    /// The offsets of every appended DataArray, where each one's data ends.
    appended_offsets: Vec<usize>,
    xml_text: &'a str,
}

impl Ctx<'_> {
    fn hs(&self) -> usize {
        if self.header_u64 {
            8
        } else {
            4
        }
    }
    fn err_at(&self, node: roxmltree::Node, msg: impl Into<String>) -> Error {
        let line = self.xml_text[..node.range().start].matches('\n').count() + 1;
        Error::input(self.path, Location::Line(line), msg)
    }
    fn uint(&self, b: &[u8]) -> u64 {
        if self.header_u64 {
            let a: [u8; 8] = b[..8].try_into().unwrap_or([0; 8]);
            if self.big_endian {
                u64::from_be_bytes(a)
            } else {
                u64::from_le_bytes(a)
            }
        } else {
            let a: [u8; 4] = b[..4].try_into().unwrap_or([0; 4]);
            (if self.big_endian {
                u32::from_be_bytes(a)
            } else {
                u32::from_le_bytes(a)
            }) as u64
        }
    }
}

fn b64(s: &str) -> std::result::Result<Vec<u8>, String> {
    base64::engine::general_purpose::STANDARD
        .decode(s)
        .map_err(|e| e.to_string())
}

/// Splits a header+data byte stream and returns the data bytes (decompressed).
/// `stream` starts at the header. `take_b64`: for inline base64 where header and
/// data may be encoded separately, a closure decoding the stream in two parts.
/// `want`: the bytes the array's counts need; a header claiming another size is
/// refused before anything is decompressed or allocated.
fn unpack(ctx: &Ctx, node: roxmltree::Node, stream: &[u8], want: usize) -> Result<Vec<u8>> {
    let hs = ctx.hs();
    let short = |what: &str| ctx.err_at(node, format!("truncated binary data: {what}"));
    if stream.len() < hs {
        return Err(short("no header"));
    }
    if !ctx.compressed {
        let n = ctx.uint(stream) as usize;
        if n != want {
            return Err(ctx.err_at(
                node,
                format!("binary data: header says {n} bytes, the counts need {want}"),
            ));
        }
        if stream.len() - hs < n {
            return Err(ctx.err_at(
                node,
                format!(
                    "truncated binary data: header says {n} bytes, {} present",
                    stream.len() - hs
                ),
            ));
        }
        return Ok(stream[hs..hs + n].to_vec());
    }
    let nb = ctx.uint(stream) as usize;
    let hdr_len = nb
        .checked_add(3)
        .and_then(|k| k.checked_mul(hs))
        .filter(|&l| l <= stream.len())
        .ok_or_else(|| short("compression header"))?;
    let block = ctx.uint(&stream[hs..]) as usize;
    let last = ctx.uint(&stream[2 * hs..]) as usize;
    // The decompressed total the header claims must be what the counts need.
    let total = match nb {
        0 => Some(0),
        _ => block
            .checked_mul(nb - 1)
            .and_then(|x| x.checked_add(if last != 0 { last } else { block })),
    };
    if total != Some(want) {
        return Err(ctx.err_at(
            node,
            format!(
                "compressed data: {nb} blocks of {block} bytes (last {last}) claimed, the counts need {want}"
            ),
        ));
    }
    let mut pos = hdr_len;
    let mut out = Vec::with_capacity(want);
    for b in 0..nb {
        let csize = ctx.uint(&stream[(3 + b) * hs..]) as usize;
        let end = pos
            .checked_add(csize)
            .filter(|&e| e <= stream.len())
            .ok_or_else(|| short(&format!("compressed block {b}")))?;
        let usize_claim = if b + 1 == nb && last != 0 {
            last
        } else {
            block
        };
        // zlib expands at most ~1032:1; a larger claim is corrupt.
        if usize_claim > csize.saturating_mul(1032) + 64 {
            return Err(ctx.err_at(
                node,
                format!("compressed block {b} claims {usize_claim} bytes from {csize}"),
            ));
        }
        let mut dec = flate2::read::ZlibDecoder::new(&stream[pos..end]).take(usize_claim as u64);
        let before = out.len();
        dec.read_to_end(&mut out)
            .map_err(|e| ctx.err_at(node, format!("zlib block {b}: {e}")))?;
        if out.len() - before != usize_claim {
            return Err(ctx.err_at(
                node,
                format!(
                    "zlib block {b}: {} bytes, header says {usize_claim}",
                    out.len() - before
                ),
            ));
        }
        pos = end;
    }
    Ok(out)
}

/// Inline base64: VTK encodes the header and the data either together or as two
/// separate base64 runs; accept both.
fn inline_b64(ctx: &Ctx, node: roxmltree::Node, text: &str, want: usize) -> Result<Vec<u8>> {
    let s: String = text.chars().filter(|c| !c.is_whitespace()).collect();
    let whole = b64(&s).ok();
    if let Some(bytes) = &whole {
        if let Ok(v) = unpack(ctx, node, bytes, want) {
            return Ok(v);
        }
    }
    let hs = ctx.hs();
    let chars_for = |n: usize| n.div_ceil(3) * 4;
    let hdr_bytes = if ctx.compressed {
        let first = b64(s.get(..chars_for(hs)).unwrap_or(""))
            .map_err(|e| ctx.err_at(node, format!("base64: {e}")))?;
        if first.len() < hs {
            return Err(ctx.err_at(node, "truncated base64 header"));
        }
        let nb = ctx.uint(&first) as usize;
        nb.saturating_add(3).saturating_mul(hs)
    } else {
        hs
    };
    let hc = chars_for(hdr_bytes);
    let head = s
        .get(..hc)
        .ok_or_else(|| ctx.err_at(node, "truncated base64 header"))?;
    let mut stream = b64(head).map_err(|e| ctx.err_at(node, format!("base64 header: {e}")))?;
    stream.truncate(hdr_bytes);
    let rest = b64(&s[hc..]).map_err(|e| ctx.err_at(node, format!("base64 data: {e}")))?;
    stream.extend_from_slice(&rest);
    unpack(ctx, node, &stream, want)
}

fn type_size(t: &str) -> Option<usize> {
    Some(match t {
        "Int8" | "UInt8" => 1,
        "Int16" | "UInt16" => 2,
        "Int32" | "UInt32" | "Float32" => 4,
        "Int64" | "UInt64" | "Float64" => 8,
        _ => return None,
    })
}

fn convert(ctx: &Ctx, ty: &str, bytes: &[u8]) -> Vec<f64> {
    let size = type_size(ty).unwrap_or(1);
    bytes
        .chunks_exact(size)
        .map(|b| {
            let mut a = [0u8; 8];
            a[..size].copy_from_slice(b);
            if ctx.big_endian {
                a[..size].reverse();
            }
            match ty {
                "Int8" => a[0] as i8 as f64,
                "UInt8" => a[0] as f64,
                "Int16" => i16::from_le_bytes([a[0], a[1]]) as f64,
                "UInt16" => u16::from_le_bytes([a[0], a[1]]) as f64,
                "Int32" => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                "UInt32" => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                "Float32" => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                "Int64" => i64::from_le_bytes(a) as f64,
                "UInt64" => u64::from_le_bytes(a) as f64,
                _ => f64::from_le_bytes(a),
            }
        })
        .collect()
}

/// Reads one DataArray; checks it has exactly `expect` values.
fn data_array(ctx: &Ctx, node: roxmltree::Node, expect: usize) -> Result<Vec<f64>> {
    let ty = node.attribute("type").unwrap_or("Float32");
    if type_size(ty).is_none() {
        return Err(ctx.err_at(node, format!("unsupported DataArray type '{ty}'")));
    }
    let format = node.attribute("format").unwrap_or("ascii");
    let name = node.attribute("Name").unwrap_or("(unnamed)");
    let want = expect
        .checked_mul(type_size(ty).unwrap_or(1))
        .ok_or_else(|| {
            ctx.err_at(
                node,
                format!("DataArray '{name}': {expect} values overflow"),
            )
        })?;
    let values = match format {
        "ascii" => {
            let text = node.text().unwrap_or("");
            let mut v = Vec::with_capacity(expect.min(text.len() / 2 + 1));
            for tok in text.split_ascii_whitespace() {
                v.push(parse_f64(tok).ok_or_else(|| {
                    ctx.err_at(node, format!("DataArray '{name}': '{tok}' is not a number"))
                })?);
            }
            v
        }
        "binary" => convert(
            ctx,
            ty,
            &inline_b64(ctx, node, node.text().unwrap_or(""), want)?,
        ),
        "appended" => {
            let off: usize = node
                .attribute("offset")
                .and_then(|o| o.trim().parse().ok())
                .ok_or_else(|| {
                    ctx.err_at(
                        node,
                        format!("DataArray '{name}': appended without a valid offset"),
                    )
                })?;
            if let Some((raw, file_off)) = ctx.appended_raw {
                let stream = raw.get(off..).ok_or_else(|| {
                    Error::input(
                        ctx.path,
                        Location::Byte((file_off + off) as u64),
                        format!(
                            "DataArray '{name}': offset {off} is past the appended data ({} bytes)",
                            raw.len()
                        ),
                    )
                })?;
                convert(
                    ctx,
                    ty,
                    &unpack(ctx, node, stream, want).map_err(|e| match e {
                        Error::Input { message, .. } => Error::input(
                            ctx.path,
                            Location::Byte((file_off + off) as u64),
                            format!("DataArray '{name}': {message}"),
                        ),
                        other => other,
                    })?,
                )
            } else if let Some(text) = &ctx.appended_b64 {
                let s = text.get(off..).ok_or_else(|| {
                    ctx.err_at(
                        node,
                        format!("DataArray '{name}': offset {off} is past the appended data"),
                    )
                })?;
                // The run for this array ends where the next array's starts (header
                // and data may be two base64 runs, each padded).
                let end = ctx
                    .appended_offsets
                    .iter()
                    .copied()
                    .filter(|&o| o > off)
                    .min()
                    .map(|o| o - off)
                    .unwrap_or(s.len())
                    .min(s.len());
                convert(ctx, ty, &inline_b64(ctx, node, &s[..end], want)?)
            } else {
                return Err(ctx.err_at(
                    node,
                    format!("DataArray '{name}' is appended but the file has no AppendedData"),
                ));
            }
        }
        other => {
            return Err(ctx.err_at(
                node,
                format!("DataArray '{name}': unknown format '{other}'"),
            ))
        }
    };
    if values.len() != expect {
        return Err(ctx.err_at(
            node,
            format!(
                "DataArray '{name}' has {} values, expected {expect}",
                values.len()
            ),
        ));
    }
    Ok(values)
}

fn attr_usize(ctx: &Ctx, node: roxmltree::Node, name: &str) -> Result<usize> {
    node.attribute(name)
        .and_then(|v| v.trim().parse().ok())
        .ok_or_else(|| ctx.err_at(node, format!("missing or bad attribute {name}")))
}

pub fn read(path: &Path) -> Result<TetMesh> {
    let data = read_file(path)?;
    let (xml_bytes, appended) = split_appended(path, &data)?;
    let text = std::str::from_utf8(&xml_bytes).map_err(|e| {
        Error::input(
            path,
            Location::Byte(e.valid_up_to() as u64),
            "not UTF-8 text",
        )
    })?;
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let p = e.pos();
        Error::input(path, Location::Line(p.row as usize), format!("XML: {e}"))
    })?;
    let root = doc.root_element();
    check_root(path, root)?;
    let ctx = Ctx::of(path, root, appended, text)?;
    let grid = root
        .children()
        .find(|n| n.has_tag_name("UnstructuredGrid"))
        .ok_or_else(|| ctx.err_at(root, "no <UnstructuredGrid>"))?;
    let piece = grid
        .children()
        .find(|n| n.has_tag_name("Piece"))
        .ok_or_else(|| ctx.err_at(grid, "no <Piece>"))?;
    let np = attr_usize(&ctx, piece, "NumberOfPoints")?;
    let nc = attr_usize(&ctx, piece, "NumberOfCells")?;
    // Every value takes at least one byte in any encoding.
    if np.saturating_mul(3) > data.len() || nc > data.len() {
        return Err(ctx.err_at(piece, format!("NumberOfPoints {np} / NumberOfCells {nc} are larger than the file ({} bytes) can hold", data.len())));
    }
    let pts_node = find_child(piece, "Points")
        .and_then(|p| find_child(p, "DataArray"))
        .ok_or_else(|| ctx.err_at(piece, "no <Points> DataArray"))?;
    let coords = data_array(&ctx, pts_node, np * 3)?;
    let mut points: Vec<DVec3> = coords
        .chunks_exact(3)
        .map(|p| DVec3::new(p[0], p[1], p[2]))
        .collect();
    let cells = find_child(piece, "Cells").ok_or_else(|| ctx.err_at(piece, "no <Cells>"))?;
    let named = |n: &str| {
        cells
            .children()
            .find(|c| c.has_tag_name("DataArray") && c.attribute("Name") == Some(n))
    };
    let off_node = named("offsets").ok_or_else(|| ctx.err_at(cells, "no 'offsets' DataArray"))?;
    let offsets = data_array(&ctx, off_node, nc)?;
    let conn_len = offsets.last().copied().unwrap_or(0.0);
    if !(conn_len >= 0.0 && conn_len <= data.len() as f64) {
        return Err(ctx.err_at(
            off_node,
            format!("last offset {conn_len} is not a valid connectivity length"),
        ));
    }
    let conn_node =
        named("connectivity").ok_or_else(|| ctx.err_at(cells, "no 'connectivity' DataArray"))?;
    let conn = data_array(&ctx, conn_node, conn_len as usize)?;
    let types_node = named("types").ok_or_else(|| ctx.err_at(cells, "no 'types' DataArray"))?;
    let types = data_array(&ctx, types_node, nc)?;
    let mut scalars = point_data(&ctx, piece, np)?;
    let sp = split_cells(path, np, &offsets, &conn, &types)?;
    let tets = sp.finish(&mut points, &mut scalars);
    finish_mesh(path, points, tets, scalars)
}

/// A file's XML and its appended raw data: appended raw data is not XML, so it
/// is cut off (the XML closed after it) and returned with its file offset.
type Split<'a> = (std::borrow::Cow<'a, [u8]>, Option<(&'a [u8], usize)>);

fn split_appended<'a>(path: &Path, data: &'a [u8]) -> Result<Split<'a>> {
    Ok(match find(data, b"<AppendedData") {
        Some(a) => {
            let gt = find(&data[a..], b">").map(|g| a + g + 1).ok_or_else(|| {
                Error::input(
                    path,
                    Location::Byte(a as u64),
                    "unterminated <AppendedData> tag",
                )
            })?;
            let tag = String::from_utf8_lossy(&data[a..gt]).to_string();
            if tag.contains("\"raw\"") {
                let us = find(&data[gt..], b"_").map(|u| gt + u).ok_or_else(|| {
                    Error::input(
                        path,
                        Location::Byte(gt as u64),
                        "AppendedData without the '_' marker",
                    )
                })?;
                let mut x = data[..gt].to_vec();
                x.extend_from_slice(b"</AppendedData></VTKFile>");
                (std::borrow::Cow::Owned(x), Some((&data[us + 1..], us + 1)))
            } else {
                (std::borrow::Cow::Borrowed(data), None)
            }
        }
        None => (std::borrow::Cow::Borrowed(data), None),
    })
}

/// An unstructured grid's VTK XML root.
fn check_root(path: &Path, root: roxmltree::Node) -> Result<()> {
    if root.tag_name().name() != "VTKFile" {
        return Err(Error::input(
            path,
            Location::Line(1),
            "not a VTK XML file (no <VTKFile>)",
        ));
    }
    if root.attribute("type") != Some("UnstructuredGrid") {
        return Err(Error::input(
            path,
            Location::Line(1),
            format!(
                "VTK XML type '{}' is not UnstructuredGrid",
                root.attribute("type").unwrap_or("?")
            ),
        ));
    }
    Ok(())
}

impl<'a> Ctx<'a> {
    /// The encoding of a file's arrays, from its root's attributes.
    fn of(
        path: &'a Path,
        root: roxmltree::Node,
        appended: Option<(&'a [u8], usize)>,
        text: &'a str,
    ) -> Result<Ctx<'a>> {
        let appended_b64 = if appended.is_none() {
            root.children()
                .find(|n| n.has_tag_name("AppendedData"))
                .map(|n| {
                    let t = n.text().unwrap_or("").trim();
                    t.strip_prefix('_')
                        .unwrap_or(t)
                        .chars()
                        .filter(|c| !c.is_whitespace())
                        .collect::<String>()
                })
        } else {
            None
        };
        Ok(Ctx {
            path,
            big_endian: root.attribute("byte_order") == Some("BigEndian"),
            header_u64: root.attribute("header_type") == Some("UInt64"),
            compressed: match root.attribute("compressor") {
                None | Some("") => false,
                Some("vtkZLibDataCompressor") => true,
                Some(other) => {
                    return Err(Error::input(
                        path,
                        Location::Line(1),
                        format!(
                            "compressor '{other}' is not supported (vtkZLibDataCompressor only)"
                        ),
                    ))
                }
            },
            appended_raw: appended,
            appended_b64,
            appended_offsets: root
                .descendants()
                .filter(|n| {
                    n.has_tag_name("DataArray") && n.attribute("format") == Some("appended")
                })
                .filter_map(|n| n.attribute("offset").and_then(|o| o.trim().parse().ok()))
                .collect(),
            xml_text: text,
        })
    }
}

/// The point data's arrays, a field per component.
fn point_data(ctx: &Ctx, piece: roxmltree::Node, np: usize) -> Result<Vec<ScalarField>> {
    let mut scalars = Vec::new();
    if let Some(pd) = find_child(piece, "PointData") {
        for arr in pd.children().filter(|n| n.has_tag_name("DataArray")) {
            let ncomp = arr
                .attribute("NumberOfComponents")
                .and_then(|v| v.parse().ok())
                .unwrap_or(1usize);
            if !(1..=16).contains(&ncomp) {
                return Err(ctx.err_at(arr, format!("NumberOfComponents {ncomp} out of range")));
            }
            let name = arr.attribute("Name").unwrap_or("scalar").to_string();
            let v = data_array(ctx, arr, np * ncomp)?;
            scalars.extend(ScalarField::components(&name, &v, ncomp));
        }
    }
    Ok(scalars)
}

/// The cells, from their offsets, connectivity and types, split into tets.
fn split_cells(
    path: &Path,
    np: usize,
    offsets: &[f64],
    conn: &[f64],
    types: &[f64],
) -> Result<CellSplitter> {
    let mut sp = CellSplitter::new(np);
    let mut start = 0usize;
    for cell in 0..offsets.len() {
        let end = offsets[cell];
        if end.fract() != 0.0 || end < start as f64 || end > conn.len() as f64 {
            return Err(Error::input(
                path,
                Location::Cell(cell),
                format!("offset {end} out of order or past the connectivity"),
            ));
        }
        let end = end as usize;
        let mut ids = Vec::with_capacity(end - start);
        for &v in &conn[start..end] {
            ids.push(check_index(path, cell, v as i64, np)?);
        }
        start = end;
        super::vtk::add_cell(path, &mut sp, cell, types[cell] as i64, &ids)?;
    }
    Ok(sp)
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

fn find_child<'a, 'i>(
    parent: roxmltree::Node<'a, 'i>,
    tag: &str,
) -> Option<roxmltree::Node<'a, 'i>> {
    parent.children().find(|n| n.has_tag_name(tag))
}
