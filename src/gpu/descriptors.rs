//! Descriptor sets, apart from the pipelines that read them: a set layout from a
//! list of binding kinds (a pipeline owns one), and binding sets of it — each a
//! pool sized from the layout (one set, exactly the descriptors it holds) and the
//! writes binding the resources. One pipeline draws with many binding sets (a
//! chunked draw binds each chunk's ranges).

use super::buffer::Buffer;
use super::context::{Gpu, Shared};
use super::texel_view::TexelView;
use super::texture::Texture;
use super::vkerr;
use crate::error::{Error, Result};
use ash::vk;
use std::rc::Rc;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BindingKind {
    /// A combined image sampler.
    Texture,
    /// A storage buffer.
    Storage,
    /// A uniform buffer.
    Uniform,
    /// A uniform texel buffer (a buffer range read as texels).
    Texels,
}

impl BindingKind {
    fn vk(self) -> vk::DescriptorType {
        match self {
            BindingKind::Texture => vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            BindingKind::Storage => vk::DescriptorType::STORAGE_BUFFER,
            BindingKind::Uniform => vk::DescriptorType::UNIFORM_BUFFER,
            BindingKind::Texels => vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
        }
    }
}

/// A resource bound to a pipeline's descriptor set, in binding order.
#[derive(Clone, Copy)]
pub enum Binding<'a> {
    Texture(&'a Texture),
    Storage {
        buffer: &'a Buffer,
        offset: u64,
        range: u64,
    },
    Uniform {
        buffer: &'a Buffer,
        offset: u64,
        range: u64,
    },
    Texels(&'a TexelView),
}

impl Binding<'_> {
    pub fn kind(&self) -> BindingKind {
        match self {
            Binding::Texture(_) => BindingKind::Texture,
            Binding::Storage { .. } => BindingKind::Storage,
            Binding::Uniform { .. } => BindingKind::Uniform,
            Binding::Texels(_) => BindingKind::Texels,
        }
    }
}

/// A descriptor set layout: the binding kinds, visible to `stages`.
pub(crate) struct SetLayout {
    shared: Rc<Shared>,
    pub(crate) raw: vk::DescriptorSetLayout,
    kinds: Vec<BindingKind>,
}

impl Drop for SetLayout {
    fn drop(&mut self) {
        self.shared.quiesce();
        // SAFETY: not in use (the device finished every submission in flight); an object of this device.
        unsafe {
            self.shared
                .device
                .destroy_descriptor_set_layout(self.raw, None)
        };
    }
}

/// Resources bound for a pipeline: one descriptor set of its layout, with its pool.
pub struct BindingSet {
    shared: Rc<Shared>,
    pool: vk::DescriptorPool,
    /// None when the layout has no bindings.
    pub(crate) set: Option<vk::DescriptorSet>,
    /// The layout it was allocated from (a pipeline binds only sets of its own).
    pub(crate) layout: vk::DescriptorSetLayout,
}

impl Drop for BindingSet {
    fn drop(&mut self) {
        self.shared.quiesce();
        if self.pool != vk::DescriptorPool::null() {
            // SAFETY: not in use (the device finished every submission in flight); an object of this device.
            unsafe { self.shared.device.destroy_descriptor_pool(self.pool, None) };
        }
    }
}

impl Gpu {
    /// Checks `resources` against `kinds` and the device's range limits.
    fn check_bindings(&self, kinds: &[BindingKind], resources: &[Binding]) -> Result<()> {
        if resources.len() != kinds.len() {
            return Err(Error::Device(format!(
                "pipeline has {} bindings, {} resources given",
                kinds.len(),
                resources.len()
            )));
        }
        let l = &self.caps.limits;
        for (i, (r, k)) in resources.iter().zip(kinds).enumerate() {
            if r.kind() != *k {
                return Err(Error::Device(format!(
                    "binding {i}: {:?} given for a {k:?} slot",
                    r.kind()
                )));
            }
            match r {
                Binding::Storage { range, .. } => Gpu::within(
                    || format!("storage binding {i}"),
                    "maxStorageBufferRange",
                    *range,
                    l.max_storage_buffer_range as u64,
                )?,
                Binding::Uniform { range, .. } => Gpu::within(
                    || format!("uniform binding {i}"),
                    "maxUniformBufferRange",
                    *range,
                    l.max_uniform_buffer_range as u64,
                )?,
                Binding::Texture(_) | Binding::Texels(_) => {}
            }
        }
        Ok(())
    }

