//! Measures the cost constants of `simulation.integrator = "auto"`
//! (src/solver/implicit/choice.rs) on a scenario: not a CI test, a measurement whose
//! figures go into choice.rs and the README ("Implicit integrator").
//!
//! `cargo run --release --example implicit_costs -- SCENARIO [--set table.key=value ...]`
//!
//! Each part of a step is timed by itself, repeated until it has taken about a second of
//! CPU time (process user + system time, so the figure is the work done, not the wait of
//! a loaded machine; wall is printed beside it):
//! - explicit: the CPU backend (f64, 1 thread) advancing its own step: s per element-step;
//! - residual: one net force evaluation (elements, anchors, loads) as a Newton iteration
//!   does it: s per element;
//! - tangent: the assembly of the Newton matrix on dual numbers: s per element;
//! - factor: one numeric factorization of that matrix: s per DOF (sparse) and per
//!   n b^2 (envelope, b its mean band);
//! - solve: one forward and back substitution: s per DOF and per n b.
//!
//! The matrix is assembled at the model's initial state with the scheme at rho_inf 0.8
//! and the scenario's implicit step; the costs depend on the pattern, not on the values.

use hoopsim::solver::NetBackend;
use hoopsim::solver::implicit::GeneralizedAlpha;
use hoopsim::solver::implicit::matrix::NewtonMatrix;
use hoopsim::solver::implicit::system::{AnchorTargets, System};
use hoopsim::solver::run::{Overrides, Prepared};
use std::time::Instant;

/// Process CPU time (user + system) [s].
fn cpu_seconds() -> f64 {
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: getrusage writes the struct it is given.
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

/// Runs `f` until about one CPU second has passed; (CPU, wall) seconds per call.
fn per_call(mut f: impl FnMut()) -> (f64, f64) {
    f();
    let (c0, w0) = (cpu_seconds(), Instant::now());
    let mut calls = 0u64;
    while cpu_seconds() - c0 < 1.0 {
        f();
        calls += 1;
    }
    let n = calls as f64;
    ((cpu_seconds() - c0) / n, w0.elapsed().as_secs_f64() / n)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        eprintln!("usage: implicit_costs SCENARIO [--set table.key=value ...]");
        std::process::exit(2);
    };
    let mut ov = Overrides {
        threads: Some(1),
        ..Overrides::default()
    };
    let mut it = args[1..].iter();
    while let Some(a) = it.next() {
        if a == "--set" {
            let v = it.next().expect("--set needs table.key=value");
            ov.sets.push(v.parse().expect("--set table.key=value"));
        }
    }
    let text = std::fs::read_to_string(path).expect("scenario file");
    let prep = Prepared::from_text_at(path, &text, &ov).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let model = &prep.model;
    let elements = model.elements.len() as f64;
    println!(
        "load {}",
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
    println!(
        "{path}: {} elements, {} slots",
        model.elements.len(),
        model.n_slots
    );

    // Explicit: the reference CPU backend at the scenario's stable step.
    let dt = prep.stable.dt_max * prep.scenario.simulation.dt_safety;
    let mut cpu = hoopsim::solver::cpu::CpuBackend::<f64>::new(model, dt, 1).unwrap();
    let chunk = (200_000.0 / elements).ceil() as u64;
    let (c, w) = per_call(|| cpu.advance(chunk).unwrap());
    let per = chunk as f64 * elements;
    println!(
        "explicit element-step  {:.3e} s CPU ({:.3e} s wall), dt {dt:.3e} s",
        c / per,
        w / per
    );

    // Implicit: the Newton iteration's parts.
    let mut sys = System::new(model);
    let anchors = AnchorTargets {
        targets: model
            .anchors
            .iter()
            .map(|a| (model.q0[a.slot as usize], [0.0; 3]))
            .collect(),
        t0: 0.0,
    };
    let (q, v) = (model.q0.clone(), model.v0.clone());
    let mut f = vec![[0.0; 3]; model.n_slots];
    let (c, w) = per_call(|| {
        sys.forces(&q, &v, 0.0, &anchors, &mut f, None).unwrap();
    });
    println!(
        "residual               {:.3e} s CPU ({:.3e} s wall) per element",
        c / elements,
        w / elements
    );
    let s = GeneralizedAlpha::new(0.8);
    let h = prep.scenario.simulation.implicit.dt;
    let (m_coef, cq, cv) = (
        1.0 - s.alpha_m,
        (1.0 - s.alpha_f) * s.beta * h * h,
        (1.0 - s.alpha_f) * s.gamma * h,
    );
    let mut m = NewtonMatrix::new(sys.n_dofs(), sys.pattern(), sys.symmetric);
    let (c, w) = per_call(|| sys.assemble(&q, &v, m_coef, cq, cv, &mut m, None));
    println!(
        "tangent                {:.3e} s CPU ({:.3e} s wall) per element",
        c / elements,
        w / elements
    );
    let n = m.n() as f64;
    let band = if let NewtonMatrix::Profile(p) = &m {
        Some(p.envelope_len() as f64 / n)
    } else {
        None
    };
    let (cf, wf) = per_call(|| {
        sys.assemble(&q, &v, m_coef, cq, cv, &mut m, None);
        m.factor().unwrap();
    });
    let (cf, wf) = (cf - c, wf - w);
    let mut rhs = vec![1.0; m.n()];
    let (cs, ws) = per_call(|| {
        rhs.iter_mut().for_each(|x| *x = 1.0);
        m.solve(&mut rhs)
    });
    println!("matrix                 {} of {} DOFs", m.kind(), m.n());
    match band {
        Some(b) => {
            println!(
                "factor                 {:.3e} s CPU ({:.3e} s wall): {:.3e} s per n b^2 (b = {b:.1})",
                cf,
                wf,
                cf / (n * b * b)
            );
            println!(
                "solve                  {:.3e} s CPU ({:.3e} s wall): {:.3e} s per n b",
                cs,
                ws,
                cs / (n * b)
            );
        }
        None => {
            println!(
                "factor                 {:.3e} s CPU ({:.3e} s wall): {:.3e} s per DOF",
                cf,
                wf,
                cf / n
            );
            println!(
                "solve                  {:.3e} s CPU ({:.3e} s wall): {:.3e} s per DOF",
                cs,
                ws,
                cs / n
            );
        }
    }
}
