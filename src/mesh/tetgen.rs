//! TetGen `.node` / `.ele`: given either file, the other is found beside it
//! (same stem). Node attributes become point scalars `attr0`, `attr1`, …
//! Comments start with `#`. Index base (0 or 1) is taken from the first node.

use super::cursor::{check_index, finish_mesh, plausible_count, read_file, Cursor};
use super::{ScalarField, TetMesh};
use crate::error::{Error, Location, Result};
use glam::DVec3;
use std::path::Path;

pub fn read(path: &Path) -> Result<TetMesh> {
    let node_path = path.with_extension("node");
    let ele_path = path.with_extension("ele");
    let node_data = read_file(&node_path)?;
    let mut c = Cursor::over(&node_path, &node_data).with_comments(b'#');
    let n = c.expect_usize("node count")?;
    let dim = c.expect_usize("dimension")?;
    if dim != 3 {
        return Err(c.err_line(format!("dimension {dim} (TetGen meshes are 3D)")));
    }
    let nattr = c.expect_usize("attribute count")?;
    let nmark = c.expect_usize("boundary marker flag")?;
    if nattr > 64 || nmark > 1 {
        return Err(c.err_line(format!(
            "implausible header: {nattr} attributes, marker flag {nmark}"
        )));
    }
    plausible_count(&c, n, 2 * (4 + nattr + nmark), "node")?;
    let mut points = Vec::with_capacity(n);
    let mut attrs = vec![Vec::with_capacity(n); nattr];
    let mut base = 0i64;
    for i in 0..n {
        let id = c.expect_i64("node index")?;
        if i == 0 {
            base = id;
            if base != 0 && base != 1 {
                return Err(c.err_line(format!("first node index {id} (must be 0 or 1)")));
            }
        }
        if id != base + i as i64 {
            return Err(c.err_line(format!("node index {id}, expected {}", base + i as i64)));
        }
        points.push(DVec3::new(
            c.expect_f64("x")?,
            c.expect_f64("y")?,
            c.expect_f64("z")?,
        ));
        for a in attrs.iter_mut() {
            a.push(c.expect_f64("node attribute")?);
        }
        for _ in 0..nmark {
            c.expect_i64("boundary marker")?;
        }
    }
    let ele_data = read_file(&ele_path)?;
    let mut e = Cursor::over(&ele_path, &ele_data).with_comments(b'#');
    let nt = e.expect_usize("tetrahedron count")?;
    let npt = e.expect_usize("nodes per tetrahedron")?;
    let nreg = e.expect_usize("region attribute count")?;
    if npt != 4 && npt != 10 {
        return Err(e.err_line(format!("{npt} nodes per tetrahedron (4 or 10)")));
    }
    if nreg > 64 {
        return Err(e.err_line(format!("implausible region attribute count {nreg}")));
    }
    plausible_count(&e, nt, 2 * (1 + npt + nreg), "tetrahedron")?;
    let mut tets = Vec::with_capacity(nt);
    for cell in 0..nt {
        e.expect_i64("tetrahedron index")?;
        let mut t = [0u32; 4];
        for k in 0..npt {
            let v = e.expect_i64("vertex index")?;
            let idx = check_index(&ele_path, cell, v - base, n).map_err(|_| {
                Error::input(
                    &ele_path,
                    Location::Line(e.line),
                    format!("cell {cell}: vertex index {v} out of range ({n} nodes, base {base})"),
                )
            })?;
            if let Some(slot) = t.get_mut(k) {
                *slot = idx; // 10-node tets: the first four are the corners
            }
        }
        for _ in 0..nreg {
            e.expect_f64("region attribute")?;
        }
        tets.push(t);
    }
    let scalars = attrs
        .into_iter()
        .enumerate()
        .map(|(k, values)| ScalarField {
            name: format!("attr{k}"),
            values,
        })
        .collect();
    finish_mesh(path, points, tets, scalars)
}
