//! The modern path's hull pre-pass (glsl/modern_hull.comp): a compute dispatch a
//! planes chunk, one invocation a cell, computing each cell's four footprint
//! corners once for the orthographic hull pass, whose vertex stage streams them
//! (`HullCorners::Compute`). Its pipeline is made on the first frame that needs it.

use super::common::Bindings;
use super::glsl;
use super::tet_data::{Push, TetData};
use crate::error::Result;
use crate::gpu::{self, Gpu};
use std::collections::HashMap;

/// Invocations a work group (`local_size_x` in modern_hull.comp).
const GROUP: u32 = 64;

/// The defines of a pass over the pre-pass's corners: the draw that streams
/// them as vertex attributes (`binding` None) or the pre-pass, which writes them
/// at storage binding `binding`.
pub fn corner_defines(data: &TetData, binding: Option<usize>) -> Vec<(String, String)> {
    let vec4s = data.corners.vec4s().unwrap_or(0);
    let mut d = vec![
        ("HULL_PREPASS".into(), "1".into()),
        ("CORNER_VEC4S".into(), format!("{vec4s}u")),
    ];
    d.extend(binding.map(|b| ("CORNER_BINDING".into(), b.to_string())));
    d
}

/// The pre-pass: its compute pipeline (over the first planes chunk) and the other
/// chunks' binding sets.
pub struct Prepass {
    pipeline: gpu::Pipeline,
    sets: HashMap<u32, gpu::BindingSet>,
}

impl Prepass {
    /// The pre-pass of `data`'s hull pass, compiled with the draw's `defines`
    /// (its projection, segment terms and order); `bindings(chunk, corners)`: the
    /// draw's bindings over a planes chunk (the order after the data where
    /// sorted, so that the corners' binding is where the draw has it), with the
    /// corners or without.
    pub fn new<'a>(
        gpu: &Gpu,
        data: &'a TetData,
        mut defines: Vec<(String, String)>,
        bindings: impl Fn(u32, bool) -> Bindings<'a>,
    ) -> Result<Prepass> {
        let before = bindings(0, false).kinds.len();
        defines.extend(corner_defines(data, Some(before)));
        let shader = glsl::compile_compute("modern_hull.comp", &defines)?;
        let b = bindings(0, true);
        let desc = gpu::ComputeDesc {
            shader: &shader,
            bindings: &b.kinds,
            push_constant_bytes: std::mem::size_of::<Push>() as u32,
        };
        let pipeline = gpu.create_compute_pipeline(&desc, &b.resources)?;
        let mut sets = HashMap::new();
        for c in 1..data.chunking().1 {
            sets.insert(c, gpu.bind_set(&pipeline, &bindings(c, true).resources)?);
        }
        Ok(Prepass { pipeline, sets })
    }

    /// A dispatch a planes chunk over `data`'s cells, with each chunk's push
    /// constants (`pushes`, naming its first cell).
    pub fn dispatches<'s>(&'s self, data: &TetData, pushes: &'s [Push]) -> Vec<gpu::Dispatch<'s>> {
        let ((chunk, chunks), cells) = (data.chunking(), data.stats.tets as u32);
        (0..chunks)
            .map(|c| gpu::Dispatch {
                pipeline: &self.pipeline,
                set: self.sets.get(&c),
                groups: gpu::Groups::Direct([chunk.min(cells - c * chunk).div_ceil(GROUP), 1, 1]),
                push: bytemuck::bytes_of(&pushes[c as usize]),
            })
            .collect()
    }
}
