//! What every kernel module shares: its group-0 bindings declared once, and a
//! [`Kernel`] that owns the pipelines and the bind group layout built from them and
//! records its dispatches.
//!
//! Each kernel module declares its buffers with [`bindings!`]: one list gives the field
//! names, element types and access of group 0 in binding order, so the bind group
//! layout (built from [`Bindings::ACCESS`]) and the bind groups (built from
//! [`Bindings::resources`]) cannot drift apart, and the order is the shader's
//! `@binding(i)` order. A module then keeps only what is specific to it: its shader
//! name, its bindings, its pipeline variants (an override constant), how many items a
//! workgroup covers, and its CPU twin. A kernel is typed by its bindings, so a bind group
//! can only be built from that kernel's buffers.
//!
//! A dispatch is recorded into the caller's compute pass rather than into a pass of its
//! own: the backend records all of an `advance` (K substeps, the reductions) into one
//! pass of one command buffer and one submission, and a pass per dispatch would change
//! that (and cost a pass boundary per dispatch).

use super::buffers::{Access, DynamicUniform};
use super::context::{GpuContext, GpuError};
use bytemuck::Pod;
use std::marker::PhantomData;

/// A kernel's group-0 buffers, in binding order (implemented by [`bindings!`]).
pub trait Bindings {
    /// The same struct borrowing its buffers for `'a`: a kernel is typed by the
    /// `'static` form and binds any borrow of it.
    type At<'a>: Bindings;
    /// Access of binding i.
    const ACCESS: &'static [Access];
    /// Bytes of one element of binding i (checked against the shader by a test).
    const SIZES: &'static [usize];
    /// The resource of binding i.
    fn resources(&self) -> Vec<wgpu::BindingResource<'_>>;
}

/// Declares a kernel's group-0 buffer struct (fields `&'a GpuArray<T>`, binding i = the
/// i-th field) and its [`Bindings`] impl. Each field is written `name: Access<T>` with
/// `Access` one of `Uniform`, `Read`, `ReadWrite` (see [`Access`]).
macro_rules! bindings {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $($(#[$fmeta:meta])* $field:ident: $access:ident<$ty:ty>),* $(,)?
        }
    ) => {
        $(#[$meta])*
        pub struct $name<'a> {
            $($(#[$fmeta])* pub $field: &'a $crate::gpu::buffers::GpuArray<$ty>,)*
        }

        impl $crate::gpu::kernel::Bindings for $name<'_> {
            type At<'a> = $name<'a>;
            const ACCESS: &'static [$crate::gpu::buffers::Access] =
                &[$($crate::gpu::buffers::Access::$access),*];
            const SIZES: &'static [usize] = &[$(std::mem::size_of::<$ty>()),*];
            fn resources(&self) -> Vec<wgpu::BindingResource<'_>> {
                vec![$(self.$field.binding()),*]
            }
        }
    };
}
pub(crate) use bindings;

/// Per-dispatch uniform records bound with a dynamic offset (the step records, the
/// Chebyshev coefficients), whatever their record type.
pub trait Records {
    /// Binds record `i` at the records' group index.
    fn bind_record(&self, pass: &mut wgpu::ComputePass<'_>, i: u32);
}

impl<T: Pod> Records for DynamicUniform<T> {
    fn bind_record(&self, pass: &mut wgpu::ComputePass<'_>, i: u32) {
        self.set(pass, i);
    }
}

/// What a kernel module declares about its pipelines.
pub struct Spec<'a> {
    /// The shader (shaders/<name>.wgsl) and the stem of every label: the pipeline is
    /// "<name>", the group-0 layout "<name> bindings", its bind groups "<name> group".
    pub name: &'static str,
    /// Layouts of groups 1, 2, ... (None for a group the shader does not use).
    pub groups: &'a [Option<&'a wgpu::BindGroupLayout>],
    /// None: one pipeline. Some((constant, values)): one pipeline per value of the
    /// override constant, for the values in use, labelled "<name> <constant in lower
    /// case> <value>" ("element kind 2") and indexed by the value.
    pub variants: Option<(&'a str, &'a [u32])>,
    /// Items (elements, slots, segments) one workgroup covers: WG for a thread per item,
    /// RWG for a block reduction, 1 for a workgroup per segment.
    pub per_workgroup: u32,
}

