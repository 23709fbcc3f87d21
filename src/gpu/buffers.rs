//! Typed GPU buffers.
//!
//! No raw `wgpu::Buffer` is passed between modules: a [`GpuArray<T>`] knows its element
//! type and length, and kernels describe their bindings as a list of [`Access`] (see
//! [`super::kernel`], which builds every bind group layout and bind group from it).

use super::context::{GpuContext, GpuError};
use super::layout::StepRec;
use bytemuck::Pod;
use std::marker::PhantomData;

/// How a kernel binds a buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// `var<uniform>`.
    Uniform,
    /// `var<storage, read>`.
    Read,
    /// `var<storage, read_write>`.
    ReadWrite,
}

/// A typed buffer of `len` elements of `T` (at least one is allocated: wgpu cannot bind
/// an empty buffer, so an empty array holds one zeroed padding element).
pub struct GpuArray<T: Pod> {
    buffer: wgpu::Buffer,
    len: usize,
    _t: PhantomData<T>,
}

/// Refuses a buffer of `bytes` that the adapter cannot create or bind (`binding`: how a
/// kernel binds it, None for a read-back buffer), naming the buffer, its size and the
/// adapter's limit: wgpu would otherwise fail validation, which panics outside an error
/// scope. A net too large for the GPU is thus refused (exit 2) instead of crashing.
pub fn check_size(
    limits: &wgpu::Limits,
    label: &str,
    bytes: u64,
    binding: Option<Access>,
) -> Result<(), GpuError> {
    let mut caps = vec![("max_buffer_size", limits.max_buffer_size)];
    match binding {
        Some(Access::Uniform) => caps.push((
            "max_uniform_buffer_binding_size",
            limits.max_uniform_buffer_binding_size,
        )),
        Some(Access::Read | Access::ReadWrite) => caps.push((
            "max_storage_buffer_binding_size",
            limits.max_storage_buffer_binding_size,
        )),
        None => {}
    }
    match caps.into_iter().find(|&(_, cap)| bytes > cap) {
        None => Ok(()),
        Some((name, cap)) => Err(GpuError::Unsupported(format!(
            "the net needs a {bytes}-byte \"{label}\" buffer ({:.3e} bytes); the adapter allows {cap} ({name}): run it on the CPU backend (--backend cpu) or a GPU with larger limits",
            bytes as f64
        ))),
    }
}

impl<T: Pod> GpuArray<T> {
    /// Creates the array filled with `data`; refused when the adapter's limits cannot
    /// hold it ([`check_size`]).
    pub fn new(
        ctx: &GpuContext,
        label: &str,
        data: &[T],
        uniform: bool,
    ) -> Result<GpuArray<T>, GpuError> {
        let padded: Vec<T>;
        let bytes: &[u8] = if data.is_empty() {
            padded = vec![T::zeroed()];
            bytemuck::cast_slice(&padded)
        } else {
            bytemuck::cast_slice(data)
        };
        let access = if uniform {
            Access::Uniform
        } else {
            Access::Read
        };
        check_size(&ctx.limits, label, bytes.len() as u64, Some(access))?;
        let usage = wgpu::BufferUsages::COPY_DST
            | wgpu::BufferUsages::COPY_SRC
            | if uniform {
                wgpu::BufferUsages::UNIFORM
            } else {
                wgpu::BufferUsages::STORAGE
            };
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.len() as u64,
            usage,
            mapped_at_creation: true,
        });
        buffer
            .slice(..)
            .get_mapped_range_mut()
            .expect("mapped at creation")
            .slice(..)
            .copy_from_slice(bytes);
        buffer.unmap();
        Ok(GpuArray {
            buffer,
            len: data.len(),
            _t: PhantomData,
        })
    }

    /// Number of elements (0 for a padded empty array).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the array holds no element.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Size in bytes of the elements (not the padding).
    pub fn bytes(&self) -> u64 {
        (self.len * std::mem::size_of::<T>()) as u64
    }

    /// Overwrites elements from `offset` on (queued before the next submission).
    pub fn write(&self, ctx: &GpuContext, offset: usize, data: &[T]) {
        if !data.is_empty() {
            let at = (offset * std::mem::size_of::<T>()) as u64;
            ctx.queue
                .write_buffer(&self.buffer, at, bytemuck::cast_slice(data));
        }
    }

    /// The binding resource (whole buffer).
    pub fn binding(&self) -> wgpu::BindingResource<'_> {
        self.buffer.as_entire_binding()
    }

    /// Records a copy of elements `range` into `dst` at byte `dst_offset`.
    pub fn copy_to(
        &self,
        enc: &mut wgpu::CommandEncoder,
        range: std::ops::Range<usize>,
        dst: &Staging,
        dst_offset: u64,
    ) {
        let size = std::mem::size_of::<T>() as u64;
        let n = (range.end - range.start) as u64 * size;
        if n > 0 {
            enc.copy_buffer_to_buffer(
                &self.buffer,
                range.start as u64 * size,
                &dst.buffer,
                dst_offset,
                n,
            );
        }
    }

    /// Records a whole-array copy into another array of the same type and length.
    pub fn copy_into(&self, enc: &mut wgpu::CommandEncoder, dst: &GpuArray<T>) {
        if self.bytes() > 0 {
            enc.copy_buffer_to_buffer(&self.buffer, 0, &dst.buffer, 0, self.bytes());
        }
    }

    /// Records a zero fill of the whole array.
    pub fn clear(&self, enc: &mut wgpu::CommandEncoder) {
        enc.clear_buffer(&self.buffer, 0, None);
    }
}

