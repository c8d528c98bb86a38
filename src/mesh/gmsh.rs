//! Gmsh `.msh` version 4.1, ASCII and binary, with `$NodeData` fields as point
//! scalars. Volume elements (tetrahedron, hexahedron, prism, pyramid) are kept
//! (non-tets split as in `cells.rs`); points, lines and surface elements are skipped.

use super::cells::CellSplitter;
use super::cursor::{finish_mesh, read_file, Cursor};
use super::{ScalarField, TetMesh};
use crate::error::{Error, Location, Result};
use glam::DVec3;
use std::collections::HashMap;
use std::path::Path;

struct Enc {
    binary: bool,
    be: bool,
    dsize: usize,
}

impl Enc {
    fn size(&self, c: &mut Cursor, what: &str) -> Result<u64> {
        if !self.binary {
            return Ok(c.expect_usize(what)? as u64);
        }
        if self.dsize == 8 {
            c.u64_at(self.be, what)
        } else {
            Ok(c.u32_at(self.be, what)? as u64)
        }
    }
    fn int(&self, c: &mut Cursor, what: &str) -> Result<i64> {
        if self.binary {
            Ok(c.i32_at(self.be, what)? as i64)
        } else {
            c.expect_i64(what)
        }
    }
    fn real(&self, c: &mut Cursor, what: &str) -> Result<f64> {
        if self.binary {
            c.f64_at(self.be, what)
        } else {
            c.expect_f64(what)
        }
    }
    /// The fewest bytes one item of `sizes` size_t + `doubles` doubles takes.
    fn min_bytes(&self, sizes: usize, ints: usize, doubles: usize) -> usize {
        if self.binary {
            sizes * self.dsize + ints * 4 + doubles * 8
        } else {
            2 * (sizes + ints + doubles)
        }
    }
    fn check_count(&self, c: &Cursor, count: u64, per: usize, what: &str) -> Result<usize> {
        let ok = (count as u128) * (per as u128) <= c.remaining() as u128 + per as u128;
        if !ok {
            return Err(if self.binary {
                c.err_byte(format!(
                    "{what} count {count} is larger than the file can hold"
                ))
            } else {
                c.err_line(format!(
                    "{what} count {count} is larger than the file can hold"
                ))
            });
        }
        Ok(count as usize)
    }
}

/// Number of nodes of a Gmsh element type, and its dimension.
fn element_nodes(t: i64) -> Option<(usize, u8)> {
    Some(match t {
        15 => (1, 0),
        1 => (2, 1),
        8 => (3, 1),
        2 => (3, 2),
        3 => (4, 2),
        9 => (6, 2),
        10 => (9, 2),
        16 => (8, 2),
        4 => (4, 3),
        5 => (8, 3),
        6 => (6, 3),
        7 => (5, 3),
        11 => (10, 3),
        12 => (27, 3),
        13 => (18, 3),
        14 => (14, 3),
        17 => (20, 3),
        _ => return None,
    })
}

fn end_section(c: &mut Cursor, name: &str) -> Result<()> {
    let t = c.expect_token(&format!("$End{name}"))?;
    if t != format!("$End{name}") {
        return Err(c.err_line(format!("expected $End{name}, found '{t}'")));
    }
    Ok(())
}

fn skip_section(c: &mut Cursor, name: &str) -> Result<()> {
    let end = format!("$End{name}");
    let hay = &c.data[c.pos..];
    match hay.windows(end.len()).position(|w| w == end.as_bytes()) {
        Some(p) => {
            c.bytes(p + end.len(), "section")?;
            Ok(())
        }
        None => Err(c.err_line(format!("section ${name} has no {end}"))),
    }
}

pub fn read(path: &Path) -> Result<TetMesh> {
    let data = read_file(path)?;
    let mut c = Cursor::over(path, &data);
    let enc = read_header(&mut c)?;

    let mut coords: Vec<DVec3> = Vec::new();
    let mut index: HashMap<u64, u32> = HashMap::new();
    let mut elems: Vec<Element> = Vec::new();
    let mut node_data: Vec<NodeData> = Vec::new();
    while let Some(sec) = c.token() {
        match sec {
            "$Nodes" => read_nodes(&mut c, &enc, &mut coords, &mut index)?,
            "$Elements" => read_elements(&mut c, &enc, &mut elems)?,
            "$NodeData" => node_data.push(read_node_data(&mut c, &enc)?),
            s if s.starts_with('$') && !s.starts_with("$End") => {
                let name = s[1..].to_string();
                skip_section(&mut c, &name)?;
            }
            other => return Err(c.err_line(format!("unexpected '{other}' between sections"))),
        }
    }
    if coords.is_empty() {
        return Err(c.err_line("no $Nodes section"));
    }
    let np = coords.len();
    let sp = split_elements(path, &elems, &index, np)?;
    let mut scalars = fields(path, node_data, &index, np)?;
    let tets = sp.finish(&mut coords, &mut scalars);
    finish_mesh(path, coords, tets, scalars)
}

