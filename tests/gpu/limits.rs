//! A net too large for the adapter (issue 13, "GPU panics"): every buffer is checked
//! against the adapter's limits as it is made, so a net beyond them is refused with exit
//! code 2 naming the buffer and the limit, instead of wgpu's validation panic. The limits
//! are lowered on a real context (the checks read `GpuContext::limits`), so a tiny net
//! stands for a 10^7-element one without allocating it.

use super::common::*;
use hoopsim::error::HoopError;
use hoopsim::gpu::GpuBackend;

type SetLimit = fn(&mut wgpu::Limits);

#[test]
fn a_net_beyond_the_adapter_limits_is_refused_naming_the_limit() {
    let cases: [(&str, SetLimit); 3] = [
        ("max_storage_buffer_binding_size", |l| {
            l.max_storage_buffer_binding_size = 256
        }),
        ("max_buffer_size", |l| l.max_buffer_size = 256),
        // The parameter block is a uniform of ~100 bytes.
        ("max_uniform_buffer_binding_size", |l| {
            l.max_uniform_buffer_binding_size = 8
        }),
    ];
    let prep = prepare(&with_sim(
        &scenario_text("taut_string.toml"),
        "mass = \"lumped\"",
    ));
    for (limit, set) in cases {
        let Some(mut ctx) =
            gpu_or_skip("a_net_beyond_the_adapter_limits_is_refused_naming_the_limit")
        else {
            return;
        };
        set(&mut ctx.limits);
        let e = match GpuBackend::with_context(ctx, &prep.model, prep.dt) {
            Ok(_) => panic!("accepted with {limit} lowered"),
            Err(e) => HoopError::Gpu(e),
        };
        let msg = e.to_string();
        assert_eq!(e.exit_code(), 2, "{msg}");
        assert!(
            msg.contains(limit) && msg.contains("--backend cpu"),
            "{msg}"
        );
        eprintln!("{limit}: {msg}");
    }
}