/// The compiled pipelines of one shader, its group-0 layout built from `B`, and how it
/// is dispatched.
pub struct Kernel<B: Bindings> {
    name: &'static str,
    layout: wgpu::BindGroupLayout,
    pipelines: Vec<Option<wgpu::ComputePipeline>>,
    per_workgroup: u32,
    max_per_dim: u32,
    _bindings: PhantomData<fn(B)>,
}

impl<B: Bindings> Kernel<B> {
    /// Compiles the shader and the pipelines `spec` declares (checked for validation
    /// errors under their labels).
    pub fn compile(ctx: &GpuContext, spec: Spec<'_>) -> Result<Kernel<B>, GpuError> {
        let name = spec.name;
        let module = shader_module(ctx, name)?;
        let layout = layout(ctx, &format!("{name} bindings"), B::ACCESS);
        let mut layouts = vec![Some(&layout)];
        layouts.extend_from_slice(spec.groups);
        let (constant, values) = spec.variants.unwrap_or(("", &[0]));
        let n = values.iter().max().map_or(0, |&v| v as usize + 1);
        let mut pipelines: Vec<Option<wgpu::ComputePipeline>> = (0..n).map(|_| None).collect();
        for &v in values {
            pipelines[v as usize] = Some(if spec.variants.is_none() {
                pipeline(ctx, &module, name, &layouts, &[])?
            } else {
                let label = format!("{name} {} {v}", constant.to_lowercase());
                pipeline(ctx, &module, &label, &layouts, &[(constant, v as f64)])?
            });
        }
        Ok(Kernel {
            name,
            layout,
            pipelines,
            per_workgroup: spec.per_workgroup,
            max_per_dim: ctx.limits.max_compute_workgroups_per_dimension,
            _bindings: PhantomData,
        })
    }

    /// The bind group (labelled "<name> group") of a set of buffers, built once.
    pub fn bind(&self, ctx: &GpuContext, b: &B::At<'_>) -> wgpu::BindGroup {
        bind_group(
            ctx,
            &format!("{} group", self.name),
            &self.layout,
            &b.resources(),
        )
    }

    /// Records one dispatch of pipeline `variant` (0 for a single-pipeline kernel) with
    /// `group` as group 0 and `record` (records, index) bound at the records' group, over
    /// `items` items (`per_workgroup` a workgroup, laid out by [`grid`]).
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        variant: u32,
        group: &wgpu::BindGroup,
        record: Option<(&dyn Records, u32)>,
        items: u32,
    ) {
        let p = self
            .pipelines
            .get(variant as usize)
            .and_then(Option::as_ref)
            .unwrap_or_else(|| panic!("{}: no pipeline compiled for {variant}", self.name));
        pass.set_pipeline(p);
        pass.set_bind_group(0, group, &[]);
        if let Some((r, i)) = record {
            r.bind_record(pass, i);
        }
        let (x, y) = grid(items.div_ceil(self.per_workgroup), self.max_per_dim);
        pass.dispatch_workgroups(x, y, 1);
    }
}

/// A bind group layout with binding i = `entries[i]`, visible to compute.
fn layout(ctx: &GpuContext, label: &str, entries: &[Access]) -> wgpu::BindGroupLayout {
    let e: Vec<wgpu::BindGroupLayoutEntry> = entries
        .iter()
        .enumerate()
        .map(|(i, a)| wgpu::BindGroupLayoutEntry {
            binding: i as u32,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: match a {
                    Access::Uniform => wgpu::BufferBindingType::Uniform,
                    Access::Read => wgpu::BufferBindingType::Storage { read_only: true },
                    Access::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect();
    ctx.device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(label),
            entries: &e,
        })
}

/// A bind group with binding i = `resources[i]`.
fn bind_group(
    ctx: &GpuContext,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    resources: &[wgpu::BindingResource<'_>],
) -> wgpu::BindGroup {
    let e: Vec<wgpu::BindGroupEntry> = resources
        .iter()
        .enumerate()
        .map(|(i, r)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: r.clone(),
        })
        .collect();
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &e,
    })
}