/// A 3D element: its number, its Gmsh type and its node tags.
type Element = (usize, i64, Vec<u64>);
/// A `$NodeData` field: its name, (node tag, value) pairs, and the line of the
/// section for errors.
type NodeData = (String, Vec<(u64, f64)>, usize);

/// `$MeshFormat`: version 4.1, ASCII or binary (with its endianness), the data size.
fn read_header(c: &mut Cursor) -> Result<Enc> {
    if c.token() != Some("$MeshFormat") {
        return Err(c.err_line("not a Gmsh file (missing $MeshFormat)"));
    }
    let version = c.expect_token("version")?;
    if !version.starts_with("4.1") {
        return Err(c.err_line(format!(
            "Gmsh format version {version} is not supported (4.1 only)"
        )));
    }
    let ftype = c.expect_usize("file type")?;
    let dsize = c.expect_usize("data size")?;
    if dsize != 8 && dsize != 4 {
        return Err(c.err_line(format!("data size {dsize} (expected 4 or 8)")));
    }
    let mut enc = Enc {
        binary: ftype == 1,
        be: false,
        dsize,
    };
    if enc.binary {
        c.skip_line_end();
        let one = c.bytes(4, "endianness check")?;
        enc.be = match one {
            [1, 0, 0, 0] => false,
            [0, 0, 0, 1] => true,
            _ => return Err(c.err_byte("binary endianness check is not the integer 1")),
        };
    }
    end_section(c, "MeshFormat")?;
    Ok(enc)
}

/// `$Nodes`: every entity block's node tags and coordinates (parametric ones skipped).
fn read_nodes(
    c: &mut Cursor,
    enc: &Enc,
    coords: &mut Vec<DVec3>,
    index: &mut HashMap<u64, u32>,
) -> Result<()> {
    if enc.binary {
        c.skip_line_end();
    }
    let blocks = enc.size(c, "entity block count")?;
    let total = enc.size(c, "node count")?;
    let total = enc.check_count(c, total, enc.min_bytes(1, 0, 3), "node")?;
    enc.size(c, "min node tag")?;
    enc.size(c, "max node tag")?;
    let blocks = enc.check_count(c, blocks, enc.min_bytes(1, 3, 0), "entity block")?;
    coords.reserve(total);
    for _ in 0..blocks {
        let dim = enc.int(c, "entity dimension")?;
        enc.int(c, "entity tag")?;
        let parametric = enc.int(c, "parametric flag")?;
        let n = enc.size(c, "nodes in block")?;
        let n = enc.check_count(c, n, enc.min_bytes(1, 0, 3), "node")?;
        let mut tags = Vec::with_capacity(n);
        for _ in 0..n {
            tags.push(enc.size(c, "node tag")?);
        }
        let extra = if parametric != 0 {
            dim.clamp(0, 3) as usize
        } else {
            0
        };
        for tag in tags {
            let p = DVec3::new(enc.real(c, "x")?, enc.real(c, "y")?, enc.real(c, "z")?);
            for _ in 0..extra {
                enc.real(c, "parametric coordinate")?;
            }
            if index.insert(tag, coords.len() as u32).is_some() {
                return Err(c.err_line(format!("node tag {tag} appears twice")));
            }
            coords.push(p);
        }
    }
    end_section(c, "Nodes")?;
    Ok(())
}

/// `$Elements`: the 3D elements (linear tetrahedra, hexahedra, prisms, pyramids);
/// lower-dimensional ones are read past.
fn read_elements(c: &mut Cursor, enc: &Enc, elems: &mut Vec<Element>) -> Result<()> {
    if enc.binary {
        c.skip_line_end();
    }
    let blocks = enc.size(c, "entity block count")?;
    let blocks = enc.check_count(c, blocks, enc.min_bytes(1, 3, 0), "entity block")?;
    let total = enc.size(c, "element count")?;
    enc.check_count(c, total, enc.min_bytes(2, 0, 0), "element")?;
    enc.size(c, "min element tag")?;
    enc.size(c, "max element tag")?;
    for _ in 0..blocks {
        let _dim = enc.int(c, "entity dimension")?;
        enc.int(c, "entity tag")?;
        let ty = enc.int(c, "element type")?;
        let n = enc.size(c, "elements in block")?;
        let (nn, edim) = element_nodes(ty)
            .ok_or_else(|| c.err_line(format!("unknown Gmsh element type {ty}")))?;
        let n = enc.check_count(c, n, enc.min_bytes(1 + nn, 0, 0), "element")?;
        for _ in 0..n {
            let _tag = enc.size(c, "element tag")?;
            let mut v = Vec::with_capacity(nn);
            for _ in 0..nn {
                v.push(enc.size(c, "element node")?);
            }
            if edim == 3 {
                if !matches!(ty, 4..=7) {
                    return Err(c.err_line(format!("Gmsh element type {ty} (higher order) is not supported; use linear tetrahedra, hexahedra, prisms or pyramids")));
                }
                elems.push((elems.len(), ty, v));
            }
        }
    }
    end_section(c, "Elements")?;
    Ok(())
}

