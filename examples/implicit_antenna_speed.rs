//! Explicit against implicit net on one antenna, from one folded state (issue 15): the CPU
//! and wall time per simulated second of each over the first seconds of the deployment,
//! with what each run gives (cells locked, peak tensions, energy residual). Not a CI
//! test: a measurement for the README ("Energy-momentum scheme").
//!
//! `cargo run --release --example implicit_antenna_speed -- SCENARIO SPAN [--set K=V]...
//! [--implicit K=V]... [--after T] [--fold FILE]`
//!
//! `--after T`: both runs start from the explicit deployment at time T (e.g. after the
//! last lock, to compare the settling of the taut net) instead of from the fold.
//!
//! `--fold FILE`: the fold's state is read from FILE when it exists (e.g. written by
//! `hoopsim fold SCENARIO --out FILE`; a fold of a big net is minutes to hours), else
//! folded here and written there.
//!
//! `--set` applies to both runs (e.g. `net.subdivision=16`); `--implicit` only to the
//! implicit one, on top of `simulation.integrator = "implicit"` (e.g.
//! `simulation.implicit.scheme="energy_momentum"`, `coupling.substeps=1`,
//! `simulation.implicit.dt=1e-3`). The fold runs once, on the explicit net (the
//! deployment is what is compared; the implicit fold of a stiff net through its stowage
//! is another matter, README), and both deployments start from it.

use hoopsim::antenna::history::{History, deploy_history_from};
use hoopsim::antenna::sim::{AntennaSim, fold_state};
use hoopsim::solver::checkpoint::check_resume;
use hoopsim::solver::run::{Overrides, Prepared, Sim};
use hoopsim::state::{SimState, scenario_hash};
use std::time::Instant;

/// Process CPU time (user + system) [s].
fn cpu_seconds() -> f64 {
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: getrusage writes the struct it is given.
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

fn prepared(text: &str, sets: &[String]) -> Prepared {
    let ov = Overrides {
        sets: sets
            .iter()
            .map(|s| s.parse().unwrap_or_else(|e| panic!("--set {s}: {e}")))
            .collect(),
        ..Overrides::default()
    };
    Prepared::from_text(text, &ov).unwrap_or_else(|e| panic!("{e}"))
}

fn summary(h: &History) -> String {
    let locked = h.lock_times.iter().filter(|t| t.is_some()).count();
    let peaks: Vec<String> = h
        .groups
        .iter()
        .enumerate()
        .map(|(g, name)| {
            let p = h
                .samples
                .iter()
                .map(|s| s.group_max[g])
                .fold(f64::NEG_INFINITY, f64::max);
            format!("{name} {p:.4}")
        })
        .collect();
    format!(
        "cells locked {locked}, peak tensions [N] {}, energy residual {:.3e} J of work {:.3e} J; net backend: {}",
        peaks.join(" "),
        h.residual,
        h.work,
        h.backend
    )
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (path, span) = match (
        args.first(),
        args.get(1).and_then(|s| s.parse::<f64>().ok()),
    ) {
        (Some(p), Some(s)) => (p.clone(), s),
        _ => {
            eprintln!(
                "usage: implicit_antenna_speed SCENARIO SPAN [--set K=V]... [--implicit K=V]... [--after T] [--fold FILE]"
            );
            std::process::exit(2);
        }
    };
    let (mut both, mut implicit) = (vec![format!("simulation.duration={span}")], Vec::new());
    let mut after = 0.0f64;
    let mut fold_file: Option<std::path::PathBuf> = None;
    let mut it = args[2..].iter();
    while let Some(flag) = it.next() {
        let value = it.next().expect("a value after the flag").clone();
        match flag.as_str() {
            "--set" => both.push(value),
            "--implicit" => implicit.push(value),
            "--after" => after = value.parse().expect("--after SECONDS"),
            "--fold" => fold_file = Some(value.into()),
            f => panic!("unknown flag {f}"),
        }
    }
    let text = std::fs::read_to_string(&path).expect("scenario");
    let exp = prepared(&text, &both);
    let mut isets = both.clone();
    isets.push("simulation.integrator=\"implicit\"".into());
    isets.extend(implicit);
    let imp = prepared(&text, &isets);
    let model = exp.antenna.as_ref().expect("an antenna scenario");
    println!(
        "{path}: {} elements; explicit dt {:.4e} s x {} substeps, implicit h {:.4e} s x {} substeps",
        exp.model.elements.len(),
        exp.dt,
        model.substeps,
        imp.dt,
        imp.antenna.as_ref().unwrap().substeps
    );
    let (c0, w0) = (cpu_seconds(), Instant::now());
    let k = model.substeps as u64;
    let mut start = match fold_file.as_deref().filter(|f| f.exists()) {
        Some(f) => {
            let st = SimState::read(f).unwrap_or_else(|e| panic!("--fold {}: {e}", f.display()));
            // The same check as `hoopsim run --resume`: scenario text, step, model.
            check_resume(&exp, &st, scenario_hash(&exp.text))
                .unwrap_or_else(|e| panic!("--fold {}: {e}", f.display()));
            println!("fold: read from {}", f.display());
            st
        }
        None => {
            let st = fold_state(&exp, model, exp.dt * k as f64, k, scenario_hash(&exp.text))
                .unwrap_or_else(|e| panic!("fold: {e}"));
            println!(
                "fold (explicit): {:.2} s CPU, {:.2} s wall",
                cpu_seconds() - c0,
                w0.elapsed().as_secs_f64()
            );
            if let Some(f) = &fold_file {
                st.write(f)
                    .unwrap_or_else(|e| panic!("--fold {}: {e}", f.display()));
            }
            st
        }
    };
    if after > 0.0 {
        // The explicit deployment up to `after`: both runs then start from its state.
        let (c0, w0) = (cpu_seconds(), Instant::now());
        let mut backend = exp.cpu_backend().expect("explicit backend");
        let mut sim = AntennaSim::new(&exp, model, backend.as_mut(), Some(&start), None)
            .unwrap_or_else(|e| panic!("{e}"));
        let units = (after / sim.unit()).round() as u64;
        sim.advance(units)
            .unwrap_or_else(|d| panic!("explicit run to {after} s diverged: {}", d.reason));
        let locked = sim.truss_run().state.lock_time.iter().flatten().count();
        start = sim.snapshot(scenario_hash(&exp.text));
        println!(
            "explicit deployment to {:.4} s ({locked} cells locked): {:.2} s CPU, {:.2} s wall",
            sim.time(),
            cpu_seconds() - c0,
            w0.elapsed().as_secs_f64()
        );
    }
    for (name, prep) in [("explicit", &exp), ("implicit", &imp)] {
        let (c0, w0) = (cpu_seconds(), Instant::now());
        let h = deploy_history_from(prep, Some(&start), 100, None);
        let (cpu, wall) = (cpu_seconds() - c0, w0.elapsed().as_secs_f64());
        match h {
            Ok(h) => println!(
                "{name}: {span} s simulated in {cpu:.2} s CPU ({:.2} s per simulated s), {wall:.2} s wall; {}",
                cpu / span,
                summary(&h)
            ),
            Err(e) => println!("{name}: failed after {cpu:.2} s CPU: {e}"),
        }
    }
}
