//! Figures of one deployment for the README's claims table (used by tools/claims.sh):
//! `cargo run --release --example deploy_stats -- SCENARIO [--dt-scale F] [--set 'OLD=>NEW']...`
//! prints the motor start, theta spread, lock order and times, final and peak mean tensions
//! per group, probe shake and the energy balance. `--set` replaces text in the scenario
//! (first occurrence), e.g. `--set 'friction_factor = 0.015=>friction_factor = 0.0'`.

use hoopsim::antenna::history::{History, deploy_history};
use hoopsim::solver::run::{Overrides, Prepared};

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .expect("usage: deploy_stats SCENARIO [--dt-scale F] [--set 'A=>B']");
    let mut text = std::fs::read_to_string(&path).expect("readable scenario");
    let mut dt_scale = 1.0;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--dt-scale" => dt_scale = args.next().and_then(|x| x.parse().ok()).expect("number"),
            "--set" => {
                let s = args.next().expect("--set 'OLD=>NEW'");
                let (old, new) = s.split_once("=>").expect("OLD=>NEW");
                assert!(text.contains(old), "`{old}` not in the scenario");
                text = text.replacen(old, new, 1);
            }
            other => panic!("unknown argument {other}"),
        }
    }
    let base = Prepared::from_text(&text, &Overrides::default()).expect("valid scenario");
    let ov = Overrides {
        dt: Some(base.dt * dt_scale),
        ..Default::default()
    };
    let prep = Prepared::from_text(&text, &ov).expect("valid scenario");
    let every = std::env::var("EVERY")
        .ok()
        .and_then(|x| x.parse().ok())
        .unwrap_or(20);
    if std::env::var("FOLDCHECK").is_ok() {
        fold_check(&prep);
        return;
    }
    let h = deploy_history(&prep, every, None).expect("runs");
    report(&h);
}

fn report(h: &History) {
    let motor = h.motor_started;
    println!("macro step       {:.4e} s", h.h);
    println!("motor started    {motor:.4?} s");
    if let Some(m) = motor {
        println!("spread at motor  {:.3e} rad", History::spread(h.at(m)));
    }
    let first = h.first_lock();
    if let Some(f) = first {
        println!(
            "first lock       {f:.4} s, spread there {:.3e} rad",
            History::spread(h.at(f))
        );
        let before = h.at(f - 0.5 * h.h);
        let mean = before.theta.iter().sum::<f64>() / before.theta.len() as f64;
        let dev: Vec<String> = before
            .theta
            .iter()
            .map(|x| format!("{:+.2}", 1e3 * (x - mean)))
            .collect();
        println!(
            "theta - mean     {} mrad (step before the first lock)",
            dev.join(" ")
        );
        for t in [0.5, 1.0, 2.0, 3.0, 3.5, 4.0, 4.3] {
            println!(
                "spread at {t:.1} s   {:.3e} rad, mirror {:.3e} rad",
                History::spread(h.at(t)),
                History::mirror(h.at(t))
            );
        }
        if let Some(m) = motor {
            println!("mirror at motor  {:.3e} rad", History::mirror(h.at(m)));
        }
        println!(
            "mirror at lock   {:.3e} rad (max_k |theta_k - theta_(n+1-k)|, step before the first lock)",
            History::mirror(before)
        );
    }
    println!("last lock        {:.4?} s", h.last_lock());
    let order: Vec<String> = h.lock_order().iter().map(|k| (k + 1).to_string()).collect();
    println!("lock order       {}", order.join(" "));
    let times: Vec<String> = h
        .lock_times
        .iter()
        .map(|t| t.map_or("-".into(), |t| format!("{t:.3}")))
        .collect();
    println!("lock times       {}", times.join(" "));
    let end = h.samples.last().expect("samples");
    for (g, name) in h.groups.iter().enumerate() {
        let peak = h
            .samples
            .iter()
            .map(|s| s.group_mean[g])
            .fold(0.0, f64::max);
        let start = h.samples[0].group_mean[g];
        println!(
            "tension {name:<9} start {start:8.3} N  final {:8.3} N  peak {peak:8.3} N",
            end.group_mean[g]
        );
    }
    if std::env::var("RESIDUALS").is_ok() {
        for (t, r) in h.residuals.iter().step_by(5) {
            println!("residual at {t:.3} s: {r:.4e} J");
        }
    }
    println!(
        "energy           residual {:.4e} J, work {:.4e} J ({:.3}%), max |residual| {:.4e} J, scale {:.4e} J",
        h.residual,
        h.work,
        100.0 * h.residual / h.work,
        h.max_abs_residual,
        h.scale
    );
    println!(
        "stops numerical  {:.4e} J ({:.3}% of the work)",
        h.stops_numerical,
        100.0 * h.stops_numerical / h.work
    );
}

fn fold_check(prep: &Prepared) {
    let a = prep.antenna.as_ref().unwrap();
    let h = prep.dt * a.substeps as f64;
    let st = hoopsim::antenna::sim::fold_state(prep, a, h, a.substeps as u64, 0).unwrap();
    let truss = st.truss.as_ref().unwrap();
    let (c, _) = hoopsim::antenna::fold::synchronous_centroid(&a.truss, a.theta0);
    let base = truss.state.base;
    let n = prep.model.n_nodes;
    let mut m = [0.0; 3];
    for q in &st.q[..n] {
        for i in 0..3 {
            m[i] += q[i] / n as f64;
        }
    }
    println!("ring centroid {:?}", [0, 1, 2].map(|i| c[i] + base[i]));
    println!("net node mean {m:?}");
    let (cd, _) = hoopsim::antenna::fold::synchronous_centroid(&a.truss, a.truss.lock_angle);
    let mut m0 = [0.0; 3];
    for q in &prep.model.q0[..n] {
        for i in 0..3 {
            m0[i] += q[i] / n as f64;
        }
    }
    println!("deployed ring centroid {cd:?} net mean {m0:?}");
    // Mirror check of the deployed and the folded net about the plane through the axis
    // and vertical 1.
    for (label, qs, cen) in [
        ("deployed", &prep.model.q0, cd),
        ("folded", &st.q, [0, 1, 2].map(|i| c[i] + base[i])),
    ] {
        let u0 = if label == "deployed" { [0.0; 3] } else { base };
        let d = [u0[0] - cen[0], u0[1] - cen[1]];
        let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
        let e = [d[0] / l, d[1] / l];
        let mut worst = 0.0f64;
        for q in &qs[..n] {
            let r = [q[0] - cen[0], q[1] - cen[1]];
            let along = r[0] * e[0] + r[1] * e[1];
            let m = [
                cen[0] + 2.0 * along * e[0] - r[0],
                cen[1] + 2.0 * along * e[1] - r[1],
                q[2],
            ];
            let best = qs[..n]
                .iter()
                .map(|p| {
                    ((p[0] - m[0]).powi(2) + (p[1] - m[1]).powi(2) + (p[2] - m[2]).powi(2)).sqrt()
                })
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(best);
        }
        println!("{label} net: worst mirror-image distance {worst:.3e} m");
    }
}
