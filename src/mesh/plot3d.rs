//! PLOT3D whole (single-grid), 3D, binary grid and solution files.
//!
//! Endianness is detected from the dimensions; Fortran record markers are
//! detected too (a first int of 12 followed by three dims and another 12);
//! coordinates may be float32 or float64 (told apart by the file size); trailing
//! padding is accepted. Scalars from the solution's conserved variables
//! `q = (ρ, ρu, ρv, ρw, e)`: `density` = ρ, `velocity_magnitude` = |ρu|/ρ,
//! `pressure` = (γ − 1)(e − ½ρ|u|²) with γ = 1.4.

use super::cells::structured_grid_tets;
use super::cursor::{finish_mesh, read_file, Cursor};
use super::{ScalarField, TetMesh};
use crate::error::{Error, Location, Result};
use glam::DVec3;
use std::path::Path;

pub const GAMMA: f64 = 1.4;

#[derive(Debug, Clone, Copy)]
struct Layout {
    big_endian: bool,
    markers: bool,
    dims: [usize; 3],
}

fn int_at(d: &[u8], off: usize, be: bool) -> Option<i64> {
    let b: [u8; 4] = d.get(off..off + 4)?.try_into().ok()?;
    Some(if be {
        i32::from_be_bytes(b)
    } else {
        i32::from_le_bytes(b)
    } as i64)
}

/// Finds the byte order and record-marker convention from the dimensions.
fn detect(path: &Path, d: &[u8], min_bytes_per_point: usize) -> Result<Layout> {
    if d.len() < 12 {
        return Err(Error::input(
            path,
            Location::Byte(d.len() as u64),
            format!("truncated: {} bytes, a PLOT3D header needs 12", d.len()),
        ));
    }
    let mut seen = Vec::new();
    for markers in [true, false] {
        for be in [true, false] {
            let base = if markers { 4 } else { 0 };
            if markers && (int_at(d, 0, be) != Some(12) || int_at(d, 16, be) != Some(12)) {
                continue;
            }
            let dims: Option<Vec<i64>> = (0..3).map(|k| int_at(d, base + 4 * k, be)).collect();
            let Some(dims) = dims else { continue };
            seen.push(format!("{:?}", dims));
            if dims.iter().any(|&x| !(1..=(1 << 24)).contains(&x)) {
                continue;
            }
            let n = dims.iter().map(|&x| x as u128).product::<u128>();
            let header = if markers { 20 } else { 12 };
            if (header as u128) + n * min_bytes_per_point as u128 > d.len() as u128 {
                continue;
            }
            return Ok(Layout {
                big_endian: be,
                markers,
                dims: [dims[0] as usize, dims[1] as usize, dims[2] as usize],
            });
        }
    }
    Err(Error::input(
        path,
        Location::Byte(0),
        format!(
            "no byte order gives dimensions that fit the file ({} bytes; read as {}); is it a whole 3D binary PLOT3D file?",
            d.len(),
            seen.join(" or ")
        ),
    ))
}

fn read_reals(c: &mut Cursor, be: bool, f64s: bool, count: usize, what: &str) -> Result<Vec<f64>> {
    c.need(count, if f64s { 8 } else { 4 }, what)?;
    let mut v = Vec::with_capacity(count);
    for _ in 0..count {
        v.push(if f64s {
            c.f64_at(be, what)?
        } else {
            c.f32_at(be, what)? as f64
        });
    }
    Ok(v)
}

fn skip_marker(c: &mut Cursor, l: &Layout, expect: usize, what: &str) -> Result<()> {
    if l.markers {
        let m = c.u32_at(l.big_endian, what)? as usize;
        if m != expect {
            return Err(c.err_byte(format!(
                "Fortran record marker {m}, expected {expect} ({what})"
            )));
        }
    }
    Ok(())
}

