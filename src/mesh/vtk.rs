//! VTK legacy `.vtk`: `UNSTRUCTURED_GRID` (ASCII and big-endian BINARY, the classic
//! `CELLS` layout and the 5.x `OFFSETS`/`CONNECTIVITY` layout) and
//! `STRUCTURED_GRID`; `POINT_DATA` `SCALARS` and one-component `FIELD` arrays.

use super::cells::{structured_grid_tets, CellSplitter};
use super::cursor::{check_index, finish_mesh, plausible_count, read_file, Cursor};
use super::{ScalarField, TetMesh};
use crate::error::Result;
use glam::DVec3;
use std::path::Path;

pub const VTK_TETRA: i64 = 10;
pub const VTK_VOXEL: i64 = 11;
pub const VTK_HEXAHEDRON: i64 = 12;
pub const VTK_WEDGE: i64 = 13;
pub const VTK_PYRAMID: i64 = 14;

fn type_size(c: &Cursor, ty: &str) -> Result<usize> {
    Ok(match ty.to_ascii_lowercase().as_str() {
        "char" | "unsigned_char" => 1,
        "short" | "unsigned_short" => 2,
        "int" | "unsigned_int" | "float" | "vtktypeint32" | "vtktypeuint32" => 4,
        "long" | "unsigned_long" | "double" | "vtktypeint64" | "vtktypeuint64" | "vtkidtype" => 8,
        other => return Err(c.err_line(format!("unsupported data type '{other}'"))),
    })
}

/// Reads `count` values of type `ty`, ASCII or big-endian binary, as f64.
fn read_values(
    c: &mut Cursor,
    binary: bool,
    ty: &str,
    count: usize,
    what: &str,
) -> Result<Vec<f64>> {
    let size = type_size(c, ty)?;
    if !binary {
        plausible_count(c, count, 2, what)?;
        let mut out = Vec::with_capacity(count);
        for _ in 0..count {
            out.push(c.expect_f64(what)?);
        }
        return Ok(out);
    }
    c.skip_line_end();
    c.need(count, size, what)?;
    let ty = ty.to_ascii_lowercase();
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        let b = c.bytes(size, what)?;
        let v = match (ty.as_str(), size) {
            ("float", _) => f32::from_be_bytes([b[0], b[1], b[2], b[3]]) as f64,
            ("double", _) => f64::from_be_bytes(b.try_into().unwrap_or([0; 8])),
            ("char", _) => b[0] as i8 as f64,
            ("unsigned_char", _) => b[0] as f64,
            ("short", _) => i16::from_be_bytes([b[0], b[1]]) as f64,
            ("unsigned_short", _) => u16::from_be_bytes([b[0], b[1]]) as f64,
            ("unsigned_int" | "vtktypeuint32", _) => {
                u32::from_be_bytes([b[0], b[1], b[2], b[3]]) as f64
            }
            (_, 4) => i32::from_be_bytes([b[0], b[1], b[2], b[3]]) as f64,
            ("unsigned_long" | "vtktypeuint64", _) => {
                u64::from_be_bytes(b.try_into().unwrap_or([0; 8])) as f64
            }
            _ => i64::from_be_bytes(b.try_into().unwrap_or([0; 8])) as f64,
        };
        out.push(v);
    }
    Ok(out)
}

fn to_index(c: &Cursor, v: f64, what: &str) -> Result<i64> {
    if v.fract() != 0.0 || !v.is_finite() {
        return Err(c.err_line(format!("{what}: '{v}' is not an integer")));
    }
    Ok(v as i64)
}

fn expect_keyword(c: &mut Cursor, want: &str) -> Result<()> {
    let t = c.expect_token(want)?;
    if !t.eq_ignore_ascii_case(want) {
        return Err(c.err_line(format!("expected '{want}', found '{t}'")));
    }
    Ok(())
}

