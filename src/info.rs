//! `cellproj info`: a mesh summary, as text or JSON.

use crate::mesh::TetMesh;
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Debug, Serialize)]
pub struct MeshInfo {
    pub source: String,
    pub tets: usize,
    pub points: usize,
    pub bounds: [f64; 6],
    pub scalars: BTreeMap<String, [f64; 2]>,
    pub reoriented: usize,
    pub degenerate: usize,
    pub boundary_faces: usize,
    /// Whether the mesh is convex (MPVO's face order is then exact), and why.
    pub convex: bool,
    pub convexity: String,
    pub max_edge: f64,
    pub load_ms: f64,
    /// The mesh's bytes in host memory (`TetMesh::bytes`: f64 points, u32
    /// cells and neighbours, flags, f64 scalars).
    pub mesh_bytes: usize,
    /// This process's peak resident memory so far (the read, the checks).
    pub peak_rss_bytes: Option<u64>,
}

impl MeshInfo {
    /// Loads a mesh (timed) and summarizes it.
    pub fn of(source: &crate::scene::MeshSource) -> crate::Result<MeshInfo> {
        let t0 = std::time::Instant::now();
        let mesh = source.load()?;
        Ok(MeshInfo::new(
            source.describe(),
            &mesh,
            t0.elapsed().as_secs_f64() * 1e3,
        ))
    }

    pub fn new(source: String, mesh: &TetMesh, load_ms: f64) -> MeshInfo {
        let convexity = crate::visibility::convexity(mesh);
        MeshInfo {
            source,
            tets: mesh.tets.len(),
            points: mesh.points.len(),
            bounds: mesh.bounds(),
            scalars: mesh
                .scalars
                .iter()
                .map(|f| (f.name.clone(), f.range()))
                .collect(),
            reoriented: mesh.report.reoriented,
            degenerate: mesh.report.degenerate,
            boundary_faces: mesh.boundary_faces().len(),
            convex: convexity.convex,
            convexity: convexity.why,
            max_edge: mesh.max_edge_length(),
            load_ms,
            mesh_bytes: mesh.bytes(),
            peak_rss_bytes: crate::mem::peak_rss_bytes(),
        }
    }

    pub fn text(&self) -> String {
        let b = self.bounds;
        let mut s = format!(
            "{}\n  tets            {}\n  points          {}\n  bounds          [{:.6}, {:.6}] × [{:.6}, {:.6}] × [{:.6}, {:.6}]\n  boundary faces  {}\n  convex          {} ({})\n  reoriented      {}\n  degenerate      {}\n  max edge        {:.6}\n  loaded in       {:.1} ms\n  in memory       {:.1} MB ({:.1} bytes a tet){}\n  scalars",
            self.source, self.tets, self.points, b[0], b[3], b[1], b[4], b[2], b[5], self.boundary_faces, if self.convex { "yes" } else { "no" }, self.convexity, self.reoriented, self.degenerate, self.max_edge, self.load_ms,
            self.mesh_bytes as f64 / 1e6,
            self.mesh_bytes as f64 / self.tets.max(1) as f64,
            self.peak_rss_bytes.map_or(String::new(), |p| format!("; peak resident {:.1} MB", p as f64 / 1e6))
        );
        if self.scalars.is_empty() {
            s.push_str("         (none)");
        }
        for (name, r) in &self.scalars {
            s.push_str(&format!("\n    {name:<16} [{:.6}, {:.6}]", r[0], r[1]));
        }
        s
    }
}
