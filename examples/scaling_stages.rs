//! Time and peak memory of each static stage of `hoopsim check` on one scenario:
//! parse, net generation, form-finding, validation of the expanded scenario, model build,
//! mass and stable step, and the whole `check` (what `Prepared` does, in one piece).
//! Used by tools/scaling.sh, which varies `net.subdivision`; one line of JSON per stage.
//!
//! Peak memory: the peak resident set (VmHWM of /proc/self/status) is reset before each
//! stage (writing 5 to /proc/self/clear_refs) and read after it, so each figure is the
//! process's peak while that stage ran (everything held from earlier stages included).

use hoopsim::net::mass::MassSolver;
use hoopsim::net::model::NetModel;
use hoopsim::net::stable_dt::stable_step;
use hoopsim::solver::prepare::{Overrides, Prepared};
use std::time::Instant;

fn peak_kib() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn stage<T>(name: &str, elements: usize, f: impl FnOnce() -> T) -> T {
    reset_peak();
    let t = Instant::now();
    let out = f();
    let wall = t.elapsed().as_secs_f64();
    println!(
        "{{\"stage\": \"{name}\", \"elements\": {elements}, \"wall_s\": {wall:.6}, \"peak_mib\": {:.1}}}",
        peak_kib() as f64 / 1024.0
    );
    out
}

fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: scaling_stages SCENARIO.toml");
    let text = std::fs::read_to_string(&path).expect("readable scenario");
    let s = stage("parse", 0, || hoopsim::scenario::parse_scenario(&text)).expect("valid");
    let mut generated = s.clone();
    if let Some(n) = generated.net.as_mut() {
        n.form_finding = false;
    }
    let (a, anchors) = stage("generation", 0, || {
        hoopsim::antenna::expand_scenario(&mut generated)
    })
    .expect("generates")
    .expect("an antenna scenario");
    let elements = a.net_counts.map_or(0, |c| c.total_elements);
    if s.net.as_ref().is_some_and(|n| n.form_finding) {
        let fixed: Vec<String> = anchors.iter().map(|(n, _)| n.clone()).collect();
        stage("form-finding", elements, || {
            hoopsim::net::form_finding::force_density(
                &mut generated.nodes,
                &mut generated.cables,
                &fixed,
            )
        })
        .expect("form-finding");
    }
    stage("validation", elements, || {
        hoopsim::scenario::validate(&generated)
    })
    .expect("valid expanded scenario");
    let mut model = stage("model build", elements, || NetModel::build(&generated)).expect("builds");
    if let Some(n) = &generated.net {
        hoopsim::antenna::build::attach_anchors(
            &mut model,
            &anchors,
            n.anchor_stiffness,
            n.anchor_damping,
        )
        .expect("anchors");
    }
    stage("mass and stable step", elements, || {
        let mass = MassSolver::<f64>::new(&model, model.mass_kind, &model.fixed_mask())
            .expect("a positive definite mass");
        stable_step(
            &model,
            &model.q0,
            &mass,
            generated.simulation.dt_strain_margin,
        )
    });
    drop(model);
    drop(generated);
    stage("check (all of the above + report)", elements, || {
        let p = Prepared::from_text(&text, &Overrides::default()).expect("prepares");
        hoopsim::report::check_report(&p).len()
    });
}