pub fn read(path: &Path) -> Result<TetMesh> {
    let data = read_file(path)?;
    let mut c = Cursor::over(path, &data);
    let header = c.rest_of_line();
    if !header.starts_with("# vtk DataFile Version") {
        return Err(crate::error::Error::input(
            path,
            crate::error::Location::Line(1),
            "not a VTK legacy file (missing '# vtk DataFile Version' header)",
        ));
    }
    let _title = c.rest_of_line();
    let mode = c.expect_token("ASCII or BINARY")?;
    let binary = match mode.to_ascii_uppercase().as_str() {
        "ASCII" => false,
        "BINARY" => true,
        other => return Err(c.err_line(format!("expected ASCII or BINARY, found '{other}'"))),
    };
    expect_keyword(&mut c, "DATASET")?;
    let kind = c.expect_token("dataset type")?.to_ascii_uppercase();
    let mut dims: Option<[usize; 3]> = None;
    let mut points: Vec<DVec3> = Vec::new();
    let mut conn: CellList = Vec::new();
    let mut cell_types: Vec<i64> = Vec::new();
    let mut scalars: Vec<ScalarField> = Vec::new();
    let mut section_count: Section = None;
    if kind != "UNSTRUCTURED_GRID" && kind != "STRUCTURED_GRID" {
        return Err(c.err_line(format!(
            "dataset type '{kind}' is not supported (UNSTRUCTURED_GRID or STRUCTURED_GRID)"
        )));
    }
    while let Some(tok) = c.token() {
        let kw = tok.to_ascii_uppercase();
        match kw.as_str() {
            "DIMENSIONS" => {
                let d = [
                    c.expect_usize("dimension")?,
                    c.expect_usize("dimension")?,
                    c.expect_usize("dimension")?,
                ];
                dims = Some(d);
            }
            "POINTS" => {
                let n = c.expect_usize("point count")?;
                let ty = c.expect_token("point data type")?;
                let v = read_values(&mut c, binary, ty, n.saturating_mul(3), "point coordinates")?;
                points = v
                    .chunks_exact(3)
                    .map(|p| DVec3::new(p[0], p[1], p[2]))
                    .collect();
            }
            "METADATA" => {
                // 5.x writes INFORMATION blocks after METADATA, ended by a blank line.
                c.skip_line_end();
                loop {
                    if c.at_end() {
                        break;
                    }
                    let l = c.rest_of_line();
                    if l.trim().is_empty() {
                        break;
                    }
                }
            }
            "CELLS" => conn.extend(read_cells(&mut c, binary)?),
            "CELL_TYPES" => {
                let n = c.expect_usize("cell type count")?;
                let v = read_values(&mut c, binary, "int", n, "cell types")?;
                cell_types = v.into_iter().map(|t| t as i64).collect();
            }
            "POINT_DATA" | "CELL_DATA" => {
                let n = c.expect_usize("data count")?;
                section_count = Some((kw == "POINT_DATA", n));
            }
            "SCALARS" => scalars.extend(read_scalars(&mut c, binary, section_count)?),
            "LOOKUP_TABLE" => skip_lookup_table(&mut c, binary)?,
            "VECTORS" | "NORMALS" | "TENSORS" | "TEXTURE_COORDINATES" | "COLOR_SCALARS" => {
                skip_attribute(&mut c, binary, &kw, section_count)?
            }
            "FIELD" => scalars.extend(read_field(&mut c, binary, section_count, points.len())?),
            _ => return Err(c.err_line(format!("unknown keyword '{tok}'"))),
        }
    }
    if points.is_empty() {
        return Err(c.err_line("no POINTS in file"));
    }
    for f in &scalars {
        if f.values.len() != points.len() {
            return Err(c.err_line(format!(
                "POINT_DATA has {} values, the file has {} points",
                f.values.len(),
                points.len()
            )));
        }
    }
    let tets = if kind == "STRUCTURED_GRID" {
        let d = dims.ok_or_else(|| c.err_line("STRUCTURED_GRID without DIMENSIONS"))?;
        if d.iter().try_fold(1usize, |a, &b| a.checked_mul(b)) != Some(points.len()) {
            return Err(c.err_line(format!(
                "DIMENSIONS {}×{}×{} do not match {} points",
                d[0],
                d[1],
                d[2],
                points.len()
            )));
        }
        structured_grid_tets(d[0], d[1], d[2])
    } else {
        let sp = split_cells(path, &c, &conn, &cell_types, points.len())?;
        sp.finish(&mut points, &mut scalars)
    };
    finish_mesh(path, points, tets, scalars)
}

/// A cell's vertex list, as read (indices checked when the cells are split).
type CellList = Vec<Vec<f64>>;
/// The data section a keyword is in: (point data or not, its count).
type Section = Option<(bool, usize)>;