/// A mappable read-back buffer.
pub struct Staging {
    buffer: wgpu::Buffer,
    size: u64,
}

impl Staging {
    /// A read-back buffer of `size` bytes (rounded up to 4); refused beyond the adapter's
    /// largest buffer ([`check_size`]).
    pub fn new(ctx: &GpuContext, label: &str, size: u64) -> Result<Staging, GpuError> {
        let size = size.max(4).div_ceil(4) * 4;
        check_size(&ctx.limits, label, size, None)?;
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Staging { buffer, size })
    }

    /// Size in bytes.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// Waits for the queue and returns the first `len` bytes.
    pub fn read(&self, ctx: &GpuContext, len: u64) -> Result<Vec<u8>, GpuError> {
        let len = len.div_ceil(4) * 4;
        if len == 0 {
            return Ok(Vec::new());
        }
        let slice = self.buffer.slice(..len);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        ctx.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let out = slice
            .get_mapped_range()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .to_vec();
        self.buffer.unmap();
        Ok(out)
    }
}

/// Reads `T`s out of read-back bytes at a byte offset.
pub fn take<T: Pod>(bytes: &[u8], offset: usize, n: usize) -> Vec<T> {
    let size = std::mem::size_of::<T>();
    bytemuck::pod_collect_to_vec(&bytes[offset..offset + n * size])
}

/// Per-dispatch records in one uniform buffer, each at the device's dynamic-offset
/// alignment, bound with a dynamic offset (group 1: step records, group 2: Chebyshev
/// iteration coefficients).
pub struct DynamicUniform<T: Pod> {
    buffer: wgpu::Buffer,
    /// Layout of the group (shared by every pipeline that binds these records).
    pub layout: wgpu::BindGroupLayout,
    /// The bind group.
    pub group: wgpu::BindGroup,
    stride: u64,
    records: u32,
    slot: u32,
    _t: PhantomData<T>,
}

/// The step records (group 1 of every kernel that needs the substep and mode).
pub type StepUniform = DynamicUniform<StepRec>;

impl<T: Pod> DynamicUniform<T> {
    /// Writes `records` once (bound as group `slot`); they never change afterwards.
    pub fn with_slot(ctx: &GpuContext, label: &str, records: &[T], slot: u32) -> DynamicUniform<T> {
        let size = std::mem::size_of::<T>() as u64;
        let stride = (ctx.limits.min_uniform_buffer_offset_alignment as u64).max(size);
        let mut bytes = vec![0u8; stride as usize * records.len().max(1)];
        for (i, r) in records.iter().enumerate() {
            let at = i * stride as usize;
            bytes[at..at + size as usize].copy_from_slice(bytemuck::bytes_of(r));
        }
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.len() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        ctx.queue.write_buffer(&buffer, 0, &bytes);
        let layout = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &[wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: true,
                        min_binding_size: wgpu::BufferSize::new(size),
                    },
                    count: None,
                }],
            });
        let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(size),
                }),
            }],
        });
        DynamicUniform {
            buffer,
            layout,
            group,
            stride,
            records: records.len() as u32,
            slot,
            _t: PhantomData,
        }
    }

    /// Binds record `i` at this uniform's group index.
    pub fn set(&self, pass: &mut wgpu::ComputePass<'_>, i: u32) {
        assert!(i < self.records, "record {i} of {}", self.records);
        pass.set_bind_group(self.slot, &self.group, &[(i as u64 * self.stride) as u32]);
    }

    /// Bytes of the records buffer (for memory reports).
    pub fn size(&self) -> u64 {
        self.buffer.size()
    }
}

impl DynamicUniform<StepRec> {
    /// The step records, bound as group 1.
    pub fn new(ctx: &GpuContext, records: &[StepRec]) -> StepUniform {
        DynamicUniform::with_slot(ctx, "step records", records, 1)
    }
}
