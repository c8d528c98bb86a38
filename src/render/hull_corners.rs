//! The room of the hull pre-pass's corners in the modern path's buffer
//! (glsl/modern_corner.glsl): whether a scene gets one, and how large. 4 corners a
//! cell; 4 vec4s a corner with interpolated terms (its position and in-plane mask,
//! the faces' numerators and denominators, the ray frame and scalar), 1 without.

use crate::error::{Error, Result};
use crate::knobs::{HullCorners, Knobs, Segment};
use crate::optics::Model;

/// Bytes of corners a cell, `vec4s` a corner.
pub fn per_cell(vec4s: u32) -> u64 {
    4 * vec4s as u64 * 16
}

/// The device's limits a room must keep: one allocation, one storage binding.
#[derive(Debug, Clone, Copy)]
pub struct RoomLimits {
    pub allocation: u64,
    pub binding: u64,
}

/// Where the hull pass's corners are computed.
#[derive(Debug, Clone, PartialEq)]
pub enum HullCornerRoom {
    /// Ahead, by the pre-pass, into one storage range: (offset, range) once placed.
    Room {
        vec4s: u32,
        bytes: u64,
        range: Option<(u64, u64)>,
    },
    /// In the vertex stage, and why (the report's note), where the path draws
    /// hulls at all.
    Vertex(Option<String>),
}

impl HullCornerRoom {
    /// The room for `cells` where the path draws the hull pass (`hull_pass`) and
    /// the model draws hulls, the corners are asked ahead and fit: the buffer's
    /// other `others` bytes and the room within `limits`, and, for a sorted draw
    /// (bound as one chunk), the room within one binding; else why not.
    pub fn of(
        hull_pass: bool,
        knobs: &Knobs,
        (model, segment, sorted): (Model, Segment, bool),
        cells: usize,
        others: u64,
        limits: RoomLimits,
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
        let why = |limit: &str, what: u64, max: u64| {
            HullCornerRoom::Vertex(Some(format!(
                "hull corners: computed in the vertex stage: the pre-pass's {} MB of corners would take {} MB of {limit}'s {} MB",
                bytes >> 20,
                what >> 20,
                max >> 20
            )))
        };
        if others + bytes > limits.allocation {
            return why("maxMemoryAllocationSize", others + bytes, limits.allocation);
        }
        if sorted && bytes > limits.binding {
            let limit = "maxStorageBufferRange (a sorted draw binds them whole)";
            return why(limit, bytes, limits.binding);
        }
        HullCornerRoom::Room {
            vec4s,
            bytes,
            range: None,
        }
    }

    /// The room's bytes, where there is one (zeros in the uploaded buffer).
    pub fn bytes(&self) -> Option<u64> {
        match self {
            HullCornerRoom::Room { bytes, .. } => Some(*bytes),
            HullCornerRoom::Vertex(_) => None,
        }
    }

    /// The room placed at the last of `ranges` (after the order, before the patterns).
    pub fn placed(self, ranges: &mut Vec<(u64, u64)>) -> Result<HullCornerRoom> {
        Ok(match self {
            HullCornerRoom::Room { vec4s, bytes, .. } => {
                let range = ranges
                    .pop()
                    .ok_or_else(|| Error::Device("no corner range".into()))?;
                HullCornerRoom::Room {
                    vec4s,
                    bytes,
                    range: Some(range),
                }
            }
            other => other,
        })
    }

    /// Bytes a cell the room binds per planes chunk (0 without a room).
    pub fn cell_bytes(&self) -> u64 {
        match self {
            HullCornerRoom::Room { vec4s, .. } => per_cell(*vec4s),
            HullCornerRoom::Vertex(_) => 0,
        }
    }

    /// The room's range over planes chunk `chunk` of `per` cells: (offset, range).
    pub fn chunk_range(&self, chunk: u32, per: u32) -> Option<(u64, u64)> {
        let ((offset, range), vec4s) = self.room()?;
        let bytes = per as u64 * per_cell(vec4s);
        let start = bytes * chunk as u64;
        Some((offset + start, bytes.min(range - start)))
    }

    /// The room's range and vec4s a corner, where the pre-pass computes them.
    pub fn room(&self) -> Option<((u64, u64), u32)> {
        match self {
            HullCornerRoom::Room {
                vec4s,
                range: Some(r),
                ..
            } => Some((*r, *vec4s)),
            _ => None,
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
