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
//!
//! `... -- --antenna [SCENARIO] [--variants 1,4,8] [--until T] [--set KEY=VALUE]...`:
//! antenna deployments (default scenarios/jiang2020.toml), variant j with
//! `drive.friction_factor` = 0.015 (1 + 0.02 j), each run to T (default the scenario's
//! duration) as V single `execute_with` GPU runs in sequence and as one antenna batch
//! (`run_batch`: each variant's truss on the host on its own thread). Prints the
//! deployment walls (folds apart), the batch's collective rounds, its time in GPU
//! operations and the variants' host CPU time per variant and macro step.

use hoopsim::gpu::ensemble::{GpuEnsemble, run_batch};
use hoopsim::gpu::{GpuBackend, GpuContext};
use hoopsim::net::model::NetModel;
use hoopsim::solver::NetBackend;
use hoopsim::solver::run::{Overrides, Prepared, RunOptions, execute_with};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Substeps run before the clock starts, on every backend and the batch alike.
const WARM_UP: u64 = 20;

fn arg_after(args: &[String], flag: &str) -> Option<String> {
    args.iter()
        .position(|a| a == flag)
        .and_then(|i| args.get(i + 1).cloned())
}

/// Antenna deployments: V single GPU runs in sequence against one antenna batch.
fn antenna(args: &[String]) -> Result<(), Box<dyn std::error::Error>> {
    let scenario = args
        .iter()
        .find(|a| !a.starts_with("--") && !a.contains('='))
        .filter(|a| a.ends_with(".toml"))
        .cloned()
        .unwrap_or_else(|| "scenarios/jiang2020.toml".into());
    let counts: Vec<usize> = arg_after(args, "--variants")
        .unwrap_or_else(|| "1,4,8".into())
        .split(',')
        .map(|s| s.trim().parse())
        .collect::<Result<_, _>>()?;
    let until: Option<f64> = arg_after(args, "--until").map(|s| s.parse()).transpose()?;
    let sets: Vec<String> = args
        .windows(2)
        .filter(|w| w[0] == "--set")
        .map(|w| w[1].clone())
        .collect();
    let prep = |j: usize| -> Result<Prepared, Box<dyn std::error::Error>> {
        let mut all = sets.clone();
        all.push(format!(
            "drive.friction_factor={}",
            0.015 * (1.0 + 0.02 * j as f64)
        ));
        let ov = Overrides {
            until,
            threads: Some(1),
            sets: all.iter().map(|s| s.parse()).collect::<Result<_, _>>()?,
            ..Overrides::default()
        };
        Ok(Prepared::from_file(std::path::Path::new(&scenario), &ov)?)
    };
    let p0 = prep(0)?;
    let ne = p0.model.elements.len();
    let k = p0
        .antenna
        .as_ref()
        .ok_or("not an antenna scenario")?
        .substeps;
    println!(
        "{scenario} {sets:?}: {ne} elements, dt {:.3e} s, {k} substeps per macro step, {} substeps to {} s; adapter {}",
        p0.dt,
        p0.steps,
        p0.duration,
        GpuContext::new()?.adapter_name()
    );
    println!(
        "| variants | sequential deploy (s) | batch deploy (s) | batch / sequential speed | sequential folds (s) | batch folds (s, parallel) | rounds | batch GPU ops (s) | host CPU per variant-step (us) | batch el-steps/s |"
    );
    println!("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    let stop = AtomicBool::new(false);
    for &v in &counts {
        let preps = (0..v).map(prep).collect::<Result<Vec<_>, _>>()?;
        let (mut seq, mut seq_fold) = (0.0, 0.0);
        for p in &preps {
            let mut b = GpuBackend::with_context(GpuContext::new()?, &p.model, p.dt)?;
            let s = execute_with(p, &mut b, None, &stop, false, &RunOptions::default())?;
            let fold = s.fold_wall.unwrap_or(0.0);
            seq += s.wall - fold;
            seq_fold += fold;
        }
        let refs: Vec<&Prepared> = preps.iter().collect();
        let run = run_batch(GpuContext::new()?, &refs, &stop)?;
        let h = run.host.ok_or("no host share")?;
        let deploy = run.wall - h.startup;
        let macro_steps = (run.steps / k as u64).max(1) as f64;
        println!(
            "| {v} | {seq:.2} | {deploy:.2} | {:.2} | {seq_fold:.2} | {:.2} | {} | {:.2} | {:.1} | {:.3e} |",
            seq / deploy,
            h.startup,
            h.rounds,
            h.gpu,
            1e6 * h.variant_cpu / (v as f64 * macro_steps),
            (v * ne) as f64 * run.steps as f64 / deploy
        );
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "--antenna") {
        return antenna(&args);
    }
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
