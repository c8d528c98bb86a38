//! What the ranks send each other (`--features mpi`): a step's agreement on
//! whether any rank failed (so a failure ends every rank, never a hang), bytes
//! from one rank to all, and a brick's cells.

use super::bricks::Node;
use super::clip::Cells;
use crate::error::{Error, Result};
use crate::mesh::{ScalarField, TetMesh};
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::os::raw::c_int;

/// The same error on every rank, or every rank's own value: `r` is this
/// rank's outcome of a step every rank takes.
pub(super) fn agree<T>(world: &SimpleCommunicator, r: Result<T>) -> Result<T> {
    let code: c_int = r.as_ref().err().map_or(0, |e| e.exit_code().max(1));
    let mut worst: c_int = 0;
    world.all_reduce_into(&code, &mut worst, SystemOperation::max());
    if worst == 0 {
        return r;
    }
    let mine = if code != 0 { world.rank() } else { c_int::MAX };
    let mut first: c_int = 0;
    world.all_reduce_into(&mine, &mut first, SystemOperation::min());
    // The failing rank's message, to every rank (rank 0 prints it).
    let text = match &r {
        Err(e) if world.rank() == first => format!("{e:#}"),
        _ => String::new(),
    };
    let message = broadcast_bytes(world, first, text.into_bytes());
    let message = String::from_utf8_lossy(&message).into_owned();
    let mut status: c_int = code;
    world.process_at_rank(first).broadcast_into(&mut status);
    match r {
        Err(e) if world.rank() == first && first == 0 => Err(e),
        _ => {
            let text = format!("rank {first} of {}: {message}", world.size());
            Err(if status == 2 {
                Error::usage(text)
            } else {
                Error::Device(text)
            })
        }
    }
}

/// Rank 0's tree of bricks (`tree` there), to every rank.
pub(super) fn broadcast_tree(world: &SimpleCommunicator, tree: Option<&Node>) -> Result<Node> {
    let mut numbers = Vec::new();
    if let Some(t) = tree {
        t.to_numbers(&mut numbers);
    }
    let bytes: Vec<u8> = numbers.iter().flat_map(|x| x.to_le_bytes()).collect();
    let bytes = broadcast_bytes(world, 0, bytes);
    let numbers: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
        .collect();
    Node::from_numbers(&numbers, &mut 0)
        .ok_or_else(|| Error::Device("the k-d tree did not arrive whole".into()))
}

/// `bytes` of rank `from`, to every rank.
pub(super) fn broadcast_bytes(
    world: &SimpleCommunicator,
    from: c_int,
    mut bytes: Vec<u8>,
) -> Vec<u8> {
    let p = world.process_at_rank(from);
    let mut len = bytes.len() as u64;
    p.broadcast_into(&mut len);
    bytes.resize(len as usize, 0);
    if len > 0 {
        // (Open MPI refuses an empty buffer's dangling pointer.)
        p.broadcast_into(&mut bytes[..]);
    }
    bytes
}

/// What rank 0 sends a rank: its brick's cells, renumbered to the points they
/// use, and the scalar's values there.
pub(super) struct Brick {
    pub points: Vec<f64>,
    pub tets: Vec<u32>,
    pub field: Vec<f64>,
}

impl Brick {
    pub(super) fn of(cells: &Cells, tets: &[[u32; 4]]) -> Brick {
        let mut local = std::collections::HashMap::new();
        let (mut points, mut field) = (Vec::new(), Vec::new());
        let mut out = Vec::with_capacity(tets.len() * 4);
        for &v in tets.iter().flatten() {
            let next = local.len() as u32;
            let id = *local.entry(v).or_insert_with(|| {
                points.extend_from_slice(&cells.points[v as usize].to_array());
                if let Some(f) = cells.fields.first() {
                    field.push(f[v as usize]);
                }
                next
            });
            out.push(id);
        }
        Brick {
            points,
            tets: out,
            field,
        }
    }

    /// Bricks (each numbering its own points) as one: a point for each
    /// distinct position, as [`crate::mesh::pvtu::merge`] makes them.
    pub(super) fn merged(parts: Vec<Brick>) -> Brick {
        let mut positions = crate::mesh::pvtu::Positions::default();
        let mut out = Brick {
            points: Vec::new(),
            tets: Vec::new(),
            field: Vec::new(),
        };
        for part in parts {
            let ids: Vec<u32> = part
                .points
                .chunks_exact(3)
                .enumerate()
                .map(|(i, p)| {
                    let (id, new) = positions.index(glam::DVec3::new(p[0], p[1], p[2]));
                    if new {
                        out.points.extend_from_slice(p);
                        if let Some(&f) = part.field.get(i) {
                            out.field.push(f);
                        }
                    }
                    id
                })
                .collect();
            out.tets.extend(part.tets.iter().map(|&v| ids[v as usize]));
        }
        out
    }

    /// The brick as a mesh (its checks included); `None` when it has no cell to draw.
    pub(super) fn mesh(self, name: &str, field: &str) -> Result<Option<TetMesh>> {
        if self.tets.is_empty() {
            return Ok(None);
        }
        let points = self
            .points
            .chunks_exact(3)
            .map(|p| glam::DVec3::new(p[0], p[1], p[2]))
            .collect();
        let tets = self
            .tets
            .chunks_exact(4)
            .map(|t| [t[0], t[1], t[2], t[3]])
            .collect();
        let scalars = if self.field.is_empty() {
            Vec::new()
        } else {
            vec![ScalarField {
                name: field.to_string(),
                values: self.field,
            }]
        };
        let mesh = TetMesh::new(name, points, tets, scalars)?;
        Ok(mesh.degenerate.iter().any(|&d| !d).then_some(mesh))
    }

    /// The sizes, then each array that is not empty (Open MPI refuses an
    /// empty buffer's dangling pointer).
    pub(super) fn send(&self, world: &SimpleCommunicator, to: c_int) {
        let p = world.process_at_rank(to);
        let sizes = [
            self.points.len() as u64,
            self.tets.len() as u64,
            self.field.len() as u64,
        ];
        p.send(&sizes[..]);
        if !self.tets.is_empty() {
            p.send(&self.points[..]);
            p.send(&self.tets[..]);
        }
        if !self.field.is_empty() {
            p.send(&self.field[..]);
        }
    }

    pub(super) fn receive(world: &SimpleCommunicator) -> Brick {
        let p = world.process_at_rank(0);
        let mut sizes = [0u64; 3];
        p.receive_into(&mut sizes[..]);
        let mut b = Brick {
            points: vec![0.0; sizes[0] as usize],
            tets: vec![0; sizes[1] as usize],
            field: vec![0.0; sizes[2] as usize],
        };
        if !b.tets.is_empty() {
            p.receive_into(&mut b.points[..]);
            p.receive_into(&mut b.tets[..]);
        }
        if !b.field.is_empty() {
            p.receive_into(&mut b.field[..]);
        }
        b
    }
}
