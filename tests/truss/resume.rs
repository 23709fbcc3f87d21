//! State files: a run checkpointed half way and resumed ends bit for bit where the
//! uninterrupted run ends, for the antenna (fold + truss + net) and a plain cable; the
//! fold result saved to a file and reused gives the same run as an internal fold.

use super::common::*;
use hoopsim::solver::run::{Overrides, Prepared, RunOptions, execute_with};
use hoopsim::state::SimState;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("hoopsim-resume-{}-{name}", std::process::id()))
}

/// Runs `text` until `until`, from `resume`, writing a checkpoint; returns the checkpoint.
fn run_to(
    text: &str,
    until: f64,
    resume: Option<SimState>,
    fold_cache: Option<PathBuf>,
    name: &str,
) -> SimState {
    let prep = Prepared::from_text(
        text,
        &Overrides {
            until: Some(until),
            ..Overrides::default()
        },
    )
    .unwrap();
    let mut b = prep.cpu_backend().unwrap();
    let path = tmp(name);
    let opts = RunOptions {
        resume,
        checkpoint: Some(path.clone()),
        fold_cache,
        live: None,
    };
    execute_with(
        &prep,
        b.as_mut(),
        None,
        &AtomicBool::new(false),
        false,
        &opts,
    )
    .unwrap();
    let st = SimState::read(&path).unwrap();
    let _ = std::fs::remove_file(path);
    st
}

#[test]
fn checkpoint_and_resume_continue_exactly() {
    // The duration is overridden, so the scenario text (and its hash) is the same in all runs.
    for (scenario, t_end) in [("jiang2020.toml", 1.0), ("taut_string.toml", 0.02)] {
        let text = scenario_text(scenario);
        let whole = run_to(&text, t_end, None, None, "whole");
        let half = run_to(&text, t_end / 2.0, None, None, "half");
        assert!(half.time < whole.time && half.time > 0.0);
        let resumed = run_to(&text, t_end, Some(half), None, "resumed");
        assert_eq!(
            resumed, whole,
            "{scenario}: resumed run differs from the uninterrupted one"
        );
        assert!(
            whole
                .q
                .iter()
                .zip(&SimState::from_bytes(&whole.to_bytes()).unwrap().q)
                .all(|(a, b)| a == b)
        );
    }
}

/// The implicit integrator resumes exactly too: the state file (version 4 on) carries the
/// scheme's algorithmic acceleration and the point where the reused Newton factor was
/// assembled, so the resumed run rebuilds the same factor and repeats the uninterrupted
/// run bit for bit. Cases: the taut string (envelope factor) and a coarse jiang2020
/// (sparse LU, tension-only switching, fold + truss), each on generalized-alpha and on the
/// energy-momentum scheme (whose tangent is assembled from the step's ends rebuilt from
/// the factor point); the fold cache is shared so the coarse antenna folds once per
/// scheme.
#[test]
fn implicit_checkpoint_and_resume_continue_exactly() {
    let cache = tmp("implicit-fold.state");
    let _ = std::fs::remove_file(&cache);
    for (scenario, t_end, coarse, scheme_name) in [
        ("taut_string.toml", 0.02, false, "generalized_alpha"),
        ("jiang2020.toml", 0.4, true, "generalized_alpha"),
        ("taut_string.toml", 0.02, false, "energy_momentum"),
        ("jiang2020.toml", 0.4, true, "energy_momentum"),
    ] {
        let mut text = scenario_text(scenario).replacen(
            "[simulation]",
            &format!(
                "[simulation]\nintegrator = \"implicit\"\nimplicit = {{ scheme = \"{scheme_name}\" }}"
            ),
            1,
        );
        if coarse {
            text = text.replacen("subdivision = 6", "subdivision = 2", 1);
        }
        let fold = coarse.then(|| cache.clone());
        let whole = run_to(&text, t_end, None, fold.clone(), "i-whole");
        let half = run_to(&text, t_end / 2.0, None, fold.clone(), "i-half");
        assert!(half.time < whole.time && half.time > 0.0);
        let scheme = half
            .scheme
            .as_ref()
            .expect("an implicit checkpoint has a scheme section");
        assert!(scheme.tangent.is_some() && scheme.counters[0] == half.net_steps);
        let resumed = run_to(&text, t_end, Some(half.clone()), fold, "i-resumed");
        assert_eq!(
            resumed, whole,
            "{scenario} (implicit, {scheme_name}): resumed run differs from the uninterrupted one"
        );
        // Without the scheme section (a version 3 file) the implicit run refuses to go on.
        let mut old = half;
        old.scheme = None;
        let prep = Prepared::from_text(&text, &Overrides::default()).unwrap();
        let err = hoopsim::solver::checkpoint::check_resume(&prep, &old, old.scenario_hash)
            .unwrap_err()
            .to_string();
        assert!(err.contains("--resume") && err.contains("scheme"), "{err}");
    }
    let _ = std::fs::remove_file(cache);
}

