//! Deterministic synthetic meshes with analytic fields.
//!
//! - `cube:N` — the unit cube `[0,1]³`, `N³` cells × 6 tets (Kuhn split),
//!   fields `lin = x + 2y + 3z` and `one = 1`.
//! - `sphere:N` — the unit ball: the grid of `[-1,1]³` with `N³` cells mapped onto the
//!   ball by `p ↦ p·‖p‖∞/‖p‖₂`, fields `radius = ‖p‖` and `shell = exp(−((‖p‖−0.6)/0.15)²)`.
//! - `orbital:N` — the box `[-1,1]³`, `N³` cells, a hydrogen 3d_z²-like orbital:
//!   `psi = (3z² − r²)·exp(−r/0.3)/norm` (in [-1, 1]) and `density = psi²`.
//!
//! - `heatsink:N` — a heat sink of boxes, non-convex: a base plate (the lower
//!   quarter of `[0,1]³` in z) carrying fins two cells thick with gaps of two
//!   cells along x, on the grid of `N³` cells (N a multiple of 4, default 16);
//!   field `temperature = 1 − 0.6·z − 0.3·|x − ½|`, hottest at the base's middle.
//!
//! `sphere` and `orbital` default to N = 29: 6·29³ = 146,334 tets, close to the
//! 148,955 of the paper's synthetic data sets.

use crate::error::{Error, Result};
use crate::mesh::cells::structured_grid_tets;
use crate::mesh::{ScalarField, TetMesh};
use glam::DVec3;

pub const DEFAULT_N: usize = 29;
pub const CUBE_DEFAULT_N: usize = 8;
/// The largest N accepted (6·N³ tets): 6·200³ = 48M tets (cube:180, 35M, is
/// the size of the Agulhas ocean mesh); what the machine cannot hold is refused
/// up front by the memory check.
pub const MAX_N: usize = 200;
pub const NAMES: &str = "cube[:N], sphere[:N], orbital[:N], heatsink[:N]";
pub const HEATSINK_DEFAULT_N: usize = 16;

/// The built-in scene of `cellproj render` without arguments.
pub const DEFAULT_SCENE: &str = "orbital";

fn grid(n: usize, lo: f64, hi: f64) -> Vec<DVec3> {
    let m = n + 1;
    let mut pts = crate::mem::backed_room(m * m * m);
    let h = (hi - lo) / n as f64;
    for k in 0..m {
        for j in 0..m {
            for i in 0..m {
                pts.push(DVec3::new(
                    lo + i as f64 * h,
                    lo + j as f64 * h,
                    lo + k as f64 * h,
                ));
            }
        }
    }
    pts
}

/// Parses `name[:N]` and builds the mesh.
pub fn build(spec: &str) -> Result<TetMesh> {
    let (name, n) = match spec.split_once(':') {
        Some((a, b)) => {
            let n: usize = b.trim().parse().map_err(|_| {
                Error::usage(format!(
                    "synthetic scene '{spec}': '{b}' is not a cell count"
                ))
            })?;
            (a.trim(), Some(n))
        }
        None => (spec.trim(), None),
    };
    let default = match name {
        "cube" => CUBE_DEFAULT_N,
        "heatsink" => HEATSINK_DEFAULT_N,
        _ => DEFAULT_N,
    };
    let n = n.unwrap_or(default);
    if n == 0 || n > MAX_N {
        return Err(Error::usage(format!(
            "synthetic scene '{spec}': N must be 1..={MAX_N}"
        )));
    }
    // Measured: about 110 bytes a tet (points, tets, adjacency, scalars).
    crate::mem::check(
        &format!("synthetic scene '{spec}'"),
        6.0 * (n as f64).powi(3) * 110.0,
    )?;
    let mut tets = structured_grid_tets(n + 1, n + 1, n + 1);
    if name == "heatsink" {
        if n % 4 != 0 {
            return Err(Error::usage(format!(
                "synthetic scene '{spec}': the heat sink's N must be a multiple of 4"
            )));
        }
        // Tets come 6 to a cell, cells with i fastest, then j, then k.
        let keep = |t: usize| {
            let c = t / 6;
            let (i, k) = (c % n, c / (n * n));
            k < n / 4 || i % 4 < 2
        };
        tets = tets
            .into_iter()
            .enumerate()
            .filter(|&(t, _)| keep(t))
            .map(|(_, v)| v)
            .collect();
    }
    let (points, scalars) = match name {
        "cube" => cube_field(n),
        "sphere" => sphere_field(n),
        "orbital" => orbital_field(n),
        "heatsink" => heatsink_field(n),
        other => {
            return Err(Error::usage(format!(
                "unknown synthetic scene '{other}' (known: {NAMES})"
            )))
        }
    };
    TetMesh::new(&format!("synthetic {name}:{n}"), points, tets, scalars)
}

/// The unit cube, with the linear field `lin` = x + 2y + 3z and the constant `one`.
fn cube_field(n: usize) -> (Vec<DVec3>, Vec<ScalarField>) {
    let p = grid(n, 0.0, 1.0);
    let mut lin = crate::mem::backed_room(p.len());
    lin.extend(p.iter().map(|p| p.x + 2.0 * p.y + 3.0 * p.z));
    let one = crate::mem::backed_vec(p.len(), 1.0);
    (p, vec![field("lin", lin), field("one", one)])
}

/// The cube [−1, 1]³ pushed out to the unit ball, with `radius` and a Gaussian `shell` at 0.6.
fn sphere_field(n: usize) -> (Vec<DVec3>, Vec<ScalarField>) {
    let p: Vec<DVec3> = grid(n, -1.0, 1.0)
        .into_iter()
        .map(|p| {
            let l = p.length();
            if l == 0.0 {
                p
            } else {
                p * (p.abs().max_element() / l)
            }
        })
        .collect();
    let radius: Vec<f64> = p.iter().map(|p| p.length()).collect();
    let shell = radius
        .iter()
        .map(|r| (-((r - 0.6) / 0.15).powi(2)).exp())
        .collect();
    (p, vec![field("radius", radius), field("shell", shell)])
}

/// A d-orbital-like field on [−1, 1]³: `psi` (normalized to ±1) and its square `density`.
fn orbital_field(n: usize) -> (Vec<DVec3>, Vec<ScalarField>) {
    let p = grid(n, -1.0, 1.0);
    let raw: Vec<f64> = p
        .iter()
        .map(|p| (3.0 * p.z * p.z - p.length_squared()) * (-p.length() / 0.3).exp())
        .collect();
    let norm = raw
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let psi: Vec<f64> = raw.iter().map(|v| v / norm).collect();
    let density = psi.iter().map(|v| v * v).collect();
    (p, vec![field("density", density), field("psi", psi)])
}

/// The heat sink's points (its fins are the kept tets): `temperature`, falling along z and away from x = 0.5.
fn heatsink_field(n: usize) -> (Vec<DVec3>, Vec<ScalarField>) {
    let p = grid(n, 0.0, 1.0);
    let t = p
        .iter()
        .map(|p| 1.0 - 0.6 * p.z - 0.3 * (p.x - 0.5).abs())
        .collect();
    (p, vec![field("temperature", t)])
}

/// A named point field.
fn field(name: &str, values: Vec<f64>) -> ScalarField {
    ScalarField {
        name: name.into(),
        values,
    }
}