/// Workgroup counts (x, y) covering `groups` workgroups within the per-dimension limit;
/// kernels rebuild the linear index as `gid.x + gid.y * nwg.x * WG`.
pub fn grid(groups: u32, max_per_dim: u32) -> (u32, u32) {
    if groups <= max_per_dim {
        (groups.max(1), 1)
    } else {
        let y = groups.div_ceil(max_per_dim);
        (groups.div_ceil(y), y)
    }
}

/// Creates a compute pipeline of `shader` (prelude + shaders/<name>.wgsl) with the given
/// group layouts and override constants, checked for validation errors.
fn pipeline(
    ctx: &GpuContext,
    module: &wgpu::ShaderModule,
    label: &str,
    layouts: &[Option<&wgpu::BindGroupLayout>],
    constants: &[(&str, f64)],
) -> Result<wgpu::ComputePipeline, GpuError> {
    ctx.checked(label, || {
        let pl = ctx
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: layouts,
                immediate_size: 0,
            });
        ctx.device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: Some(&pl),
                module,
                entry_point: Some("main"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants,
                    zero_initialize_workgroup_memory: true,
                },
                cache: None,
            })
    })
}

/// Compiles one kernel's shader module (runtime bounds checks on), checked.
fn shader_module(ctx: &GpuContext, name: &str) -> Result<wgpu::ShaderModule, GpuError> {
    let src = super::shaders::source(name);
    ctx.checked(&format!("shader {name}.wgsl"), || {
        ctx.device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(name),
                source: wgpu::ShaderSource::Wgsl(src.into()),
            })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::shaders::validate;
    use crate::gpu::{chebyshev, element, gather, integrate, mass_matvec};
    use crate::gpu::{persistent, reduce_elements, reduce_slots};

    /// Group 0 of `name`.wgsl as naga reflects it: (binding, access, element size) in
    /// binding order.
    fn reflect(name: &str) -> Vec<(u32, Access, u32)> {
        let module = validate(name).expect("valid");
        let mut out = Vec::new();
        for (_, g) in module.global_variables.iter() {
            let Some(rb) = &g.binding else { continue };
            if rb.group != 0 {
                continue;
            }
            let access = match g.space {
                naga::AddressSpace::Uniform => Access::Uniform,
                naga::AddressSpace::Storage { access }
                    if access.contains(naga::StorageAccess::STORE) =>
                {
                    Access::ReadWrite
                }
                naga::AddressSpace::Storage { .. } => Access::Read,
                other => panic!("{name}: binding {} in {other:?}", rb.binding),
            };
            let size = match &module.types[g.ty].inner {
                naga::TypeInner::Array { stride, .. } => *stride,
                inner => inner.size(module.to_ctx()),
            };
            out.push((rb.binding, access, size));
        }
        out.sort_by_key(|b| b.0);
        out
    }

    fn declared<B: Bindings>() -> Vec<(u32, Access, u32)> {
        assert_eq!(B::SIZES.len(), B::ACCESS.len());
        B::ACCESS
            .iter()
            .zip(B::SIZES)
            .enumerate()
            .map(|(i, (&a, &s))| (i as u32, a, s as u32))
            .collect()
    }

    /// Every kernel's declared bindings are its shader's group 0: the same binding
    /// numbers, access and element sizes (bind group layouts are built from the
    /// declaration, so a mismatch would otherwise only show as a validation error on a
    /// GPU).
    #[test]
    fn declared_bindings_match_the_shaders() {
        let cases = [
            ("element", declared::<element::ElementBuffers>()),
            ("gather", declared::<gather::GatherBuffers>()),
            ("integrate", declared::<integrate::IntegrateBuffers>()),
            ("mass_matvec", declared::<mass_matvec::MatvecBuffers>()),
            ("chebyshev", declared::<chebyshev::ChebyshevBuffers>()),
            (
                "reduce_elements",
                declared::<reduce_elements::ReduceElementBuffers>(),
            ),
            (
                "reduce_slots",
                declared::<reduce_slots::ReduceSlotBuffers>(),
            ),
            ("persistent", declared::<persistent::PersistentBuffers>()),
        ];
        assert_eq!(cases.len(), crate::gpu::shaders::KERNELS.len());
        for (name, d) in cases {
            assert_eq!(reflect(name), d, "{name}: (binding, access, element bytes)");
        }
    }
}