/// `CELLS`: legacy 4.x lists (a count before each cell's vertices) or 5.x
/// `OFFSETS` and `CONNECTIVITY`.
fn read_cells(c: &mut Cursor, binary: bool) -> Result<CellList> {
    let mut conn = Vec::new();
    let a = c.expect_usize("cell count")?;
    let b = c.expect_usize("cell list size")?;
    let save = (c.pos, c.line);
    let next = c.token();
    if next.map(|t| t.eq_ignore_ascii_case("OFFSETS")) == Some(true) {
        // 5.x: a = number of offsets (cells + 1), b = connectivity length.
        let ty = c.expect_token("offset type")?;
        let offsets = read_values(c, binary, ty, a, "cell offsets")?;
        expect_keyword(c, "CONNECTIVITY")?;
        let ty = c.expect_token("connectivity type")?;
        let flat = read_values(c, binary, ty, b, "cell connectivity")?;
        for w in offsets.windows(2) {
            let (s, e) = (to_index(c, w[0], "offset")?, to_index(c, w[1], "offset")?);
            if s < 0 || e < s || e as usize > flat.len() {
                return Err(c.err_line(format!(
                    "cell offsets {s}..{e} are out of order or past the connectivity ({} entries)",
                    flat.len()
                )));
            }
            conn.push(flat[s as usize..e as usize].to_vec());
        }
    } else {
        (c.pos, c.line) = save;
        let flat = read_values(c, binary, "int", b, "cell list")?;
        let mut i = 0;
        for cell in 0..a {
            let k = flat
                .get(i)
                .copied()
                .ok_or_else(|| c.err_line(format!("cell list ends before cell {cell} of {a}")))?;
            let k = to_index(c, k, "cell size")?;
            if k < 0 || i + 1 + k as usize > flat.len() {
                return Err(c.err_line(format!("cell {cell}: size {k} runs past the cell list")));
            }
            conn.push(flat[i + 1..i + 1 + k as usize].to_vec());
            i += 1 + k as usize;
        }
    }
    Ok(conn)
}

/// `SCALARS`: a point field per component (cell data is read past).
fn read_scalars(c: &mut Cursor, binary: bool, section_count: Section) -> Result<Vec<ScalarField>> {
    let mut scalars = Vec::new();
    let name = c.expect_token("scalar name")?.to_string();
    let ty = c.expect_token("scalar type")?;
    let rest = c.rest_of_line().trim().to_string();
    let ncomp = if rest.is_empty() {
        1
    } else {
        rest.parse::<usize>()
            .map_err(|_| c.err_line(format!("bad component count '{rest}'")))?
    };
    if !rest.is_empty() && !(1..=4).contains(&ncomp) {
        return Err(c.err_line(format!("SCALARS component count {ncomp} (must be 1..4)")));
    }
    // LOOKUP_TABLE line (optional in practice).
    let save = (c.pos, c.line);
    if c.token().map(|t| t.eq_ignore_ascii_case("LOOKUP_TABLE")) == Some(true) {
        c.expect_token("lookup table name")?;
    } else {
        // No LOOKUP_TABLE line: data starts here. Step back onto the
        // previous newline so the binary reader's line skip lands here.
        (c.pos, c.line) = (save.0 - 1, save.1 - 1);
    }
    let (is_point, n) =
        section_count.ok_or_else(|| c.err_line("SCALARS outside POINT_DATA/CELL_DATA"))?;
    let v = read_values(c, binary, ty, n.saturating_mul(ncomp), "scalar values")?;
    if is_point {
        scalars.extend(ScalarField::components(&name, &v, ncomp));
    }
    Ok(scalars)
}

/// `LOOKUP_TABLE`: read past (colours of no use here).
fn skip_lookup_table(c: &mut Cursor, binary: bool) -> Result<()> {
    c.expect_token("lookup table name")?;
    let n = c.expect_usize("lookup table size")?;
    if binary {
        read_values(
            c,
            true,
            "unsigned_char",
            n.saturating_mul(4),
            "lookup table",
        )?;
    } else {
        read_values(c, false, "float", n.saturating_mul(4), "lookup table")?;
    }
    Ok(())
}

/// Vectors, normals, tensors, texture coordinates and colour scalars: read past.
fn skip_attribute(c: &mut Cursor, binary: bool, kw: &str, section_count: Section) -> Result<()> {
    c.expect_token("array name")?;
    let (_, n) =
        section_count.ok_or_else(|| c.err_line(format!("{kw} outside POINT_DATA/CELL_DATA")))?;
    let (ncomp, ty) = match kw {
        "VECTORS" | "NORMALS" => (3, c.expect_token("type")?.to_string()),
        "TENSORS" => (9, c.expect_token("type")?.to_string()),
        "TEXTURE_COORDINATES" => {
            let d = c.expect_usize("dimension")?;
            (d, c.expect_token("type")?.to_string())
        }
        _ => {
            let d = c.expect_usize("component count")?;
            (
                d,
                if binary {
                    "unsigned_char".into()
                } else {
                    "float".into()
                },
            )
        }
    };
    read_values(c, binary, &ty, n.saturating_mul(ncomp), "array values")?;
    Ok(())
}

