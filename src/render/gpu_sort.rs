//! The centroid sort on the device: a compute pass writes each cell's
//! (depth key, id), a bitonic network sorts the pairs (a power of two of them,
//! padded), and a last pass writes the frame's order — the modern path's cell
//! ids or the legacy path's 12 indices per tet — into the path's one buffer,
//! where the draw reads it. No byte of the order crosses the bus; the passes are
//! timed together as `gpu_ms.sort`.

use crate::camera::View;
use crate::error::Result;
use crate::gpu::{
    Binding, BindingKind, Buffer, ComputeDesc, ComputePipeline, Dispatch, Gpu, Groups,
};
use bytemuck::{Pod, Zeroable};
use glam::DVec3;

/// Invocations per work group in glsl/sort_*.comp and bitonic.comp.
const GROUP: u32 = 256;

/// Where the cells' points come from.
pub enum KeySource<'a> {
    /// The legacy records' positions (12 vertex instances per tet).
    LegacyPositions(Binding<'a>),
    /// The modern path's shared points and tets.
    ModernPointsTets(Binding<'a>, Binding<'a>),
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct KeyPush {
    eye_ortho: [f32; 4],
    w_count: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct StepPush {
    k: u32,
    j: u32,
}

/// The host's layouts of the sort passes' `Push` blocks (sort_expand.comp's
/// is one u32, its cell count).
pub(super) fn layouts() -> Vec<super::common::BlockLayout> {
    use super::common::BlockLayout;
    use std::mem::offset_of;
    vec![
        BlockLayout::new(
            &["sort_keys.comp"],
            "Push",
            [offset_of!(KeyPush, eye_ortho), offset_of!(KeyPush, w_count)],
        ),
        BlockLayout::new(
            &["bitonic.comp"],
            "Push",
            [offset_of!(StepPush, k), offset_of!(StepPush, j)],
        ),
        BlockLayout::new(&["sort_expand.comp"], "Push", [0]),
    ]
}

pub struct GpuSort {
    keys: ComputePipeline,
    bitonic: ComputePipeline,
    expand: ComputePipeline,
    cells: u32,
    /// Pairs in the network (the next power of two).
    size: u32,
}

/// The scratch bytes a sort of `cells` needs (its pairs, a power of two of them).
pub fn scratch_bytes(cells: usize) -> u64 {
    8 * (cells.max(2) as u64).next_power_of_two()
}

impl GpuSort {
    /// The three pipelines over `source`, the `pairs` scratch range of `buffer`
    /// ([`scratch_bytes`]) and the `order` range the draw reads (`per_cell`
    /// entries per cell: 1 for cell ids, 12 for legacy indices).
    pub fn new(
        gpu: &Gpu,
        source: KeySource,
        buffer: &Buffer,
        pairs: (u64, u64),
        order: (u64, u64),
        cells: usize,
        per_cell: u32,
    ) -> Result<GpuSort> {
        let pair_binding = || Binding::Storage {
            buffer,
            offset: pairs.0,
            range: pairs.1,
        };
        let (mut defines, mut resources) = (Vec::new(), Vec::new());
        match source {
            KeySource::LegacyPositions(p) => {
                defines.push(("LEGACY_POSITIONS".to_string(), "1".to_string()));
                resources.push(p);
            }
            KeySource::ModernPointsTets(p, t) => {
                resources.push(p);
                resources.push(t);
            }
        }
        // The pairs follow the source's bindings.
        defines.push(("PAIRS_BINDING".to_string(), resources.len().to_string()));
        resources.push(pair_binding());
        let kinds = vec![BindingKind::Storage; resources.len()];
        let keys = gpu.create_compute_pipeline(
            &ComputeDesc {
                shader: &super::glsl::compile_compute("sort_keys.comp", &defines)?,
                bindings: &kinds,
                push_constant_bytes: std::mem::size_of::<KeyPush>() as u32,
            },
            &resources,
        )?;
        let bitonic = gpu.create_compute_pipeline(
            &ComputeDesc {
                shader: &super::glsl::compile_compute("bitonic.comp", &[])?,
                bindings: &[BindingKind::Storage],
                push_constant_bytes: std::mem::size_of::<StepPush>() as u32,
            },
            &[pair_binding()],
        )?;
        let expand_defines = if per_cell == 12 {
            vec![("LEGACY_INDICES".to_string(), "1".to_string())]
        } else {
            Vec::new()
        };
        let expand = gpu.create_compute_pipeline(
            &ComputeDesc {
                shader: &super::glsl::compile_compute("sort_expand.comp", &expand_defines)?,
                bindings: &[BindingKind::Storage, BindingKind::Storage],
                push_constant_bytes: 4,
            },
            &[
                pair_binding(),
                Binding::Storage {
                    buffer,
                    offset: order.0,
                    range: order.1,
                },
            ],
        )?;
        Ok(GpuSort {
            keys,
            bitonic,
            expand,
            cells: cells as u32,
            size: (scratch_bytes(cells) / 8) as u32,
        })
    }

    /// Submits the sort of the cells far to near for `view` (points relative
    /// to `origin`), which writes the order; nothing waits for it (the frame's
    /// draw follows it on the queue).
    pub fn submit(&self, gpu: &Gpu, view: &View, origin: DVec3) -> Result<crate::gpu::Ticket> {
        let f = view.frame;
        let eye = f.eye - origin;
        let kp = KeyPush {
            eye_ortho: [
                eye.x as f32,
                eye.y as f32,
                eye.z as f32,
                if view.is_ortho() { 1.0 } else { 0.0 },
            ],
            w_count: [
                f.w.x as f32,
                f.w.y as f32,
                f.w.z as f32,
                f32::from_bits(self.cells),
            ],
        };
        let groups = |n: u32| [n.div_ceil(GROUP).max(1), 1, 1];
        let mut steps = Vec::new();
        let mut k = 2;
        while k <= self.size {
            let mut j = k / 2;
            while j > 0 {
                steps.push(StepPush { k, j });
                j /= 2;
            }
            k *= 2;
        }
        let count = self.cells.to_le_bytes();
        let mut dispatches = vec![Dispatch {
            pipeline: &self.keys,
            set: None,
            groups: Groups::Direct(groups(self.size)),
            push: bytemuck::bytes_of(&kp),
        }];
        dispatches.extend(steps.iter().map(|s| Dispatch {
            pipeline: &self.bitonic,
            set: None,
            groups: Groups::Direct(groups(self.size / 2)),
            push: bytemuck::bytes_of(s),
        }));
        dispatches.push(Dispatch {
            pipeline: &self.expand,
            set: None,
            groups: Groups::Direct(groups(self.cells)),
            push: &count,
        });
        gpu.submit_dispatch_each(&dispatches)
    }
}