/// A version 3 state file (no scheme section, no run totals) still loads, as a state
/// without either; a version from the future is refused naming the versions read.
#[test]
fn state_file_version_3_loads_and_unknown_versions_are_refused() {
    let text = scenario_text("taut_string.toml");
    let mut st = run_to(&text, 0.002, None, None, "v3");
    assert!(st.scheme.is_none());
    st.totals = None;
    let mut b = st.to_bytes();
    // The tail of a state without scheme state or totals: two empty section tags (u64 0).
    let tail = b.split_off(b.len() - 16);
    assert!(tail.iter().all(|&x| x == 0), "two empty tags at the end");
    b[13..17].copy_from_slice(&3u32.to_le_bytes());
    assert_eq!(SimState::from_bytes(&b).unwrap(), st);
    b[13..17].copy_from_slice(&99u32.to_le_bytes());
    let err = SimState::from_bytes(&b).unwrap_err();
    assert!(
        err.contains("version 99") && err.contains("versions 3 to"),
        "{err}"
    );
}

#[test]
fn fold_cache_is_reused_and_equivalent() {
    let text = scenario_text("jiang2020.toml");
    let cache = tmp("fold.state");
    let _ = std::fs::remove_file(&cache);
    let fresh = run_to(&text, 0.3, None, Some(cache.clone()), "fresh");
    assert!(cache.exists(), "the fold cache is written");
    let cached = SimState::read(&cache).unwrap();
    assert_eq!(cached.time, 0.0);
    assert!(
        cached
            .truss
            .as_ref()
            .unwrap()
            .state
            .theta
            .iter()
            .all(|&t| (t - 0.04908738521234052).abs() < 1e-15)
    );
    let reused = run_to(&text, 0.3, None, Some(cache.clone()), "reused");
    assert_eq!(fresh, reused);
    // A different scenario text does not reuse it (the hash differs): the run folds anew
    // and overwrites the cache with its own fold.
    let other = text.replace("tension_tie = 0.5", "tension_tie = 0.6");
    run_to(&other, 0.3, None, Some(cache.clone()), "other");
    assert_ne!(
        SimState::read(&cache).unwrap().scenario_hash,
        cached.scenario_hash
    );
    let _ = std::fs::remove_file(cache);
}

/// Runs the coarse, early-motor jiang2020 of [`totals_cover_the_whole_run`] until `until`,
/// recording to `out` when given, from `resume`, checkpointing to `checkpoint`.
fn coarse_run(
    until: f64,
    out: Option<&std::path::Path>,
    resume: Option<SimState>,
    checkpoint: Option<PathBuf>,
) -> hoopsim::solver::run::RunSummary {
    let prep = Prepared::from_text(
        &scenario_text("jiang2020.toml"),
        &Overrides {
            until: Some(until),
            // 193 elements, and a motor that starts at ~0.23 s (the spring phase counts
            // as stalled at once), so the drive cable is loaded at the resume time.
            sets: ["net.subdivision=2", "drive.stall_speed=100"]
                .map(|s| s.parse().unwrap())
                .to_vec(),
            ..Overrides::default()
        },
    )
    .unwrap();
    let mut b = prep.cpu_backend().unwrap();
    let opts = RunOptions {
        resume,
        checkpoint,
        fold_cache: None,
        live: None,
    };
    execute_with(
        &prep,
        b.as_mut(),
        out,
        &AtomicBool::new(false),
        false,
        &opts,
    )
    .unwrap()
}

