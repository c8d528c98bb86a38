//! The room of the hull pre-pass's corners in the modern path's buffers
//! (glsl/modern_corner.glsl): whether a scene gets one, and how large. 4 corners a
//! cell; 4 vec4s a corner with interpolated terms (its position and in-plane mask,
//! the faces' numerators and denominators, the ray frame and scalar), 1 without.

use crate::error::{Error, Result};
use crate::gpu::{AttrFormat, Place, VertexAttr, VertexBinding};
use crate::knobs::{HullCorners, Knobs, Segment};
use crate::optics::Model;

/// Bytes of corners a cell, `vec4s` a corner.
pub fn per_cell(vec4s: u32) -> u64 {
    4 * vec4s as u64 * 16
}

/// Where the hull pass's corners are computed.
#[derive(Debug, Clone, PartialEq)]
pub enum HullCornerRoom {
    /// Ahead, by the pre-pass, into a storage range a chunk of cells: their
    /// places once uploaded (one a chunk).
    Room {
        vec4s: u32,
        bytes: u64,
        places: Vec<Place>,
    },
    /// In the vertex stage, and why (the report's note), where the path draws
    /// hulls at all.
    Vertex(Option<String>),
}

impl HullCornerRoom {
    /// The room for `cells` where the path draws the hull pass (`hull_pass`) and
    /// the model draws hulls, the corners are asked ahead and, for a sorted draw
    /// (bound as one chunk), fit one storage binding of `binding` bytes; else
    /// why not. A chunked draw binds them a chunk at a time, like the planes.
    pub fn of(
        hull_pass: bool,
        knobs: &Knobs,
        (model, segment, sorted): (Model, Segment, bool),
        cells: usize,
        binding: u64,
    ) -> HullCornerRoom {
        if !hull_pass || model.spec().isosurfaces {
            return HullCornerRoom::Vertex(None);
        }
        if knobs.hull_corners == HullCorners::Vertex {
            return HullCornerRoom::Vertex(Some(
                "hull corners: computed in the vertex stage (--hull-corners vertex)".into(),
            ));
        }
        let vec4s = if segment == Segment::Interpolated {
            4
        } else {
            1
        };
        let bytes = cells as u64 * per_cell(vec4s);
        if sorted && bytes > binding {
            return HullCornerRoom::Vertex(Some(format!(
                "hull corners: computed in the vertex stage: the pre-pass's {} MB of corners would pass maxStorageBufferRange's {} MB (a sorted draw binds them whole)",
                bytes >> 20,
                binding >> 20
            )));
        }
        HullCornerRoom::Room {
            vec4s,
            bytes,
            places: Vec::new(),
        }
    }

    /// In the vertex stage where the cells are read by address across
    /// `chunks` chunks (the pre-pass's corners are bound a chunk at a time).
    pub fn read_by_address(self, chunks: u32) -> HullCornerRoom {
        match self {
            HullCornerRoom::Room { .. } => HullCornerRoom::Vertex(Some(format!(
                "hull corners: computed in the vertex stage: the cells are read by address across {chunks} chunks"
            ))),
            other => other,
        }
    }

    /// The room's bytes, where there is one (zeros in the uploaded buffer).
    pub fn bytes(&self) -> Option<u64> {
        match self {
            HullCornerRoom::Room { bytes, .. } => Some(*bytes),
            HullCornerRoom::Vertex(_) => None,
        }
    }

    /// The room at its uploaded `places`, one a chunk of cells.
    pub fn placed(self, at: Vec<Place>) -> Result<HullCornerRoom> {
        Ok(match self {
            HullCornerRoom::Room { vec4s, bytes, .. } => {
                if at.is_empty() {
                    return Err(Error::Device("no corner range".into()));
                }
                HullCornerRoom::Room {
                    vec4s,
                    bytes,
                    places: at,
                }
            }
            other => other,
        })
    }

    /// Bytes a cell the room binds per chunk (0 without a room).
    pub fn cell_bytes(&self) -> u64 {
        match self {
            HullCornerRoom::Room { vec4s, .. } => per_cell(*vec4s),
            HullCornerRoom::Vertex(_) => 0,
        }
    }

    /// The room's place over chunk `chunk` of cells.
    pub fn chunk_place(&self, chunk: u32) -> Option<Place> {
        match self {
            HullCornerRoom::Room { places, .. } => places.get(chunk as usize).copied(),
            HullCornerRoom::Vertex(_) => None,
        }
    }

    /// Vec4s a corner, where the pre-pass computes them (and the room is placed).
    pub fn vec4s(&self) -> Option<u32> {
        match self {
            HullCornerRoom::Room { vec4s, places, .. } if !places.is_empty() => Some(*vec4s),
            _ => None,
        }
    }

    /// The corners as a draw's vertex attributes (every hull draw binds the
    /// room as its vertex buffer, vertex `4·slot + corner`): `vec4s` vec4s a
    /// vertex at locations 0…, `corner_in` in glsl/modern.vert.
    pub fn vertex_binding(&self) -> VertexBinding {
        let vec4s = self.vec4s().unwrap_or(1);
        VertexBinding {
            stride: 16 * vec4s,
            attrs: (0..vec4s)
                .map(|i| VertexAttr {
                    location: i,
                    format: AttrFormat::F32x4,
                    offset: 16 * i,
                })
                .collect(),
        }
    }

    /// What the report says of it.
    pub fn note(&self) -> Option<String> {
        match self {
            HullCornerRoom::Room { vec4s, bytes, .. } => Some(format!(
                "hull corners: computed once a cell by a compute pre-pass ({vec4s} vec4 a corner, {:.1} MB), streamed by the vertex stage of the orthographic hull pass; --hull-corners vertex computes them there",
                *bytes as f64 / 1e6
            )),
            HullCornerRoom::Vertex(why) => why.clone(),
        }
    }
}
