//! Throughput of a GPU ensemble against the same variants run one after the other, side
//! by side in one process on one adapter (README "GPU ensembles").
//!
//! `cargo run --release --example ensemble_bench -- [SCENARIO] [--variants 1,8,32]
//! [--steps N]`: the scenario's net with lumped mass (default scenarios/crossed_net.toml; an antenna
//! scenario's net runs with its anchors held at their initial targets: a throughput
//! workload only), V variants with EA scaled by 1 - 0.001 j (so they differ and stay below
//! the stable bound), each advanced N substeps (default 400) as V single GPU backends in
//! sequence and as one batch. Build times (buffers, pipelines) are reported apart and not
//! in the rates. Prints element-steps/s of both, their ratio and the batch's time per
//! substep.

use hoopsim::gpu::ensemble::GpuEnsemble;
use hoopsim::gpu::{GpuBackend, GpuContext};
use hoopsim::net::model::NetModel;
use hoopsim::solver::NetBackend;
use hoopsim::solver::run::{Overrides, Prepared};
use std::time::Instant;

/// Substeps run before the clock starts, on every backend and the batch alike.
const WARM_UP: u64 = 20;

fn arg_after(args: &[String], flag: &str) -> Option<String> {
    args.iter()
        .position(|a| a == flag)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scenario = args
        .first()
        .filter(|a| !a.starts_with("--"))
        .cloned()
        .unwrap_or_else(|| "scenarios/crossed_net.toml".into());
    let counts: Vec<usize> = arg_after(&args, "--variants")
        .unwrap_or_else(|| "1,8,32".into())
        .split(',')
        .map(|s| s.trim().parse())
        .collect::<Result<_, _>>()?;
    let steps: u64 = arg_after(&args, "--steps").map_or(Ok(400), |s| s.parse())?;
    // Ensembles run lumped mass.
    let ov = Overrides {
        sets: vec!["simulation.mass=lumped".parse()?],
        ..Overrides::default()
    };
    let prep = Prepared::from_file(std::path::Path::new(&scenario), &ov)?;
    let dt = prep.dt;
    let ne = prep.model.elements.len();
    let kinds = {
        let mut k: Vec<usize> = (0..ne)
            .map(|e| hoopsim::gpu::net_data::kind_of(&prep.model, e))
            .collect();
        k.sort_unstable();
        k.dedup();
        k.len()
    };
    let adapter = GpuContext::new()?.adapter_name();
    println!(
        "{scenario}: {ne} elements, {} slots, dt {dt:.3e} s, {steps} substeps; adapter {adapter}",
        prep.model.n_slots
    );
    println!(
        "dispatches per substep: {} ({kinds} element kinds + gather + integrate), single and batch alike",
        kinds + 2
    );
    println!(
        "| variants | sequential (s) | batch (s) | batch / sequential speed | sequential el-steps/s | batch el-steps/s | batch us/substep | batch build (s) |"
    );
    println!("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for &v in &counts {
        let models: Vec<NetModel> = (0..v)
            .map(|j| {
                let mut m = prep.model.clone();
                for g in &mut m.groups {
                    g.ea *= 1.0 - 0.001 * j as f64;
                }
                m
            })
            .collect();
        let mut sequential = 0.0;
        for m in &models {
            let mut b = GpuBackend::with_context(GpuContext::new()?, m, dt)?;
            // Warm-up (lavapipe compiles a pipeline at its first dispatch), not timed.
            b.advance(WARM_UP).map_err(|d| d.reason)?;
            let t = Instant::now();
            b.advance(steps).map_err(|d| d.reason)?;
            sequential += t.elapsed().as_secs_f64();
        }
        let refs: Vec<&NetModel> = models.iter().collect();
        let t = Instant::now();
        let mut ens = GpuEnsemble::with_context(GpuContext::new()?, &refs, dt)?;
        ens.advance(WARM_UP)?;
        let build = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let diverged = ens.advance(steps)?;
        let batch = t.elapsed().as_secs_f64();
        if !diverged.is_empty() {
            return Err(format!("variants {diverged:?} diverged").into());
        }
        let work = (v * ne) as f64 * steps as f64;
        println!(
            "| {v} | {sequential:.3} | {batch:.3} | {:.2} | {:.3e} | {:.3e} | {:.0} | {build:.2} |",
            sequential / batch,
            work / sequential,
            work / batch,
            1e6 * batch / steps as f64
        );
    }
    Ok(())
}
