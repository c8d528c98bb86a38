//! The modern path's near pass: which cells it draws in a frame (those the
//! near plane cuts, and with interpolated terms those reaching past the
//! interpolation guard), each cell drawn by exactly one pass, and the runs of
//! slots that are the near pass's.

use crate::camera::View;
use glam::DVec3;
use std::time::Instant;

/// How far out (in NDC, where the image spans −1…1) a cell's vertices may
/// project for the main pass's interpolated terms: the image itself. A
/// triangle reaching outside may be clipped, and the clipper's noperspective
/// interpolation (on lavapipe: NaNs from 2× the image out, measured) or f32
/// extrapolation from vertex values that dwarf the pixel's lose the segment.
/// Such cells — in views zoomed in, or very close to a perspective eye — are
/// drawn by the near pass, which gathers the planes; a framed mesh has none.
pub const INTERPOLATION_GUARD_NDC: f64 = 1.0;

/// Which pass draws a cell in a frame.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum CellPass {
    /// Front faces, the terms interpolated or gathered as asked.
    Main,
    /// The near pass: the cell straddles the near plane.
    NearCut,
    /// The near pass: a vertex projects outside the image (interpolated terms).
    Outside,
}

/// Runs `(first, count)` of the slots whose flag is set.
pub fn runs(flags: impl Iterator<Item = bool>) -> Vec<(u32, u32)> {
    let mut out: Vec<(u32, u32)> = Vec::new();
    for (k, _) in flags.enumerate().filter(|&(_, f)| f) {
        match out.last_mut() {
            Some(r) if r.0 + r.1 == k as u32 => r.1 += 1,
            _ => out.push((k as u32, 1)),
        }
    }
    out
}

/// What choosing the cells takes: the drawn tets' vertex indices and the
/// points, and whether the main pass interpolates Eq. 3's terms.
pub struct NearSplit<'g> {
    pub tets: Vec<[u32; 4]>,
    pub points: &'g [DVec3],
    pub interpolated: bool,
}

impl NearSplit<'_> {
    /// Which pass draws drawn cell `i` at view depth `near`.
    fn cell_pass(&self, view: &View, near: f64, i: usize) -> CellPass {
        let z = self.tets[i].map(|v| view.depth(self.points[v as usize]));
        let lo = z.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if hi < near {
            CellPass::Main // wholly before the near plane: clipped away by either pass
        } else if lo < near {
            CellPass::NearCut
        } else if self.interpolated
            && self.tets[i].iter().any(|&v| {
                let [a, b] = view.ndc(self.points[v as usize]);
                a.abs().max(b.abs()) > INTERPOLATION_GUARD_NDC
            })
        {
            CellPass::Outside
        } else {
            CellPass::Main
        }
    }

    /// The pass of every drawn cell at view depth `near`, or `None` where the
    /// main pass draws them all (the bounding sphere `(centre, radius)` lies
    /// beyond the near plane and, with interpolated terms, inside the image);
    /// and the CPU ms the choice took, where it was made.
    pub fn cell_passes(
        &self,
        (c, r): (DVec3, f64),
        view: &View,
        near: f64,
    ) -> (Option<Vec<CellPass>>, Option<f64>) {
        let reaches = view.depth(c) - r <= near
            || (self.interpolated && view.ndc_bound(c, r) > INTERPOLATION_GUARD_NDC);
        let t0 = Instant::now();
        let passes: Option<Vec<CellPass>> = reaches.then(|| {
            (0..self.tets.len())
                .map(|i| self.cell_pass(view, near, i))
                .collect()
        });
        let ms = passes.as_ref().map(|_| t0.elapsed().as_secs_f64() * 1e3);
        (passes, ms)
    }
}