pub fn read(path: &Path, solution: Option<&Path>) -> Result<TetMesh> {
    let data = read_file(path)?;
    let l = detect(path, &data, 12)?;
    let n = l.dims[0] * l.dims[1] * l.dims[2];
    let mut c = Cursor::over(path, &data);
    skip_marker(&mut c, &l, 12, "dimensions record")?;
    for _ in 0..3 {
        c.i32_at(l.big_endian, "dimension")?;
    }
    skip_marker(&mut c, &l, 12, "dimensions record end")?;
    // float64 when the rest holds at least 3n doubles and is not exactly 3n
    // floats (or 3n floats plus an IBLANK int per point).
    let rest = c.remaining().saturating_sub(if l.markers { 8 } else { 0 });
    let f64s = rest >= 24 * n && rest != 12 * n && rest != 16 * n;
    let rsize = if f64s { 8 } else { 4 };
    skip_marker(&mut c, &l, 3 * n * rsize, "coordinates record")?;
    let xyz = read_reals(&mut c, l.big_endian, f64s, 3 * n, "grid coordinates")?;
    let points: Vec<DVec3> = (0..n)
        .map(|i| DVec3::new(xyz[i], xyz[n + i], xyz[2 * n + i]))
        .collect();
    let tets = structured_grid_tets(l.dims[0], l.dims[1], l.dims[2]);
    let scalars = match solution {
        Some(q) => read_solution(q, &l, n, f64s)?,
        None => Vec::new(),
    };
    finish_mesh(path, points, tets, scalars)
}

fn read_solution(path: &Path, grid: &Layout, n: usize, f64s: bool) -> Result<Vec<ScalarField>> {
    let data = read_file(path)?;
    let l = detect(path, &data, 20)?;
    if l.dims != grid.dims {
        return Err(Error::input(
            path,
            Location::Byte(if l.markers { 4 } else { 0 }),
            format!(
                "solution dimensions {:?} do not match the grid's {:?}",
                l.dims, grid.dims
            ),
        ));
    }
    let rsize = if f64s { 8 } else { 4 };
    let mut c = Cursor::over(path, &data);
    skip_marker(&mut c, &l, 12, "dimensions record")?;
    for _ in 0..3 {
        c.i32_at(l.big_endian, "dimension")?;
    }
    skip_marker(&mut c, &l, 12, "dimensions record end")?;
    skip_marker(&mut c, &l, 4 * rsize, "conditions record")?;
    let _conditions = read_reals(&mut c, l.big_endian, f64s, 4, "mach, alpha, re, time")?;
    skip_marker(&mut c, &l, 4 * rsize, "conditions record end")?;
    skip_marker(&mut c, &l, 5 * n * rsize, "solution record")?;
    let q = read_reals(&mut c, l.big_endian, f64s, 5 * n, "solution values")?;
    // Trailing bytes (padding, a closing marker) are accepted.
    let mut density = Vec::with_capacity(n);
    let mut pressure = Vec::with_capacity(n);
    let mut speed = Vec::with_capacity(n);
    for i in 0..n {
        let rho = q[i];
        let m = DVec3::new(q[n + i], q[2 * n + i], q[3 * n + i]);
        let e = q[4 * n + i];
        let u = if rho != 0.0 { m / rho } else { DVec3::ZERO };
        density.push(rho);
        speed.push(u.length());
        pressure.push((GAMMA - 1.0) * (e - 0.5 * rho * u.length_squared()));
    }
    // The solution's values are the solution file's fault, not the grid's.
    for (name, v) in [
        ("density", &density),
        ("pressure", &pressure),
        ("velocity_magnitude", &speed),
    ] {
        if let Some(i) = v.iter().position(|x| !(x.abs() <= super::MAX_COORDINATE)) {
            return Err(Error::input(
                path,
                Location::Point(i),
                format!(
                    "{name} is {:e}: not finite or beyond ±{:e}",
                    v[i],
                    super::MAX_COORDINATE
                ),
            ));
        }
    }
    Ok(vec![
        ScalarField {
            name: "density".into(),
            values: density,
        },
        ScalarField {
            name: "pressure".into(),
            values: pressure,
        },
        ScalarField {
            name: "velocity_magnitude".into(),
            values: speed,
        },
    ])
}