    /// The set layout of `kinds`, visible to `stages`.
    pub(crate) fn create_set_layout(
        &self,
        kinds: &[BindingKind],
        stages: vk::ShaderStageFlags,
    ) -> Result<SetLayout> {
        let lb: Vec<vk::DescriptorSetLayoutBinding> = kinds
            .iter()
            .enumerate()
            .map(|(i, k)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i as u32)
                    .descriptor_count(1)
                    .stage_flags(stages)
                    .descriptor_type(k.vk())
            })
            .collect();
        // SAFETY: object creation on a valid device with a create info pointing at
        // locals; owned by the returned SetLayout.
        let raw = unsafe {
            self.device().create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&lb),
                None,
            )
        }
        .map_err(vkerr("vkCreateDescriptorSetLayout"))?;
        Ok(SetLayout {
            shared: self.shared.clone(),
            raw,
            kinds: kinds.to_vec(),
        })
    }

    /// A binding set of `layout`: a pool sized from it, the set, and `resources`
    /// written into it (checked against the layout's kinds and the device's ranges).
    pub(crate) fn create_binding_set(
        &self,
        layout: &SetLayout,
        resources: &[Binding],
    ) -> Result<BindingSet> {
        let kinds = &layout.kinds;
        self.check_bindings(kinds, resources)?;
        let d = self.device();
        let mut ds = BindingSet {
            shared: self.shared.clone(),
            pool: vk::DescriptorPool::null(),
            set: None,
            layout: layout.raw,
        };
        if kinds.is_empty() {
            return Ok(ds);
        }
        // SAFETY: object creation on a valid device with create infos pointing at
        // locals; the pool is owned by the returned BindingSet (its Drop destroys
        // it on the error paths too).
        unsafe {
            // The pool holds exactly what the layout needs.
            let mut sizes: Vec<vk::DescriptorPoolSize> = Vec::new();
            for k in kinds {
                match sizes.iter_mut().find(|s| s.ty == k.vk()) {
                    Some(s) => s.descriptor_count += 1,
                    None => sizes.push(vk::DescriptorPoolSize {
                        ty: k.vk(),
                        descriptor_count: 1,
                    }),
                }
            }
            ds.pool = d
                .create_descriptor_pool(
                    &vk::DescriptorPoolCreateInfo::default()
                        .max_sets(1)
                        .pool_sizes(&sizes),
                    None,
                )
                .map_err(vkerr("vkCreateDescriptorPool"))?;
            let layouts = [layout.raw];
            let set = d
                .allocate_descriptor_sets(
                    &vk::DescriptorSetAllocateInfo::default()
                        .descriptor_pool(ds.pool)
                        .set_layouts(&layouts),
                )
                .map_err(vkerr("vkAllocateDescriptorSets"))?[0];
            let images: Vec<[vk::DescriptorImageInfo; 1]> = resources
                .iter()
                .map(|r| match r {
                    Binding::Texture(t) => [vk::DescriptorImageInfo {
                        sampler: t.sampler,
                        image_view: t.view,
                        image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                    }],
                    _ => [vk::DescriptorImageInfo::default()],
                })
                .collect();
            let bufs: Vec<[vk::DescriptorBufferInfo; 1]> = resources
                .iter()
                .map(|r| match r {
                    Binding::Storage {
                        buffer,
                        offset,
                        range,
                    }
                    | Binding::Uniform {
                        buffer,
                        offset,
                        range,
                    } => [vk::DescriptorBufferInfo {
                        buffer: buffer.raw,
                        offset: *offset,
                        range: *range,
                    }],
                    _ => [vk::DescriptorBufferInfo::default()],
                })
                .collect();
            let views: Vec<[vk::BufferView; 1]> = resources
                .iter()
                .map(|r| match r {
                    Binding::Texels(v) => [v.raw],
                    _ => [vk::BufferView::null()],
                })
                .collect();
            let writes: Vec<vk::WriteDescriptorSet> = resources
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let w = vk::WriteDescriptorSet::default()
                        .dst_set(set)
                        .dst_binding(i as u32)
                        .descriptor_type(r.kind().vk());
                    match r {
                        Binding::Texture(_) => w.image_info(&images[i]),
                        Binding::Texels(_) => w.texel_buffer_view(&views[i]),
                        _ => w.buffer_info(&bufs[i]),
                    }
                })
                .collect();
            d.update_descriptor_sets(&writes, &[]);
            ds.set = Some(set);
            Ok(ds)
        }
    }

    /// A pipeline layout of one set and `push_bytes` of push constants.
    pub(crate) fn create_pipeline_layout(
        &self,
        set: &SetLayout,
        push_bytes: u32,
        stages: vk::ShaderStageFlags,
    ) -> Result<vk::PipelineLayout> {
        Gpu::within(
            || "push constants".to_string(),
            "maxPushConstantsSize",
            push_bytes as u64,
            self.caps.limits.max_push_constants_size as u64,
        )?;
        let pcr = [vk::PushConstantRange {
            stage_flags: stages,
            offset: 0,
            size: push_bytes,
        }];
        let set_layouts = [set.raw];
        let mut lci = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
        if push_bytes > 0 {
            lci = lci.push_constant_ranges(&pcr);
        }
        // SAFETY: valid device; the create info points at locals.
        unsafe { self.device().create_pipeline_layout(&lci, None) }
            .map_err(vkerr("vkCreatePipelineLayout"))
    }

    /// A shader module from SPIR-V words.
    pub(crate) fn create_shader_module(&self, code: &[u32]) -> Result<vk::ShaderModule> {
        // SAFETY: valid device; the words are shaderc's output.
        unsafe {
            self.device()
                .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(code), None)
        }
        .map_err(vkerr("vkCreateShaderModule"))
    }
}
