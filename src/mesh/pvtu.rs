//! VTK's partitioned unstructured grid (`.pvtu`, as ParaView writes it): an XML
//! file naming its `.vtu` pieces. One process reads every piece and merges them
//! ([`read`]); under MPI each rank reads its own share ([`pieces`], then
//! [`merge`] of those). Pieces repeat the points on their common faces; the
//! merge makes one point of each repeated position (exactly equal coordinates),
//! so cells of different pieces share faces again.

use super::cursor::read_text;
use super::{ScalarField, TetMesh};
use crate::error::{Error, Location, Result};
use glam::DVec3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The most pieces a `.pvtu` may name.
pub const MAX_PIECES: usize = 1 << 20;

/// The `.vtu` files a `.pvtu` names, in its order, relative to its directory.
pub fn pieces(path: &Path) -> Result<Vec<PathBuf>> {
    let text = read_text(path)?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| {
        Error::input(
            path,
            Location::Line(e.pos().row as usize),
            format!("XML: {e}"),
        )
    })?;
    let at = |n: roxmltree::Node, msg: String| {
        let line = doc.text_pos_at(n.range().start).row as usize;
        Error::input(path, Location::Line(line), msg)
    };
    let root = doc.root_element();
    if !root.has_tag_name("VTKFile") || root.attribute("type") != Some("PUnstructuredGrid") {
        return Err(at(
            root,
            "not a VTK PUnstructuredGrid file (<VTKFile type=\"PUnstructuredGrid\">)".into(),
        ));
    }
    let grid = root
        .children()
        .find(|n| n.has_tag_name("PUnstructuredGrid"))
        .ok_or_else(|| at(root, "no <PUnstructuredGrid>".into()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for piece in grid.children().filter(|n| n.has_tag_name("Piece")) {
        let source = piece
            .attribute("Source")
            .filter(|s| !s.is_empty())
            .ok_or_else(|| at(piece, "a <Piece> without a Source".into()))?;
        if out.len() == MAX_PIECES {
            return Err(at(piece, format!("more than {MAX_PIECES} pieces")));
        }
        out.push(dir.join(source));
    }
    if out.is_empty() {
        return Err(at(
            grid,
            "no <Piece Source=…> in the <PUnstructuredGrid>".into(),
        ));
    }
    Ok(out)
}

/// Every piece read and merged: the whole mesh, as one process holds it.
pub fn read(path: &Path) -> Result<TetMesh> {
    let parts = pieces(path)?
        .iter()
        .map(|p| super::vtu::read(p))
        .collect::<Result<Vec<_>>>()?;
    merge(&path.display().to_string(), parts)
}

/// One index for each distinct position (exactly equal coordinates), in the
/// order first seen: how pieces (and, under MPI, the parts of a brick that
/// come from different ranks) share their repeated points again.
#[derive(Debug, Default)]
pub struct Positions {
    index: HashMap<[u64; 3], u32>,
}

impl Positions {
    /// The index of `p`, and whether it is new (the caller appends its data).
    pub fn index(&mut self, p: DVec3) -> (u32, bool) {
        let next = self.index.len() as u32;
        let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
        let id = *self.index.entry(key).or_insert(next);
        (id, id == next)
    }
}

/// Pieces as one mesh: a point for each distinct position, the cells of every
/// piece in order, and the fields every piece has (a field some piece lacks
/// is dropped).
pub fn merge(name: &str, parts: Vec<TetMesh>) -> Result<TetMesh> {
    let mut positions = Positions::default();
    let mut points: Vec<DVec3> = Vec::new();
    let mut tets = Vec::new();
    let names: Vec<String> = match parts.first() {
        Some(first) => first
            .scalars
            .iter()
            .map(|f| f.name.clone())
            .filter(|n| parts.iter().all(|p| p.scalars.iter().any(|f| &f.name == n)))
            .collect(),
        None => Vec::new(),
    };
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for part in &parts {
        let fields: Vec<&ScalarField> = names
            .iter()
            .filter_map(|n| part.scalars.iter().find(|f| &f.name == n))
            .collect();
        let ids: Vec<u32> = part
            .points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let (id, new) = positions.index(*p);
                if new {
                    points.push(*p);
                    for (v, f) in values.iter_mut().zip(&fields) {
                        v.push(f.values[i]);
                    }
                }
                id
            })
            .collect();
        tets.extend(part.tets.iter().map(|t| t.map(|v| ids[v as usize])));
    }
    let scalars = names
        .into_iter()
        .zip(values)
        .map(|(name, values)| ScalarField { name, values })
        .collect();
    TetMesh::new(name, points, tets, scalars)
}