/// `FIELD`: its one-component point arrays as fields (others read past).
fn read_field(
    c: &mut Cursor,
    binary: bool,
    section_count: Section,
    points: usize,
) -> Result<Vec<ScalarField>> {
    let mut scalars = Vec::new();
    c.expect_token("field name")?;
    let narrays = c.expect_usize("array count")?;
    for _ in 0..narrays {
        let name = c.expect_token("array name")?.to_string();
        let ncomp = c.expect_usize("component count")?;
        let ntuples = c.expect_usize("tuple count")?;
        let ty = c.expect_token("array type")?;
        let v = read_values(c, binary, ty, ncomp.saturating_mul(ntuples), "field values")?;
        let is_point = section_count.map(|s| s.0).unwrap_or(false);
        if is_point && ncomp == 1 && ntuples == points {
            scalars.push(ScalarField { name, values: v });
        }
    }
    Ok(scalars)
}

/// An unstructured grid's cells by their checked vertex indices, split into tets.
fn split_cells(
    path: &Path,
    c: &Cursor,
    conn: &CellList,
    cell_types: &[i64],
    np: usize,
) -> Result<CellSplitter> {
    if cell_types.len() != conn.len() {
        return Err(c.err_line(format!(
            "{} CELL_TYPES for {} CELLS",
            cell_types.len(),
            conn.len()
        )));
    }
    let mut sp = CellSplitter::new(np);
    for (cell, (vs, &ty)) in conn.iter().zip(cell_types).enumerate() {
        let mut ids = Vec::with_capacity(vs.len());
        for &v in vs {
            ids.push(check_index(
                path,
                cell,
                to_index(c, v, "vertex index")?,
                np,
            )?);
        }
        add_cell(path, &mut sp, cell, ty, &ids)?;
    }
    Ok(sp)
}

pub fn vtk_type_name(t: i64) -> &'static str {
    match t {
        1 => "vertex",
        2 => "poly vertex",
        3 => "line",
        4 => "poly line",
        5 => "triangle",
        6 => "triangle strip",
        7 => "polygon",
        8 => "pixel",
        9 => "quad",
        10 => "tetra",
        11 => "voxel",
        12 => "hexahedron",
        13 => "wedge",
        14 => "pyramid",
        24 => "quadratic tetra",
        25 => "quadratic hexahedron",
        _ => "unknown",
    }
}

/// Adds one VTK cell (by VTK type id) to the splitter; errors name the cell.
pub fn add_cell(
    path: &Path,
    sp: &mut CellSplitter,
    cell: usize,
    ty: i64,
    ids: &[u32],
) -> Result<()> {
    use crate::error::{Error, Location};
    let want = match ty {
        VTK_TETRA => 4,
        VTK_PYRAMID => 5,
        VTK_WEDGE => 6,
        VTK_HEXAHEDRON | VTK_VOXEL => 8,
        other => {
            return Err(Error::input(path, Location::Cell(cell), format!("unsupported cell type {other} ({}); supported: tetra, voxel, hexahedron, wedge, pyramid", vtk_type_name(other))));
        }
    };
    if ids.len() != want {
        return Err(Error::input(
            path,
            Location::Cell(cell),
            format!("cell type {ty} needs {want} vertices, has {}", ids.len()),
        ));
    }
    let mut a = [0u32; 8];
    a[..want].copy_from_slice(ids);
    match ty {
        VTK_TETRA => sp.tet([a[0], a[1], a[2], a[3]]),
        VTK_PYRAMID => sp.pyramid([a[0], a[1], a[2], a[3], a[4]]),
        VTK_WEDGE => sp.wedge([a[0], a[1], a[2], a[3], a[4], a[5]]),
        VTK_VOXEL => sp.voxel(a),
        _ => sp.hexahedron(a),
    }
    Ok(())
}

/// A tet mesh as VTK's legacy ASCII unstructured grid, with one point scalar
/// (`name`, `values`): what the readers here read back (the peer's and the
/// stability suite's meshes).
pub fn ascii_text(
    title: &str,
    points: &[DVec3],
    tets: &[[u32; 4]],
    scalar: (&str, &[f64]),
) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(64 * (points.len() + tets.len()));
    let _ = writeln!(
        s,
        "# vtk DataFile Version 3.0\n{title}\nASCII\nDATASET UNSTRUCTURED_GRID"
    );
    let _ = writeln!(s, "POINTS {} double", points.len());
    for p in points {
        let _ = writeln!(s, "{:e} {:e} {:e}", p.x, p.y, p.z);
    }
    let _ = writeln!(s, "CELLS {} {}", tets.len(), 5 * tets.len());
    for c in tets {
        let _ = writeln!(s, "4 {} {} {} {}", c[0], c[1], c[2], c[3]);
    }
    let _ = writeln!(s, "CELL_TYPES {}", tets.len());
    for _ in tets {
        s.push_str("10\n");
    }
    let (name, values) = scalar;
    let _ = writeln!(
        s,
        "POINT_DATA {}\nSCALARS {name} double 1\nLOOKUP_TABLE default",
        points.len()
    );
    for v in values {
        let _ = writeln!(s, "{v:e}");
    }
    s
}