/// The record of `topic`'s `field` at time `t` (to the bit) in a recording.
fn at(rec: &hoopsim::record::read::Recording, topic: &str, field: &str, t: f64) -> f64 {
    let s = rec.series(topic, field).expect("topic");
    s.iter()
        .find(|(ts, _)| *ts == t)
        .unwrap_or_else(|| panic!("{topic}.{field}: no record at t = {t}"))
        .1
}

#[test]
fn totals_cover_the_whole_run() {
    let (whole_mcap, resumed_mcap, state) = (tmp("w.mcap"), tmp("r.mcap"), tmp("r.state"));
    let whole = coarse_run(0.6, Some(&whole_mcap), None, None);
    coarse_run(0.3, None, None, Some(state.clone()));
    let st = SimState::read(&state).unwrap();
    let t1 = st.time;
    assert!(st.totals.is_some(), "a checkpoint carries the run totals");
    let resumed = coarse_run(0.6, Some(&resumed_mcap), Some(st.clone()), None);
    // The summary of the resumed run is the whole run's: the peaks, the energy scale and
    // every outcome (motor peak, spread at first lock, lock torque, completion...), to
    // the bit, since the resumed steps are the uninterrupted run's steps.
    assert_eq!(resumed.peak_tensions, whole.peak_tensions);
    assert_eq!(resumed.energy_scale, whole.energy_scale);
    if resumed.outcomes != whole.outcomes {
        let (a, b) = (resumed.outcomes.to_json(), whole.outcomes.to_json());
        let diff: Vec<_> = a
            .lines()
            .zip(b.lines())
            .filter(|(x, y)| x != y)
            .map(|(x, y)| format!("resumed {x} / whole {y}"))
            .collect();
        panic!("outcomes differ:\n{}", diff.join("\n"));
    }
    // The first record of the resumed run is its start state at t1 (the end of the run
    // that wrote the checkpoint, between two grid times), and it shows the loaded drive
    // (not attenuation 1, tension 0, motor force 0). Every later record falls on the grid
    // (src/solver/grid.rs) and equals the uninterrupted run's at the same time to the bit:
    // the first of them is interpolated from the resumed run's start sample (the coarse
    // macro step exceeds the 0.01 s interval, so every step is sampled), which must then
    // be the uninterrupted run's sample of the same step.
    let w = hoopsim::record::read::Recording::open(&whole_mcap).unwrap();
    let r = hoopsim::record::read::Recording::open(&resumed_mcap).unwrap();
    let first = r.series("/truss/ring", "motor_force").unwrap()[0].0;
    assert_eq!(first, t1);
    for (topic, field) in [
        ("/drive/attenuation", "pulley_1"),
        ("/drive/attenuation", "pulley_11"),
        ("/drive/cable_tension", "cell_1"),
        ("/drive/cable_tension", "cell_12"),
        ("/drive/spring_torque", "cell_3"),
        ("/drive/equivalent_force", "cell_7"),
        ("/truss/ring", "motor_force"),
        ("/truss/theta", "cell_5"),
        ("/energy", "residual"),
        ("/energy", "work_motor"),
    ] {
        let resumed = r.series(topic, field).unwrap();
        let grid_records = &resumed[1..resumed.len() - 1];
        assert!(
            grid_records.len() > 10,
            "{topic}: {} grid records",
            grid_records.len()
        );
        for &(t, v) in grid_records {
            assert_eq!(v, at(&w, topic, field, t), "{topic}.{field} at t = {t}");
        }
    }
    assert!(at(&r, "/truss/ring", "motor_force", t1) > 1.0);
    assert!(at(&r, "/drive/cable_tension", "cell_12", t1) > 0.5);
    assert!(at(&r, "/drive/attenuation", "pulley_1", t1) < 1.0);
    // A version 4 file (no totals section) still loads, without totals.
    let mut v4 = st.clone();
    v4.totals = None;
    let mut bytes = v4.to_bytes();
    bytes.truncate(bytes.len() - 8); // the totals tag 0
    bytes[13..17].copy_from_slice(&4u32.to_le_bytes());
    assert_eq!(SimState::from_bytes(&bytes).unwrap(), v4);
    for p in [whole_mcap, resumed_mcap, state] {
        let _ = std::fs::remove_file(p);
    }
}
