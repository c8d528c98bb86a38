//! The per-cell arrays read as texels (`--cell-reads texels`): each chunk's
//! points, vertex indices, planes and linear fields viewed as uniform texel
//! buffers, which the shaders fetch with `texelFetch` (CELL_TEXELS in
//! glsl/modern_common.glsl) instead of loading from storage buffers. The bytes
//! are the same; on llvmpipe a divergent storage load is a loop over the SIMD
//! lanes with a branch each, a texel fetch one gather (docs/results.md, "Cell
//! reads", measures it).

use super::tet_chunks::Bound;
use crate::error::{Error, Result};
use crate::gpu::{self, Binding, Gpu, Texel, TexelView};
use crate::knobs::CellReads;

/// The bindings read as texels: (binding, texel) — the points, the vertex
/// indices, the planes, the linear fields (binding 3 is the constants).
const VIEWED: [(usize, Texel); 4] = [
    (0, Texel::F32x4),
    (1, Texel::U32x4),
    (2, Texel::F32x4),
    (4, Texel::F32x4),
];

/// Chunk `c`'s places of the viewed bindings the data has (thickness has no
/// linear fields), with their texels.
fn viewed(bound: &[Bound], c: u32) -> impl Iterator<Item = (usize, Texel, gpu::Place)> + '_ {
    VIEWED
        .iter()
        .filter_map(move |&(i, texel)| bound.get(i).map(|b| (i, texel, b.at(c))))
}

/// How a scene's shaders read its per-cell arrays.
pub enum CellReading {
    /// Through views, per chunk one of each viewed binding.
    Texels(Vec<Vec<(usize, TexelView)>>),
    /// From storage buffers, and why where texels were asked.
    Storage(Option<String>),
}

impl CellReading {
    /// The reading `asked` for chunks `0..chunks` of the arrays `bound` in
    /// `buffers`: texels where asked, the cells are not read by address and
    /// every chunk's arrays fit a view; else storage, saying why.
    pub(super) fn new(
        gpu: &Gpu,
        asked: CellReads,
        (buffers, bound): (&[gpu::Buffer], &[Bound]),
        (chunks, addressed): (u32, bool),
    ) -> Result<CellReading> {
        if asked == CellReads::Storage {
            return Ok(CellReading::Storage(None));
        }
        if addressed {
            return Ok(CellReading::Storage(Some(
                "cell reads: storage: the cells are read by their device addresses across the chunks".into(),
            )));
        }
        // A view a chunk of each array; where one does not fit the device's
        // limits (the format's feature, maxTexelBufferElements, the offset's
        // alignment), the arrays are read as storage, the note naming the limit.
        let mut views = Vec::with_capacity(chunks as usize);
        for c in 0..chunks {
            let mut chunk = Vec::with_capacity(VIEWED.len());
            for (i, texel, p) in viewed(bound, c) {
                if p.len < Texel::BYTES {
                    return Ok(CellReading::Storage(Some(
                        "cell reads: storage: an array with no cells to view".into(),
                    )));
                }
                match gpu.texel_view(&buffers[p.buffer], (p.offset, p.len), texel) {
                    Ok(view) => chunk.push((i, view)),
                    Err(e @ Error::Limit(..)) => {
                        return Ok(CellReading::Storage(Some(format!(
                            "cell reads: storage: {e}"
                        ))))
                    }
                    Err(e) => return Err(e),
                }
            }
            views.push(chunk);
        }
        Ok(CellReading::Texels(views))
    }

    /// The shaders' define where they fetch texels (the CELL_TEXELS variant).
    pub fn define(&self) -> Option<(String, String)> {
        matches!(self, CellReading::Texels(_)).then(|| ("CELL_TEXELS".into(), "1".into()))
    }

    /// Chunk `chunk`'s view of binding `i`, where it is read as texels.
    pub fn binding(&self, chunk: u32, i: usize) -> Option<Binding<'_>> {
        match self {
            CellReading::Texels(v) => v[chunk as usize]
                .iter()
                .find(|(b, _)| *b == i)
                .map(|(_, view)| Binding::Texels(view)),
            CellReading::Storage(_) => None,
        }
    }

    /// What the report says of it.
    pub fn note(&self) -> Option<String> {
        match self {
            CellReading::Texels(_) => Some(
                "cell reads: texels (the per-cell arrays fetched from uniform texel buffers; --cell-reads storage reads them as storage)".into(),
            ),
            CellReading::Storage(why) => why.clone(),
        }
    }
}
