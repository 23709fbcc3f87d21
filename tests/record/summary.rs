//! The run summary: printed at the end of `run` and stored as the MCAP metadata record
//! "summary".

use crate::common::{record, scenario};
use std::collections::BTreeMap;

fn summary_record(path: &std::path::Path) -> BTreeMap<String, String> {
    crate::common::metadata_record(path, "summary")
}

#[test]
fn summary_is_printed_and_stored() {
    let (mcap, run) = record(&scenario("taut_string.toml"), "0.01", &[]);
    for label in [
        "outcome             completed",
        "simulated time",
        "wall time",
        "real-time factor",
        "element-steps/s",
        "backend             cpu",
        "peak tensions       string",
        "energy residual",
        "recording",
    ] {
        assert!(
            run.stdout.contains(label),
            "{label:?} missing:\n{}",
            run.stdout
        );
    }
    let m = summary_record(&mcap.path);
    let num = |k: &str| -> f64 { m[k].parse().unwrap_or_else(|e| panic!("{k}: {e}")) };
    assert_eq!(m["outcome"], "completed");
    assert!((num("sim_time_s") - 0.01).abs() < 1e-4);
    assert!(num("wall_time_s") > 0.0);
    let rtf = num("sim_time_s") / num("wall_time_s");
    assert!((num("real_time_factor") - rtf).abs() <= 1e-12 * rtf);
    assert!(num("element_steps_per_s") > 0.0);
    assert_eq!(m["elements"], "16");
    assert!(m["backend"].starts_with("cpu"));
    assert!(num("energy_residual_J").abs() < 1e-2 * num("energy_scale_J"));
    let peaks: serde_json::Value = serde_json::from_str(&m["peak_tension_N"]).unwrap();
    let peak = peaks["string"].as_f64().unwrap();
    assert!(
        peak > 99.0 && peak < 102.0,
        "peak string tension {peak} N (design 100 N)"
    );
    assert_eq!(m["output_path"], mcap.str());
    assert!(num("output_bytes_so_far") > 1000.0);
    assert_eq!(m["lock_times_s"], "[]");
    assert!(!m.contains_key("deployment_time_s"));
}

#[test]
fn antenna_summary_has_lock_times() {
    let (mcap, run) = record(&scenario("jiang2020.toml"), "0.3", &[]);
    assert!(
        run.stdout.contains("cells locked        0 of 12"),
        "{}",
        run.stdout
    );
    let m = summary_record(&mcap.path);
    let locks: Vec<Option<f64>> = serde_json::from_str(&m["lock_times_s"]).unwrap();
    assert_eq!(locks, vec![None; 12], "nothing locks in 0.3 s");
    let peaks: serde_json::Value = serde_json::from_str(&m["peak_tension_N"]).unwrap();
    for g in ["front", "rear", "tie", "boundary"] {
        assert!(peaks[g].as_f64().is_some_and(|t| t > 0.0), "{g}: {peaks}");
    }
}

/// Probe values at the end of a run: printed (with and without a recording) and stored in
/// the "summary" metadata, equal to the library's own end state of the same run (the same
/// scenario on the same backend gives the same numbers; the print keeps 10 significant
/// digits, so 1e-9 relative is its rounding, the JSON keeps every bit).
#[test]
fn probe_values_are_in_the_summary_with_and_without_recording() {
    use hoopsim::solver::run::{Overrides, Prepared};
    let file = scenario("taut_string.toml");
    let ov = Overrides {
        until: Some(0.01),
        ..Overrides::default()
    };
    let prep = Prepared::from_file(std::path::Path::new(&file), &ov).unwrap();
    let mut backend = prep.cpu_backend().unwrap();
    backend.advance(prep.steps).unwrap();
    let (mcap, recorded) = record(&file, "0.01", &["--backend", "cpu"]);
    let plain = crate::support::hoopsim([
        "run",
        &file,
        "--until",
        "0.01",
        "--no-record",
        "--backend",
        "cpu",
    ])
    .ok();
    let stored: serde_json::Value =
        serde_json::from_str(&summary_record(&mcap.path)["probes"]).unwrap();
    assert_eq!(stored.as_array().unwrap().len(), prep.model.probes.len());
    for (k, p) in prep.model.probes.iter().enumerate() {
        let (x, v) = backend.slot(p.node as usize);
        let s = &stored[k];
        assert_eq!(s["name"], p.name.as_str());
        for c in 0..3 {
            assert_eq!(
                s["position"][c].as_f64().unwrap(),
                x[c],
                "{} x[{c}]",
                p.name
            );
            assert_eq!(
                s["velocity"][c].as_f64().unwrap(),
                v[c],
                "{} v[{c}]",
                p.name
            );
        }
        for out in [&recorded.stdout, &plain.stdout] {
            let line = out
                .lines()
                .find(|l| l.starts_with(&format!("probe {} ", p.name)))
                .unwrap_or_else(|| panic!("no probe line for {}:\n{out}", p.name));
            let nums: Vec<f64> = line
                .split(['[', ']', ','])
                .filter_map(|w| w.trim().parse().ok())
                .collect();
            assert_eq!(nums.len(), 6, "{line}");
            for c in 0..3 {
                assert!(
                    (nums[c] - x[c]).abs() <= 1e-9 * x[c].abs().max(1e-300),
                    "{line}"
                );
                assert!(
                    (nums[3 + c] - v[c]).abs() <= 1e-9 * v[c].abs().max(1e-300),
                    "{line}"
                );
            }
        }
    }
}