/// `$NodeData`: one field's name and its first component per node tag.
fn read_node_data(c: &mut Cursor, enc: &Enc) -> Result<NodeData> {
    // The header tags are ASCII even in binary files.
    let ns = c.expect_usize("string tag count")?;
    // Each tag takes a line at least: a count the file cannot hold is refused.
    c.need(ns, 1, "string tags")?;
    let mut name = String::from("field");
    for k in 0..ns {
        c.skip_space();
        let s = c.rest_of_line().trim().trim_matches('"').to_string();
        if k == 0 {
            name = s;
        }
    }
    let nr = c.expect_usize("real tag count")?;
    c.need(nr, 2, "real tags")?;
    for _ in 0..nr {
        c.expect_f64("real tag")?;
    }
    let ni = c.expect_usize("integer tag count")?;
    c.need(ni, 2, "integer tags")?;
    let mut ints = Vec::new();
    for _ in 0..ni.min(16) {
        ints.push(c.expect_i64("integer tag")?);
    }
    for _ in ni.min(16)..ni {
        c.expect_i64("integer tag")?;
    }
    let ncomp = ints.get(1).copied().unwrap_or(1).max(1) as usize;
    let count = ints.get(2).copied().unwrap_or(0).max(0) as u64;
    if ncomp > 9 {
        return Err(c.err_line(format!("NodeData component count {ncomp} (at most 9)")));
    }
    if enc.binary {
        c.skip_line_end();
    }
    let per = if enc.binary {
        4 + 8 * ncomp
    } else {
        2 * (1 + ncomp)
    };
    let count = enc.check_count(c, count, per, "node data")?;
    let mut vals = Vec::with_capacity(count);
    for _ in 0..count {
        let tag = enc.int(c, "node tag")?;
        let v = enc.real(c, "node value")?;
        for _ in 1..ncomp {
            enc.real(c, "node value")?;
        }
        vals.push((tag.max(0) as u64, v));
    }
    let line = c.line;
    end_section(c, "NodeData")?;
    Ok((name, vals, line))
}

/// The elements by their nodes' indices, split into tets.
fn split_elements(
    path: &Path,
    elems: &[Element],
    index: &HashMap<u64, u32>,
    np: usize,
) -> Result<CellSplitter> {
    let mut sp = CellSplitter::new(np);
    for (cell, ty, tags) in elems {
        let mut ids = Vec::with_capacity(tags.len());
        for t in tags {
            let i = *index.get(t).ok_or_else(|| {
                Error::input(
                    path,
                    Location::Cell(*cell),
                    format!("node tag {t} is not defined in $Nodes"),
                )
            })?;
            ids.push(i);
        }
        match ty {
            4 => sp.tet([ids[0], ids[1], ids[2], ids[3]]),
            5 => sp.hexahedron([
                ids[0], ids[1], ids[2], ids[3], ids[4], ids[5], ids[6], ids[7],
            ]),
            6 => sp.wedge([ids[0], ids[1], ids[2], ids[3], ids[4], ids[5]]),
            _ => sp.pyramid([ids[0], ids[1], ids[2], ids[3], ids[4]]),
        }
    }
    Ok(sp)
}

/// The node data as point fields: every node given a value.
fn fields(
    path: &Path,
    node_data: Vec<NodeData>,
    index: &HashMap<u64, u32>,
    np: usize,
) -> Result<Vec<ScalarField>> {
    let mut scalars = Vec::new();
    for (name, vals, line) in node_data {
        let mut values = vec![f64::NAN; np];
        for (tag, v) in vals {
            let i = *index.get(&tag).ok_or_else(|| {
                Error::input(
                    path,
                    Location::Line(line),
                    format!("$NodeData '{name}': node tag {tag} is not defined"),
                )
            })?;
            values[i as usize] = v;
        }
        if let Some(missing) = values.iter().position(|v| v.is_nan()) {
            return Err(Error::input(
                path,
                Location::Line(line),
                format!("$NodeData '{name}' has no value (or NaN) for node {missing}"),
            ));
        }
        scalars.push(ScalarField { name, values });
    }
    Ok(scalars)
}
