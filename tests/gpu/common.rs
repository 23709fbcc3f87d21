//! Helpers of the GPU tests: the adapter gate, scenario loading, a tiny deterministic RNG,
//! and one-shot kernel runs.

use hoopsim::gpu::GpuContext;
use hoopsim::gpu::buffers::{GpuArray, Staging, StepUniform};
use hoopsim::gpu::layout::StepRec;
use hoopsim::solver::run::{Overrides, Prepared};

/// The GPU context, or None after reporting the test skipped (a line on the terminal and
/// the count at the end of the binary, `support::skip`). With REQUIRE_GPU=1 a missing
/// adapter panics: CI installs lavapipe and must run these tests.
pub fn gpu_or_skip(test: &str) -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(c) => Some(c),
        Err(e) => {
            if std::env::var("REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("{test}: REQUIRE_GPU=1 but {e}");
            }
            crate::support::skip(test, &format!("no GPU adapter ({e})"));
            None
        }
    }
}

pub use crate::support::{
    frequency_from_crossings, max_diff, probe_node, rel, sample_node_on, scenario_text,
};

/// The scenario text with `[simulation]` options added.
pub fn with_sim(text: &str, extra: &str) -> String {
    text.replace("[simulation]", &format!("[simulation]\n{extra}"))
}

/// Prepares scenario text, panicking with the message on failure.
pub fn prepare(text: &str) -> Prepared {
    match Prepared::from_text(text, &Overrides::default()) {
        Ok(p) => p,
        Err(e) => panic!("scenario rejected: {e}"),
    }
}

/// xorshift64*: reproducible random inputs without a dependency.
pub struct Rng(u64);

impl Rng {
    /// Seeded generator.
    pub fn new(seed: u64) -> Rng {
        Rng(seed.max(1))
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    /// Uniform vector in [-r, r)^3.
    pub fn vec(&mut self, r: f64) -> [f64; 3] {
        [0, 1, 2].map(|_| self.range(-r, r))
    }
}

/// Normwise relative difference max|g - c| / max|c| of two arrays.
pub fn normwise(g: &[f32], c: &[f32]) -> f64 {
    let scale = c.iter().fold(0.0f64, |m, x| m.max(x.abs() as f64));
    let diff = g
        .iter()
        .zip(c)
        .fold(0.0f64, |m, (a, b)| m.max((*a as f64 - *b as f64).abs()));
    if scale == 0.0 { diff } else { diff / scale }
}

/// One step record at `local` in `mode`, as the backend writes them: the uniform a
/// kernel binds and the record its CPU twin reads.
pub fn step_uniform(ctx: &GpuContext, local: u32, mode: u32) -> (StepUniform, StepRec) {
    let rec = StepRec {
        local,
        mode,
        ..Default::default()
    };
    (StepUniform::new(ctx, &[rec]), rec)
}

/// A GPU array the tests can read back whatever its element type.
pub trait Readable {
    /// Bytes of its elements.
    fn size(&self) -> u64;
    /// Records its copy into `st` at `at`.
    fn record_copy(&self, enc: &mut wgpu::CommandEncoder, st: &Staging, at: u64);
}

impl<T: bytemuck::Pod> Readable for GpuArray<T> {
    fn size(&self) -> u64 {
        self.bytes()
    }
    fn record_copy(&self, enc: &mut wgpu::CommandEncoder, st: &Staging, at: u64) {
        self.copy_to(enc, 0..self.len(), st, at);
    }
}

/// Runs `record` in one compute pass, then reads back each listed array's bytes.
pub fn run_and_read(
    ctx: &GpuContext,
    record: impl FnOnce(&mut wgpu::ComputePass<'_>),
    arrays: &[&dyn Readable],
) -> Vec<Vec<u8>> {
    let total: u64 = arrays.iter().map(|a| a.size()).sum();
    let staging = Staging::new(ctx, "test read-back", total).unwrap();
    let mut enc = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("test"),
        });
    {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("test pass"),
            timestamp_writes: None,
        });
        record(&mut pass);
    }
    let mut at = 0;
    let mut spans = Vec::new();
    for a in arrays {
        a.record_copy(&mut enc, &staging, at);
        spans.push((at as usize, a.size() as usize));
        at += a.size();
    }
    ctx.queue.submit([enc.finish()]);
    let bytes = staging.read(ctx, total).expect("read-back");
    spans
        .iter()
        .map(|&(o, n)| bytes[o..o + n].to_vec())
        .collect()
}

/// Typed view of read-back bytes.
pub fn cast<T: bytemuck::Pod>(bytes: &[u8]) -> Vec<T> {
    bytemuck::pod_collect_to_vec(bytes)
}
